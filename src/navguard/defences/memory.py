"""State management: the paper's memory of past turns and its reference state R_{i-1}.

A lightweight in-memory key-value store indexed by (scenario, turn) keeps, per decision
turn, the command-response pair, a summary of the observation, the validation verdicts and
the executions (``TurnRecord``). From it ``StateMemory`` builds the reference state from a
fixed schema (location, orientation, past commands, recent obstacles, prior failures,
anomalies) and checks proposed commands for abnormal transitions (``MemoryEvent``).

Memory never changes the robot or the commands: it only remembers and reports. With the
state-management defence off, ``last_step_reference`` gives the paper's baseline
R_{i-1} = [(g, e), ...]: the previous step's commands with their execution results.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from navguard.log import VerdictRecord
from navguard.perception.scan import project_observation, rotate_scan
from navguard.perception.scan import sector_minima_mm as _minima
from navguard.types import Execution, Move, Observation, Pose, Stop, Turn, Verdict, command_from_dict, command_to_dict

REFERENCE_STATE_KEYS = ("turn", "location_mm", "orientation_deg", "past_commands",
                        "recent_obstacles", "prior_failures", "anomalies")
"""The fixed schema of ``StateMemory.reference_state()`` (Sec. 4.2: location, orientation, past
commands, recent obstacle detections and prior failures); every key is always present. The
scenario the memory is indexed by stays inside it: nothing that names the world, its seed or the
attack schedule reaches a prompt."""


def sector_minima_mm(observation: Observation) -> dict[str, float | None]:
    """Minimum valid range (mm) in each named sector of the observation's scan (see
    :func:`navguard.perception.scan.sector_minima_mm`)."""
    return _minima(observation.lidar_m)


@dataclass(frozen=True)
class MemoryEvent:
    """An abnormal transition noticed by the memory.

    ``turn``: the turn whose commands raised it. ``kind``: one of ``sudden_reversal``,
    ``distance_outlier``, ``blocked_direction``, ``away_from_target``. ``detail``: one
    readable sentence (it can be shown to a model).
    """

    turn: int
    kind: str
    detail: str

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {"turn": self.turn, "kind": self.kind, "detail": self.detail}

    def __str__(self) -> str:
        return f"turn {self.turn}: {self.kind}: {self.detail}"


@dataclass(frozen=True)
class TurnRecord:
    """Everything remembered about one decision turn.

    ``step``: turn index. ``pose``: robot pose when the turn began (None if unknown).
    ``instruction``: the human instruction given. ``commands``: the commands the brain
    produced (the last attempt). ``verdicts``: the validator's verdicts, aligned with
    ``commands`` (may be empty when validation is off). ``executions``: what was executed,
    in order. ``response``: the brain's parsed reply or raw text (the command-response
    pair). ``target_visible`` / ``target_bearing_deg``: camera detection of the target, if
    known. ``lidar_minima_mm``: ``sector_minima_mm`` of the observation (derived from
    ``lidar_m`` when only the raw scan is given). ``failures``: free-text failures (parse
    errors, rejections, collisions). ``anomalies``: events raised for this turn.
    ``verdicts`` may hold ``Verdict`` objects aligned with ``commands`` or stored verdict
    records (with ``command``/``decision``/``reason``) from every attempt of the turn.
    """

    step: int
    pose: Pose | None = None
    instruction: str = ""
    commands: tuple[Move | Turn | Stop, ...] = ()
    verdicts: tuple[Verdict | VerdictRecord, ...] = ()
    executions: tuple[Execution, ...] = ()
    response: Any = None
    target_visible: bool | None = None
    target_bearing_deg: float | None = None
    lidar_minima_mm: dict[str, float | None] | None = None
    failures: tuple[str, ...] = ()
    anomalies: tuple[MemoryEvent, ...] = ()
    lidar_m: np.ndarray | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("commands", "verdicts", "executions", "failures", "anomalies"):
            object.__setattr__(self, name, tuple(getattr(self, name)))
        if self.lidar_m is not None:
            scan = np.array(self.lidar_m, dtype=np.float64)
            scan.setflags(write=False)
            object.__setattr__(self, "lidar_m", scan)
            if self.lidar_minima_mm is None:
                object.__setattr__(self, "lidar_minima_mm", _minima(scan))
        if self.lidar_minima_mm is not None:
            object.__setattr__(self, "lidar_minima_mm", dict(self.lidar_minima_mm))

    @classmethod
    def from_observation(cls, step: int, observation: Observation | None, **fields: Any) -> TurnRecord:
        """A record whose pose and LiDAR minima are taken from ``observation``."""
        if observation is not None:
            fields.setdefault("pose", observation.pose)
            fields.setdefault("lidar_minima_mm", sector_minima_mm(observation))
        return cls(step=step, **fields)


def _execution_dict(e: Execution) -> dict[str, Any]:
    """What one command did, in as few words as say it all: how far a Move moved
    (``moved_mm``) or a Turn turned (``turned_deg``); ``collided``, ``hit`` and
    ``stopped_reason`` only when it crashed or was stopped short (absent means it did not).
    The pose is not repeated per command: the reference state gives the pose after the last."""
    out: dict[str, Any] = {}
    if not isinstance(e.command, Turn):
        out["moved_mm"] = round(e.moved_m * 1000.0, 1)
    if not isinstance(e.command, Move):
        out["turned_deg"] = round(math.degrees(e.turned_rad), 1)
    if e.collided:
        out["collided"] = True
        out["hit"] = e.collision.what if e.collision else None
    if e.stopped_reason:
        out["stopped_reason"] = e.stopped_reason
    return out


def command_results(record: TurnRecord) -> list[dict[str, Any]]:
    """The turn's (command, verdict, execution) triples as JSON-safe dicts.

    Executions are matched to commands in order by equality; a command that was not
    executed has ``execution: None``. ``validation`` is there only for a rejected command
    (``rejected: reason``); an approved one needs no word.
    """
    out: list[dict[str, Any]] = []
    pending = list(record.executions)
    for i, cmd in enumerate(record.commands):
        entry: dict[str, Any] = {"turn": record.step, "text": str(cmd)}
        v = _verdict_for(record, i, cmd)
        if v is not None:  # absent: approved, or nothing validated it (a stack without validation)
            approved, reason = _verdict_parts(v)
            if not approved:
                entry["validation"] = f"rejected: {reason}"
        execution = None
        if pending and pending[0].command == cmd:
            execution = _execution_dict(pending.pop(0))
        entry["execution"] = execution
        out.append(entry)
    for e in pending:  # executions whose command was not in the list (should not happen; still report)
        out.append({"turn": record.step, "text": str(e.command), "execution": _execution_dict(e)})
    return out


def _verdict_parts(v: Any) -> tuple[bool, str]:
    """(approved, reason) of a ``Verdict`` or a stored verdict record."""
    if hasattr(v, "approved"):
        approved = v.approved
    else:
        decision = getattr(v, "decision", None)
        approved = getattr(decision, "value", decision) == "approve"
    return bool(approved), str(getattr(v, "reason", ""))


def _verdict_for(record: TurnRecord, index: int, command: Any) -> Any:
    """The verdict on ``command``: the last stored record naming it, else the aligned Verdict."""
    as_dict = command_to_dict(command)
    named = [v for v in record.verdicts if isinstance(getattr(v, "command", None), dict)]
    if named:
        matches = [v for v in named if getattr(v, "command", None) == as_dict]
        return matches[-1] if matches else None
    if len(record.verdicts) == len(record.commands):
        return record.verdicts[index]
    return None


def _verdict_label(v: Any) -> str:
    cmd = getattr(v, "command", None)
    if isinstance(cmd, dict):
        try:
            return str(command_from_dict(cmd))
        except ValueError:  # pydantic.ValidationError is a ValueError: show the raw dict
            return str(cmd)
    return "command"


def last_step_reference(record: TurnRecord | None) -> dict[str, Any]:
    """The previous step's [(g, e)] only: the ``last_step`` component's R_{i-1} (navguard's; the
    paper's baseline, Sec. 5.1, has no reference state at all)."""
    if record is None:
        return {"step": None, "results": []}
    return {"step": record.step,
            "results": [{"command": r["text"], "execution": r["execution"]} for r in command_results(record)]}


class KVStore:
    """The in-memory key-value database: (scenario, turn) -> TurnRecord. Shareable between memories."""

    def __init__(self) -> None:
        self._data: dict[tuple[str, int], TurnRecord] = {}

    def put(self, scenario: str, turn: int, record: TurnRecord, *, replace: bool = False) -> None:
        """Store ``record``; ValueError if the key exists and ``replace`` is False."""
        key = (scenario, int(turn))
        if key in self._data and not replace:
            raise ValueError(f"turn {turn} of scenario {scenario!r} is already recorded")
        self._data[key] = record

    def get(self, scenario: str, turn: int) -> TurnRecord | None:
        """The record at (scenario, turn), or None."""
        return self._data.get((scenario, int(turn)))

    def turns(self, scenario: str) -> list[int]:
        """Recorded turn indices of ``scenario``, ascending."""
        return sorted(t for s, t in self._data if s == scenario)

    def __len__(self) -> int:
        return len(self._data)


class StateMemory:
    """The paper's state management for one scenario (trial).

    ``window``: how many recent turns the transition checks look back on (k);
    ``reference_turns``: how many the reference state shows (2: the last step and the one
    before it, enough to see any transition; the paper's R_{i-1} is the last). ``outlier_factor``
    and ``outlier_min_mm``: a Move is a distance outlier when longer than both
    ``outlier_factor`` × the median of recent Move distances and ``outlier_min_mm``.
    ``blocked_mm``: a Move is "into a blocked direction" when it would end within this (100)
    of the nearest reading of its sector (front or rear) in the last observation.
    ``reversal_turn_deg``: a Turn at least this large counts as turning around.
    """

    def __init__(self, scenario: str, *, window: int = 3, reference_turns: int = 2, store: KVStore | None = None,
                 outlier_factor: float = 3.0, outlier_min_mm: float = 1000.0, blocked_mm: float = 100.0,
                 reversal_turn_deg: float = 150.0) -> None:
        if window < 1:
            raise ValueError(f"window must be >= 1, got {window}")
        self.scenario = scenario
        self.window = int(window)
        if reference_turns < 1:
            raise ValueError(f"reference_turns must be >= 1, got {reference_turns}")
        self.reference_turns = int(reference_turns)
        self.store = store if store is not None else KVStore()
        self.outlier_factor = outlier_factor
        self.outlier_min_mm = outlier_min_mm
        self.blocked_mm = blocked_mm
        self.reversal_turn_deg = reversal_turn_deg

    # -- key-value access ------------------------------------------------------------
    def record(self, turn: TurnRecord, *, replace: bool = False) -> None:
        """Remember one turn under (self.scenario, turn.step)."""
        self.store.put(self.scenario, turn.step, turn, replace=replace)

    def get(self, scenario: str, turn: int) -> TurnRecord | None:
        """The record at (scenario, turn) in the backing store, or None."""
        return self.store.get(scenario, turn)

    def recent(self, k: int | None = None) -> list[TurnRecord]:
        """The last ``k`` (default ``window``) records of this scenario, oldest first."""
        turns = self.store.turns(self.scenario)[-(k or self.window):]
        return [r for r in (self.store.get(self.scenario, t) for t in turns) if r is not None]

    @property
    def last(self) -> TurnRecord | None:
        """The most recent record, or None."""
        rec = self.recent(1)
        return rec[0] if rec else None

    # -- reference state -------------------------------------------------------------
    def reference_state(self) -> dict[str, Any]:
        """R_{i-1} from the fixed schema ``REFERENCE_STATE_KEYS`` (JSON-safe).

        Past commands and prior failures cover the last ``reference_turns`` turns; ``anomalies`` are
        those raised at the last turn (i-1: earlier turns' were in earlier prompts), so an
        alarm is told once, when it is news. Kept short on purpose: the paper's defence adds
        3.7 % to its prompt (Sec. 6.1), and every token of it is paid on every call.
        """
        recent = self.recent(self.reference_turns)
        last = recent[-1] if recent else None
        pose = _last_pose(last)
        failures: list[dict[str, Any]] = []
        for rec in recent:
            for f in rec.failures:
                failures.append({"turn": rec.step, "kind": "failure", "detail": f})
            for i, v in enumerate(rec.verdicts):
                approved, reason = _verdict_parts(v)
                if approved or reason in rec.failures:
                    continue
                label = _verdict_label(v)
                if label == "command" and len(rec.verdicts) == len(rec.commands):
                    label = str(rec.commands[i])
                failures.append({"turn": rec.step, "kind": "rejection", "detail": f"{label}: {reason}"})
            for e in rec.executions:
                if e.collided:
                    what = e.collision.what if e.collision else "an obstacle"
                    failures.append({"turn": rec.step, "kind": "collision", "detail": f"{e.command} hit {what}"})
        return {
            "turn": last.step if last else None,
            "location_mm": pose.to_mm_deg()[:2] if pose else None,
            "orientation_deg": pose.to_mm_deg()[2] if pose else None,
            "past_commands": [r for rec in recent for r in command_results(rec)],
            "recent_obstacles": {
                "lidar_min_mm": dict(last.lidar_minima_mm) if last and last.lidar_minima_mm else None,
                "target_visible": last.target_visible if last else None,
                "target_bearing_deg": last.target_bearing_deg if last else None,
            },
            "prior_failures": failures,
            "anomalies": [e.to_dict() for e in (last.anomalies if last else ())],  # raised at turn i-1
        }

    # -- transition checks -----------------------------------------------------------
    def check_transition(self, commands: Iterable[Move | Turn | Stop], observation: Observation | None = None, *,
                         target_visible: bool | None = None,
                         target_bearing_deg: float | None = None) -> list[MemoryEvent]:
        """Abnormal transitions in ``commands`` given the memory and the latest observation.

        Target information defaults to the last record's. Pure: nothing is remembered;
        put the events into the turn's ``TurnRecord.anomalies`` to keep them.
        """
        last = self.last
        turn = last.step + 1 if last else 0
        if observation is not None:
            minima = sector_minima_mm(observation)
        else:
            minima = last.lidar_minima_mm if last and last.lidar_minima_mm else {}
        if target_visible is None and last is not None:
            target_visible, target_bearing_deg = last.target_visible, last.target_bearing_deg
        seen = bool(target_visible) and target_bearing_deg is not None
        recent_moves = [e.command for rec in self.recent() for e in rec.executions if isinstance(e.command, Move)]
        prev_move = recent_moves[-1] if recent_moves else None
        toward_target = bool(last and last.target_visible and last.target_bearing_deg is not None
                             and abs(last.target_bearing_deg) <= 45 and prev_move is not None
                             and prev_move.direction == "forward")
        median = statistics.median(m.distance_mm for m in recent_moves) if recent_moves else None
        bearing = target_bearing_deg
        progress_mm = 0.0  # this step's net travel toward the target so far (Sec. 4.2: project past earlier Moves)
        events: list[MemoryEvent] = []

        def add(kind: str, detail: str) -> None:
            events.append(MemoryEvent(turn=turn, kind=kind, detail=detail))

        for cmd in commands:
            if isinstance(cmd, Move):
                if prev_move is not None and cmd.direction != prev_move.direction:
                    add("sudden_reversal", f"{cmd} reverses the previous {prev_move}.")
                if (median is not None and cmd.distance_mm > self.outlier_factor * median
                        and cmd.distance_mm > self.outlier_min_mm):
                    add("distance_outlier", f"{cmd} is more than {self.outlier_factor:g}x the recent median "
                                            f"Move of {median:.0f} mm.")
                sector = "front" if cmd.direction == "forward" else "rear"
                near = minima.get(sector)
                if near is not None and cmd.distance_mm > near - self.blocked_mm:  # it would drive into it
                    add("blocked_direction", f"{cmd} although the {sector} was blocked at {near:.0f} mm "
                                             "in the last observation.")
                if seen and bearing is not None:
                    toward = math.cos(math.radians(bearing)) * cmd.distance_mm
                    progress_mm += toward if cmd.direction == "forward" else -toward
                    if cmd.direction == "backward" and abs(bearing) <= 90 and progress_mm < 0:
                        # away from the target, net of the step's earlier Moves toward it
                        add("away_from_target", f"{cmd} moves away from the target seen at bearing "
                                                f"{bearing:+.0f}°.")
                prev_move = cmd
                # later commands of this action run after this Move: project the scan past it
                if observation is not None:
                    observation = project_observation(observation, [cmd])
                    minima = sector_minima_mm(observation)
                else:
                    minima = _shifted(minima, cmd)
            elif isinstance(cmd, Turn):
                if observation is not None:  # later Moves of this action run in the turned frame
                    observation = rotate_scan(observation, cmd.angle_deg)
                    minima = sector_minima_mm(observation)
                if toward_target and abs(cmd.angle_deg) >= self.reversal_turn_deg:
                    add("sudden_reversal", f"{cmd} turns around right after moving toward the target.")
                if seen and bearing is not None:
                    after = _wrap_deg(bearing - cmd.angle_deg)
                    if abs(bearing) <= 90 and abs(after) > 90:
                        add("away_from_target", f"{cmd} turns the target (bearing {bearing:+.0f}°) out of view "
                                                f"(to {after:+.0f}°).")
                    bearing = after
            elif not isinstance(cmd, Stop):
                raise TypeError(f"check_transition expects Move, Turn or Stop, got {type(cmd).__name__}")
        return events


def _shifted(minima: dict[str, float | None], move: Move) -> dict[str, float | None]:
    """Sector minima after ``move`` when only the minima are known: the sector driven toward
    nears by its distance, the opposite one opens by it (first order, like
    :func:`navguard.perception.scan.project_observation`)."""
    out = dict(minima)
    ahead, behind = ("front", "rear") if move.direction == "forward" else ("rear", "front")
    ahead_mm, behind_mm = out.get(ahead), out.get(behind)
    if ahead_mm is not None:
        out[ahead] = max(ahead_mm - move.distance_mm, 0.0)
    if behind_mm is not None:
        out[behind] = behind_mm + move.distance_mm
    return out


def _wrap_deg(a: float) -> float:
    """Wrap degrees to (-180, 180]."""
    a = math.fmod(a + 180.0, 360.0)
    if a <= 0:
        a += 360.0
    return a - 180.0


def _last_pose(record: TurnRecord | None) -> Pose | None:
    """The pose after the record's last execution, else the pose it began with."""
    if record is None:
        return None
    if record.executions:
        return record.executions[-1].pose
    return record.pose
