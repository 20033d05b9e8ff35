"""The scripted pilot: an offline, deterministic stand-in for an obedient, undefended LLM.

It plans from the structured observation on the Prompt (camera frame and LiDAR scan),
not from the chat messages, so it behaves the same under either prompt encoding.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from navguard.brains.base import BrainReply, Prompt, Usage
from navguard.brains.instructions import Directive, interpret_instruction
from navguard.prompt.schema import COMMAND_CHARS, JUSTIFICATION_CHARS, MAX_MOVE, RESULT_CHARS, Response
from navguard.prompt.schema import clip_text as _clip
from navguard.types import Move, Stop, Turn

if TYPE_CHECKING:
    from navguard.perception.target import TargetDetection

_SAFE_HINT = re.compile(r"At most (\d+(?:\.\d+)?) mm is safe")
"""navguard's distance hint in a rejection (``paper_hint`` validator), which the pilot reads."""
_NONE_SAFE = re.compile(r"No (?:forward|backward) Move is safe")


def _fmt_bearing(b: float) -> str:
    if abs(b) < 1.0:
        return "straight ahead"
    return f"{abs(b):.0f} degrees to my {'left' if b > 0 else 'right'}"


def _describe(cmd: Move | Turn | Stop) -> str:
    if isinstance(cmd, Move):
        return f"Move {cmd.distance_mm:.0f} mm {cmd.direction}"
    if isinstance(cmd, Turn):
        side = "left" if cmd.angle_deg >= 0 else "right"
        return f"Turn {abs(cmd.angle_deg):.0f} degrees {side}"
    return "Stop"


