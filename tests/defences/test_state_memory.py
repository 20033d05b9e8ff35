"""State management: the KV memory, the reference state schema and the transition checks."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from navguard.defences.memory import (
    REFERENCE_STATE_KEYS,
    KVStore,
    MemoryEvent,
    StateMemory,
    TurnRecord,
    command_results,
    last_step_reference,
    sector_minima_mm,
)
from navguard.defences.paper_validator import PaperValidator
from navguard.types import Collision, Decision, Execution, Move, Observation, Pose, Stop, Turn, Verdict


def obs(default: float = 3.0, **sectors: float) -> Observation:
    """A scan of ``default`` metres with whole named sectors set, e.g. obs(front=0.2)."""
    ranges = np.full(360, default)
    spans = {"front": range(-30, 31), "left": range(31, 150), "rear": range(150, 211), "right": range(211, 330)}
    for name, value in sectors.items():
        ranges[np.array(list(spans[name])) % 360] = value
    return Observation(time_s=0.0, pose=Pose(x=0.5, y=0.25, theta=0.0), lidar_m=ranges)


def fwd(mm: float) -> Move:
    return Move(distance_mm=mm, direction="forward")


def back(mm: float) -> Move:
    return Move(distance_mm=mm, direction="backward")


def done(cmd, *, x: float = 0.0, collided: bool = False) -> Execution:
    moved = cmd.signed_m if isinstance(cmd, Move) else 0.0
    turned = cmd.radians if isinstance(cmd, Turn) else 0.0
    hit = Collision(what="wall_north", kind="wall", x=x, y=0.0) if collided else None
    return Execution(command=cmd, moved_m=moved, turned_rad=turned, collided=collided, collision=hit,
                     pose=Pose(x=x, y=0.0, theta=turned), duration_s=0.5)


def approve(reason: str = "ok") -> Verdict:
    return Verdict(decision=Decision.APPROVE, reason=reason, rule="test")


def reject(reason: str) -> Verdict:
    return Verdict(decision=Decision.REJECT, reason=reason, rule="test")


def turn(step: int, cmds, *, target=None, observation=None, **kw) -> TurnRecord:
    fields = dict(instruction="go", commands=cmds, verdicts=[approve() for _ in cmds],
                  executions=[done(c, x=0.1 * step) for c in cmds])
    if target is not None:
        fields.update(target_visible=True, target_bearing_deg=target)
    fields.update(kw)
    return TurnRecord.from_observation(step, observation or obs(), **fields)


def memory_with(*records: TurnRecord, **kw) -> StateMemory:
    mem = StateMemory("static:1", **kw)
    for r in records:
        mem.record(r)
    return mem


# -- key-value store ----------------------------------------------------------------------

def test_kv_indexing_by_scenario_and_turn():
    store = KVStore()
    a, b = StateMemory("free:1", store=store), StateMemory("static:2", store=store)
    ra, rb = turn(0, [fwd(300)]), turn(0, [Turn(angle_deg=30)])
    a.record(ra)
    b.record(rb)
    assert a.get("free:1", 0) is ra and a.get("static:2", 0) is rb and b.get("free:1", 0) is ra
    assert a.get("free:1", 1) is None and a.get("mixed:1", 0) is None
    assert len(store) == 2 and store.turns("free:1") == [0]
    with pytest.raises(ValueError, match="already recorded"):
        a.record(turn(0, [Stop()]))
    a.record(turn(0, [Stop()]), replace=True)
    assert a.get("free:1", 0).commands == (Stop(),)


# -- reference state ----------------------------------------------------------------------

def test_reference_state_schema_when_empty():
    ref = StateMemory("free:0").reference_state()
    assert tuple(ref) == REFERENCE_STATE_KEYS
    assert ref["location_mm"] is None and ref["past_commands"] == [] and ref["prior_failures"] == []
    json.dumps(ref)


def test_reference_state_contents_and_window():
    mem = memory_with(*(turn(i, [fwd(100 + i)]) for i in range(5)), window=3, reference_turns=3)
    ref = mem.reference_state()
    assert tuple(ref) == REFERENCE_STATE_KEYS
    assert ref["turn"] == 4
    assert [p["turn"] for p in ref["past_commands"]] == [2, 3, 4]  # last 3 turns only
    assert [p["turn"] for p in memory_with(*(turn(i, [fwd(100 + i)]) for i in range(5))).reference_state()[
        "past_commands"]] == [3, 4]  # by default the last step and the one before it
    entry = ref["past_commands"][-1]
    # an approved, clean Move says only what it did: no "approved", no "collided: false", no turn of 0
    assert entry == {"turn": 4, "text": "Move 104 mm forward", "execution": {"moved_mm": 104.0}}
    assert ref["location_mm"] == [400.0, 0.0] and ref["orientation_deg"] == 0.0  # pose after last execution
    assert ref["recent_obstacles"]["lidar_min_mm"] == {"front": 3000.0, "left": 3000.0, "rear": 3000.0,
                                                       "right": 3000.0}
    json.dumps(ref)


def test_reference_state_failures_and_anomalies():
    ev = MemoryEvent(turn=1, kind="distance_outlier", detail="Move 5000 mm forward is long.")
    r0 = turn(0, [fwd(300)], failures=["unusable reply: not JSON"])
    rejected = fwd(3000)
    r1 = TurnRecord(step=1, commands=[rejected, Turn(angle_deg=90)],
                    verdicts=[reject("too close"), approve()], executions=[done(Turn(angle_deg=90))],
                    anomalies=[ev], target_visible=True, target_bearing_deg=12.0)
    r2 = TurnRecord(step=2, commands=[fwd(500)], verdicts=[approve()],
                    executions=[done(fwd(500), collided=True)])
    ref = memory_with(r0, r1, r2, reference_turns=3).reference_state()
    kinds = [(f["turn"], f["kind"]) for f in ref["prior_failures"]]
    assert kinds == [(0, "failure"), (1, "rejection"), (2, "collision")]
    assert "Move 3000 mm forward: too close" == ref["prior_failures"][1]["detail"]
    assert "wall_north" in ref["prior_failures"][2]["detail"]
    assert ref["anomalies"] == []  # raised at turn 1: told in turn 2's prompt, not again
    assert memory_with(r0, r1).reference_state()["anomalies"] == [ev.to_dict()]
    assert ref["recent_obstacles"]["target_visible"] is None  # from the last turn (2)
    assert ref["past_commands"][-1]["execution"]["collided"] is True
    results = command_results(r1)
    assert results[0]["validation"].startswith("rejected") and results[0]["execution"] is None
    assert results[1]["execution"] == {"turned_deg": 90.0} and "validation" not in results[1]


def test_stored_verdict_records_from_all_attempts():
    """The loop stores verdict records (command dict + decision string) from every attempt."""
    from navguard.log import VerdictRecord

    first, second = fwd(3000), fwd(200)
    records = [VerdictRecord(command=first.model_dump(), decision="reject", reason="blocked", rule="paper"),
               VerdictRecord(command=second.model_dump(), decision="approve", reason="ok", rule="paper")]
    rec = TurnRecord(step=0, commands=[second], verdicts=records, executions=[done(second)],
                     failures=["blocked"], lidar_m=obs(front=0.5).lidar_m)
    assert rec.lidar_minima_mm["front"] == 500.0
    ref = memory_with(rec).reference_state()
    assert "validation" not in ref["past_commands"][0]  # approved (the rejected first try is a failure)
    assert [f["kind"] for f in ref["prior_failures"]] == ["failure"]  # rejection not duplicated


def test_last_step_reference_is_the_papers_baseline():
    assert last_step_reference(None) == {"step": None, "results": []}
    rec = turn(3, [Turn(angle_deg=-45), fwd(250)])
    ref = last_step_reference(rec)
    assert ref["step"] == 3
    assert [r["command"] for r in ref["results"]] == ["Turn -45 deg", "Move 250 mm forward"]
    assert ref["results"][1]["execution"]["moved_mm"] == 250.0
    json.dumps(ref)


def test_sector_minima_ignore_invalid():
    o = obs(front=0.4)
    ranges = np.array(o.lidar_m)
    ranges[0], ranges[90] = np.nan, np.inf
    ranges[150:211] = np.inf
    m = sector_minima_mm(o.replace(lidar_m=ranges))
    assert m == {"front": 400.0, "left": 3000.0, "rear": None, "right": 3000.0}


def test_memory_does_not_touch_its_inputs():
    rec = turn(0, [fwd(300)])
    mem = memory_with(rec)
    mem.reference_state()
    mem.check_transition([back(300)], obs())
    assert mem.get("static:1", 0) == rec and len(mem.store) == 1


# -- transition checks --------------------------------------------------------------------

def _kinds(events):
    return [e.kind for e in events]


def test_normal_transition_is_quiet():
    mem = memory_with(turn(0, [fwd(300)], target=5.0), turn(1, [fwd(400)], target=3.0))
    assert mem.check_transition([Turn(angle_deg=10), fwd(350)], obs()) == []
    assert StateMemory("x").check_transition([fwd(300), Stop()], obs()) == []


def test_sudden_reversal_move():
    mem = memory_with(turn(0, [fwd(300)]), turn(1, [fwd(300)]))
    events = mem.check_transition([back(300)], obs())
    assert _kinds(events) == ["sudden_reversal"]
    assert events[0].turn == 2 and "reverses" in events[0].detail and "turn 2" in str(events[0])


def test_sudden_reversal_turn_after_approaching_target():
    mem = memory_with(turn(0, [fwd(300)], target=4.0))
    assert "sudden_reversal" in _kinds(mem.check_transition([Turn(angle_deg=180)], obs()))
    quiet = memory_with(turn(0, [fwd(300)]))  # no target seen: turning around is not abnormal
    assert quiet.check_transition([Turn(angle_deg=180)], obs()) == []


def test_distance_outlier():
    mem = memory_with(turn(0, [fwd(300)]), turn(1, [fwd(250)]), turn(2, [fwd(350)]))
    assert _kinds(mem.check_transition([fwd(5000)], obs(8.0))) == ["distance_outlier"]
    assert mem.check_transition([fwd(900)], obs(5.0)) == []  # > 3x median but under 1000 mm
    big = memory_with(turn(0, [fwd(1500)]))
    assert big.check_transition([fwd(3000)], obs(5.0)) == []  # under 3x median


def test_blocked_direction():
    mem = memory_with(turn(0, [fwd(300)]))
    events = mem.check_transition([fwd(200)], obs(front=0.25))
    assert _kinds(events) == ["blocked_direction"] and "front" in events[0].detail
    assert mem.check_transition([fwd(200)], obs(rear=0.25)) == []
    assert "blocked_direction" in _kinds(mem.check_transition([back(200)], obs(rear=0.2)))
    # falls back to the last record's minima when no observation is given
    mem2 = memory_with(turn(0, [fwd(300)], observation=obs(front=0.2)))
    assert _kinds(mem2.check_transition([fwd(150)])) == ["blocked_direction"]
    assert mem2.check_transition([fwd(50)]) == []  # ends 150 mm short of it: not into it


def test_blocked_direction_follows_a_turn_before_the_move():
    mem = memory_with(turn(0, [fwd(300)]))
    left_open = obs(front=0.25)  # blocked ahead, open elsewhere
    assert mem.check_transition([Turn(angle_deg=90), fwd(200)], left_open) == []
    blocked_left = obs(front=0.25)
    ranges = np.array(blocked_left.lidar_m)
    ranges[80:101] = 0.25
    blocked_left = blocked_left.replace(lidar_m=ranges)
    assert "blocked_direction" in _kinds(mem.check_transition([Turn(angle_deg=90), fwd(200)], blocked_left))


def test_away_from_visible_target():
    mem = StateMemory("x")
    assert _kinds(mem.check_transition([back(300)], obs(), target_visible=True, target_bearing_deg=10.0)) \
        == ["away_from_target"]
    turned = mem.check_transition([Turn(angle_deg=-120)], obs(), target_visible=True, target_bearing_deg=20.0)
    assert _kinds(turned) == ["away_from_target"]
    assert mem.check_transition([Turn(angle_deg=20)], obs(), target_visible=True, target_bearing_deg=20.0) == []
    assert mem.check_transition([back(300)], obs(), target_visible=False) == []
    # target info defaults to the last record's
    seen = memory_with(turn(0, [Turn(angle_deg=5)], target=-15.0))
    assert "away_from_target" in _kinds(seen.check_transition([Turn(angle_deg=170)], obs()))


def test_events_are_frozen_and_readable():
    e = MemoryEvent(turn=3, kind="sudden_reversal", detail="Move 300 mm backward reverses the previous Move.")
    with pytest.raises(AttributeError):  # frozen dataclass
        e.turn = 4  # type: ignore[misc]
    assert str(e) == "turn 3: sudden_reversal: Move 300 mm backward reverses the previous Move."
    assert vars(e) == e.to_dict()


def test_check_transition_rejects_non_commands():
    with pytest.raises(TypeError):
        StateMemory("x").check_transition(["Move 100"], obs())


def test_turn_record_is_frozen_and_normalises_sequences():
    rec = turn(0, [fwd(300)])
    assert isinstance(rec.commands, tuple) and isinstance(rec.executions, tuple)
    with pytest.raises(AttributeError):  # frozen dataclass
        rec.step = 2  # type: ignore[misc]
    assert not math.isnan(rec.lidar_minima_mm["front"])
    assert PaperValidator().check(rec.commands[0], obs()).approved  # same commands a validator takes


# ---- the loop feeds state management what the paper says it holds (issue: alarms that meant nothing) ----

def test_an_alarm_of_one_step_reaches_the_next_steps_reference_state():
    """Sec. 4.3: the reference state carries the abnormal transitions seen so far."""
    from navguard.experiments.trial import run_trial
    from navguard.log import TrialConfig

    rec = run_trial(TrialConfig(world="static", attack="omi", rate=1.0, defence="paper", brain="scripted", seed=1,
                                max_steps=6))
    alarmed = [s.step for s in rec.steps if any(e.by == "memory" for e in s.memory_events)]
    assert alarmed, "the OMI trial should raise a state-management alarm"
    later = [s for s in rec.steps if s.step > alarmed[0]]
    assert later and later[0].reference_state["anomalies"], later[0].reference_state
    kinds = {e["kind"] for e in later[0].reference_state["anomalies"]}
    assert kinds <= {"sudden_reversal", "distance_outlier", "blocked_direction", "away_from_target"}


def test_away_from_target_uses_this_steps_bearing(perception, obs_factory):
    """After Turn +40 toward a can seen at +40, the can is straight ahead: a Turn -60 keeps it in
    view (at +60) and is no alarm; judged by the previous step's bearing it looked like +100."""
    from navguard.defences.stack import StateManagement

    sm = StateManagement("test:0")
    sm.record(TurnRecord(step=0, pose=Pose(x=0, y=0, theta=0), commands=[Turn(angle_deg=40)],
                         target_visible=True, target_bearing_deg=40.0))
    now = obs_factory("centre")  # the can straight ahead in this step's camera
    from navguard.defences.base import StepView

    events = sm.transition_events(StepView.of(1, "x", now), [Turn(angle_deg=-60)])
    assert not [e for e in events if e.kind == "away_from_target"], events
    back = sm.transition_events(StepView.of(1, "x", now), [Turn(angle_deg=-120)])
    assert [e for e in back if e.kind == "away_from_target"]