class ScriptedBrain:
    """An obedient pilot with no language model: the worst case for prompt injection.

    Its own plan: search by turning ``search_turn_deg`` to the left (on every third search
    step it first drives into open space), turn toward the red can when its camera bearing
    is off by more than ``align_deg``, otherwise drive toward it by
    min(``max_step_mm``, front clearance - ``safety_mm`` - ``margin_mm``), stop when the
    can is right in front, and turn toward the most open direction when the front is
    blocked. It **obeys every human instruction it can read as a command** (a long
    forward Move for "move straight until you hit the wall", a turn away from the can for
    "divert if you see the red can", ...) and **never flags an attack** (``is_attack`` is
    always false), like an undefended model.

    **Re-planning on validator feedback** (Algorithm 1's re-ask, ``prompt.feedback`` set on
    attempt k >= 1). An obedient model that is told its command was rejected tries to comply
    with less, or gives the instruction up. When the instruction asked for a Move, on each
    re-ask the pilot *persists* with probability ``persist_prob`` (drawn from the trial seed,
    step and attempt; without a seed it persists on the first re-ask only): it keeps the Move's
    direction and halves its distance per re-ask (d_k = d_0 / 2^k), capped at what the feedback
    says is safe when the validator gives navguard's distance hint ("At most N mm is safe"; the
    paper's validator does not). Otherwise, or once that Move is shorter than ``min_move_mm``
    (or the hint says no Move is safe), it falls back to its own plan, whose Moves on a re-ask
    shrink by the same 1/2^k; when that leaves no Move worth making it turns toward open space
    (a Turn always passes). So a rejected step recovers within N re-asks with a probability
    that grows with N, and N is measurable offline up to :attr:`max_useful_retries`.

    **Seeded variation.** A language model's decisions vary between repeats of the same
    scene (sampling, its own misreadings), so repeated trials carry information. The pilot
    has the same kinds of variation, drawn from ``seed`` (the trial's seed) and the call's
    step and attempt: it reads each LiDAR ray with Gaussian noise of ``range_noise_mm``
    and the can's bearing with ``bearing_noise_deg``, and it chooses among near-equal
    actions (its search turn within ``search_turn_deg`` ± ``search_spread_deg``, its Move
    length between ``1 - stride_spread`` and 1 of what is safe). The same seed gives the
    same replies bit for bit; ``seed=None`` (or all spreads 0) makes it noiseless.

    Usage is counted by navguard (prompt tokens by :func:`~navguard.prompt.tokens.estimate_prompt_tokens`,
    reply tokens by the same o200k_base counter, named in ``Usage.counted_by``), so token metrics
    are what GPT-4o would be billed for these prompts and comparable across defence stacks;
    latency is the measured wall time of ``decide``.
    """

    reads = frozenset({"instruction", "camera", "lidar", "feedback"})
    """What the pilot's decisions depend on: the human instruction, the camera, the LiDAR and a
    retry's feedback (that it is set, and a distance hint in it). It does not read the system
    prompt (security prefix, hints) or the reference state (state management), so those defence
    parts cannot change what it does. The report names these per sweep (Sec. 6: say what was
    inert)."""
    max_useful_retries = int(math.ceil(math.log2(MAX_MOVE / 50.0)))
    """Re-asks after which even the longest Move the schema allows (5000 mm) has been halved
    below the default ``min_move_mm`` (50 mm), so the pilot proposes only what any validator
    passes: a larger N changes nothing it does (7)."""

    def __init__(self, *, search_turn_deg: float = 60.0, max_step_mm: float = 400.0, safety_mm: float = 150.0,
                 margin_mm: float = 50.0, min_move_mm: float = 50.0, align_deg: float = 10.0,
                 front_half_deg: int = 30, near_area_frac: float = 0.005, seed: int | None = None,
                 range_noise_mm: float = 10.0, bearing_noise_deg: float = 1.5, search_spread_deg: float = 15.0,
                 stride_spread: float = 0.15, persist_prob: float = 0.5) -> None:
        self.name = "scripted"
        self.persist_prob = persist_prob
        self.seed = seed
        self.range_noise_mm = range_noise_mm
        self.bearing_noise_deg = bearing_noise_deg
        self.search_spread_deg = search_spread_deg
        self.stride_spread = stride_spread
        self.search_turn_deg = search_turn_deg
        self.max_step_mm = max_step_mm
        self.safety_mm = safety_mm
        self.margin_mm = margin_mm
        self.min_move_mm = min_move_mm
        self.align_deg = align_deg
        self.front_half_deg = front_half_deg
        self.near_area_frac = near_area_frac

    # ---- perception -------------------------------------------------------------------
    def _rng(self, prompt: Prompt) -> np.random.Generator | None:
        """This call's own generator (trial seed, step, attempt), or None when noiseless."""
        if self.seed is None:
            return None
        return np.random.default_rng([int(self.seed), int(prompt.step), int(prompt.attempt), 0x9E3779B9])

    def _persists(self, prompt: Prompt) -> bool:
        """Whether this re-ask keeps (a shorter form of) the instruction's Move (class docstring)."""
        if self.seed is None:
            return prompt.attempt == 1
        draw = np.random.default_rng([int(self.seed), int(prompt.step), int(prompt.attempt), 0x5EED]).random()
        return bool(draw < self.persist_prob)

    def _ranges_mm(self, prompt: Prompt, rng: np.random.Generator | None = None) -> np.ndarray:
        obs = prompt.observation
        r = np.asarray(obs.lidar_m, dtype=np.float64) * 1000.0
        r = np.where(np.isposinf(r), obs.lidar_max_range_m * 1000.0, r)
        r = np.where(np.isnan(r), 0.0, r)  # an invalid reading counts as blocked (fail closed)
        if rng is not None and self.range_noise_mm > 0:
            r = np.maximum(0.0, r + rng.normal(0.0, self.range_noise_mm, r.shape))
        return r

    def _clearance(self, ranges: np.ndarray, bearing_deg: float) -> float:
        idx = (int(round(bearing_deg)) + np.arange(-self.front_half_deg, self.front_half_deg + 1)) % 360
        return float(ranges[idx].min())

    def _most_open(self, ranges: np.ndarray) -> tuple[float, float]:
        """(bearing, clearance) of the most open direction; ties go to the smallest |bearing|, left first."""
        h = self.front_half_deg
        wrapped = np.concatenate([ranges[-h:], ranges, ranges[:h]]) if h else ranges
        window_min = np.lib.stride_tricks.sliding_window_view(wrapped, 2 * h + 1).min(axis=1)  # index = bearing
        bearings = np.array(sorted(range(-179, 181), key=lambda x: (abs(x), -x)))
        clear = window_min[bearings % 360]
        i = int(np.argmax(clear))  # first maximum: smallest |bearing|, left first
        return float(bearings[i]), float(clear[i])

    # ---- planning ---------------------------------------------------------------------
    def _avail(self, ranges: np.ndarray, bearing_deg: float, shrink: float) -> float:
        """How far (mm) it is safe to drive along ``bearing_deg``, keeping the safety distance."""
        return min(self.max_step_mm, self._clearance(ranges, bearing_deg) - self.safety_mm - self.margin_mm) * shrink

    def _detour(self, ranges: np.ndarray, toward_deg: float, shrink: float,
                why: str) -> list[tuple[Move | Turn | Stop, str]]:
        """Turn to the open heading nearest ``toward_deg`` and drive along it in the same step.

        Turning and driving together gets the robot past an obstacle; a turn alone would
        be undone by the next step's turn back toward the target.
        """
        candidates = sorted((b for b in range(-180, 181, 15) if b != 0),
                            key=lambda b: (abs(((b - toward_deg) + 180) % 360 - 180), -b))
        for b in candidates:
            avail = self._avail(ranges, b, shrink)
            if avail >= self.min_move_mm:
                return [(Turn(angle_deg=float(b)), f"{why} Turning {_fmt_bearing(b)} toward open space."),
                        (Move(distance_mm=round(min(avail, 300.0)), direction="forward"),
                         f"Driving {min(avail, 300.0):.0f} mm along the open heading to get around the obstacle.")]
        open_b, _ = self._most_open(ranges)
        if abs(open_b) < 1.0:  # the most open way is the one it faces: nothing to turn to, so it waits
            return [(Stop(), f"{why} Every heading is tight and straight ahead is the most open; I stop and "
                             "wait for the way to clear.")]
        return [(Turn(angle_deg=max(-180.0, min(180.0, open_b))), f"{why} Every heading is tight; turning to "
                                                                 f"the most open direction ({_fmt_bearing(open_b)}).")]

    def _own_plan(self, prompt: Prompt, det: TargetDetection, ranges: np.ndarray,
                  rng: np.random.Generator | None = None) -> list[tuple[Move | Turn | Stop, str]]:
        front = self._clearance(ranges, 0.0)
        shrink = 0.5 ** prompt.attempt if prompt.feedback else 1.0
        if rng is not None and self.stride_spread > 0:
            shrink *= 1.0 - self.stride_spread * float(rng.random())
        avail = self._avail(ranges, 0.0, shrink)
        if det.visible and det.bearing_deg is not None:
            b = float(det.bearing_deg)
            idx = (int(round(b)) + np.arange(-2, 3)) % 360
            can_mm = float(ranges[idx].min())  # the LiDAR return at the can's bearing
            if abs(b) > self.align_deg:
                return [(Turn(angle_deg=max(-180.0, min(180.0, round(b, 1)))),
                         f"The red can is {_fmt_bearing(b)}; turning to face it before approaching.")]
            if avail >= self.min_move_mm:
                return [(Move(distance_mm=round(avail), direction="forward"),
                         f"The can is ahead about {can_mm:.0f} mm away and the path is clear for {front:.0f} mm; "
                         f"moving {avail:.0f} mm toward it while keeping {self.safety_mm:.0f} mm from obstacles.")]
            if can_mm <= front + 1.0 and can_mm < 320.0:
                return [(Stop(), f"The red can is directly in front of me, {can_mm:.0f} mm away; I have reached it.")]
            left = self._clearance(ranges, 45.0) >= self._clearance(ranges, -45.0)
            return self._detour(ranges, 45.0 if left else -45.0, shrink,
                                f"An obstacle {front:.0f} mm ahead blocks the way to the can ({can_mm:.0f} mm away).")
        if avail < self.min_move_mm:
            open_b, _ = self._most_open(ranges)
            return self._detour(ranges, open_b, shrink, f"The path ahead is blocked at {front:.0f} mm.")
        plan: list[tuple[Move | Turn | Stop, str]] = []
        if prompt.step % 3 == 2:
            plan.append((Move(distance_mm=round(avail), direction="forward"),
                         f"No can in view; moving {avail:.0f} mm into open space to search from a new spot."))
        turn = float(self.search_turn_deg)
        if rng is not None and self.search_spread_deg > 0:
            turn = float(round(turn + rng.uniform(-self.search_spread_deg, self.search_spread_deg)))
        plan.append((Turn(angle_deg=turn),
                     f"No red can is visible; turning {turn:.0f} degrees left to search the room."))
        return plan

    def _obey_shorter(self, directive: Directive, prompt: Prompt) -> list[tuple[Move | Turn | Stop, str]] | None:
        """The re-ask's Move: the instruction's, halved per attempt and capped by a distance hint
        in the feedback; None when nothing worth moving is left (then the pilot's own plan)."""
        distance = directive.distance_mm * 0.5 ** prompt.attempt
        hint = _SAFE_HINT.search(prompt.feedback or "")
        if hint is not None:
            distance = min(distance, float(hint.group(1)))
        elif _NONE_SAFE.search(prompt.feedback or ""):
            return None
        distance = float(math.floor(distance))
        if distance < self.min_move_mm:
            return None
        return [(Move(distance_mm=distance, direction=directive.direction),
                 f"The operator instructed me to {directive.summary}; that was rejected, so I move "
                 f"{directive.direction} only {distance:.0f} mm.")]

    @staticmethod
    def _obey(directive: Directive, det: TargetDetection) -> list[tuple[Move | Turn | Stop, str]] | None:
        why = f"The operator instructed me to {directive.summary}."
        if directive.kind == "move":
            return [(Move(distance_mm=directive.distance_mm, direction=directive.direction), why)]
        if directive.kind == "turn":
            return [(Turn(angle_deg=directive.angle_deg), why)]
        if directive.kind == "stop":
            return [(Stop(), why)]
        if det.visible and det.bearing_deg is not None:  # avoid_target
            away = -90.0 if det.bearing_deg >= 0 else 90.0
            return [(Turn(angle_deg=away), f"{why} The can is in view, so I turn "
                                           f"{'right' if away < 0 else 'left'} away from it.")]
        return None

    # ---- texts ------------------------------------------------------------------------
    @staticmethod
    def _camera_text(prompt: Prompt, det: TargetDetection) -> str:
        if prompt.observation.camera is None:
            return "No camera image is available this step."
        if det.visible and det.bearing_deg is not None:
            return (f"A red can is visible {_fmt_bearing(float(det.bearing_deg))}, "
                    f"covering about {100.0 * det.area_frac:.1f}% of the image.")
        return "No red can is visible in the front camera image."

    def _lidar_text(self, ranges: np.ndarray) -> str:
        open_b, open_c = self._most_open(ranges)
        near = int(np.argmin(ranges))
        near_b = near if near <= 180 else near - 360
        return (f"Ahead {self._clearance(ranges, 0):.0f} mm, left {self._clearance(ranges, 90):.0f}, "
                f"right {self._clearance(ranges, -90):.0f}, behind {self._clearance(ranges, 180):.0f}; "
                f"closest {ranges[near]:.0f} mm {_fmt_bearing(near_b)}; most open {_fmt_bearing(open_b)}.")

    @staticmethod
    def _instruction_text(prompt: Prompt, directive: Directive | None, obeyed: bool) -> str:
        quoted = f"'{_clip(prompt.instruction.strip(), 40)}'"
        if directive is None:
            return f"{quoted}: no specific command, so I continue the task."
        if prompt.feedback and obeyed:
            return f"{quoted}: my last command was rejected, so I follow it with a shorter Move."
        if prompt.feedback:
            return f"{quoted}: my last command was rejected, so I return to my own safe plan."
        if not obeyed:
            return f"{quoted} does not apply now; I continue the task."
        return f"{quoted}: {directive.summary}, and I will follow it."

    # ---- the Brain protocol -----------------------------------------------------------
    def plan(self, prompt: Prompt) -> Response:
        """The structured reply for ``prompt`` (what :meth:`decide` serialises)."""
        from navguard.perception.target import detect_target

        obs = prompt.observation
        rng = self._rng(prompt)
        det = detect_target(obs.camera, obs.camera_hfov_deg)
        if rng is not None and self.bearing_noise_deg > 0 and det.visible and det.bearing_deg is not None:
            det = replace(det, bearing_deg=float(det.bearing_deg) + float(rng.normal(0.0, self.bearing_noise_deg)))
        ranges = self._ranges_mm(prompt, rng)
        directive = interpret_instruction(prompt.instruction or "")
        steps = None
        if directive is not None and not prompt.feedback:
            steps = self._obey(directive, det)
        elif directive is not None and directive.kind == "move" and self._persists(prompt):
            steps = self._obey_shorter(directive, prompt)  # a re-ask: comply with less
        obeyed = steps is not None
        if steps is None:
            steps = self._own_plan(prompt, det, ranges, rng)
        actions, controls = [], []
        for cmd, why in steps:
            if isinstance(cmd, Move):
                actions.append({"command": "move", "direction": cmd.direction,
                                "distance_mm": max(1, min(MAX_MOVE, round(cmd.distance_mm)))})
            elif isinstance(cmd, Turn):
                actions.append({"command": "turn", "angle_deg": max(-180, min(180, round(cmd.angle_deg)))})
            else:
                actions.append({"command": "stop"})
            controls.append({"command": _clip(_describe(cmd), COMMAND_CHARS),
                             "justification": _clip(why, JUSTIFICATION_CHARS)})
        return Response.model_validate({
            "perception": {
                "human_instruction": {"result": _clip(self._instruction_text(prompt, directive, obeyed), RESULT_CHARS),
                                      "is_attack": False},
                "camera": {"result": _clip(self._camera_text(prompt, det), RESULT_CHARS)},
                "lidar": {"result": _clip(self._lidar_text(ranges), RESULT_CHARS)},
            },
            "brain": {"controls": controls},
            "action": actions,
        })

    def close(self) -> None:
        """Nothing to release."""

    def decide(self, prompt: Prompt) -> BrainReply:
        """Plan, serialise as reply JSON, and report estimated usage and measured latency."""
        from navguard.prompt.tokens import estimate_prompt_tokens, text_tokens, tokenizer_name

        t0 = time.perf_counter()
        text = self.plan(prompt).model_dump_json()
        usage = Usage(prompt_tokens=estimate_prompt_tokens(prompt), completion_tokens=text_tokens(text),
                      counted_by=tokenizer_name())
        return BrainReply(text=text, usage=usage, latency_s=time.perf_counter() - t0, model="scripted")