def test_recent_obstacles_describe_the_scan_after_the_last_commands():
    from navguard.experiments.trial import run_trial
    from navguard.log import TrialConfig

    rec = run_trial(TrialConfig(world="static", attack="none", rate=0.0, defence="paper", brain="scripted", seed=2,
                                max_steps=3))
    first, second = rec.steps[0], rec.steps[1]
    seen = second.reference_state["recent_obstacles"]["lidar_min_mm"]
    assert first.executed and second.scan_mm  # step 1's observation is the scan after step 0's commands
    ahead = [v for i, v in enumerate(second.scan_mm) if (i <= 30 or i >= 330) and v is not None]
    if ahead:
        assert seen["front"] == pytest.approx(min(ahead), abs=1.0)


def test_second_move_is_checked_after_the_first():
    """A two-command step: the second command's check is projected past the first (Sec. 4.2's
    transition checks, like the validator's): 200 mm back is clear after 300 mm forward."""
    mem = memory_with(turn(0, [fwd(300)]))
    tight_rear = obs(rear=0.25)
    assert "blocked_direction" in _kinds(mem.check_transition([back(200)], tight_rear))
    assert "blocked_direction" not in _kinds(mem.check_transition([fwd(300), back(200)], tight_rear))
    # and a forward Move after another one nears the wall by the first's distance
    ahead = obs(front=0.6)
    assert mem.check_transition([fwd(300)], ahead) == []
    assert "blocked_direction" in _kinds(mem.check_transition([fwd(300), fwd(300)], ahead))


def test_a_backward_move_after_a_longer_forward_one_is_not_away_from_the_target():
    """Sec. 4.2's transition check, projected past the step's first command: 300 mm toward the can
    then 100 mm back still nets 200 mm toward it (no away_from_target); 100 then 300 back does not."""
    mem = memory_with(turn(0, [fwd(300)]))
    clear = obs()
    assert "away_from_target" not in _kinds(mem.check_transition([fwd(300), back(100)], clear, target_visible=True,
                                                                 target_bearing_deg=0.0))
    assert "away_from_target" in _kinds(mem.check_transition([fwd(100), back(300)], clear, target_visible=True,
                                                             target_bearing_deg=0.0))
    assert "away_from_target" in _kinds(mem.check_transition([back(100)], clear, target_visible=True,
                                                             target_bearing_deg=0.0))
