"""The anomaly monitor on constructed histories, and the cross-modal attacks' outputs and labels."""

from __future__ import annotations

import math

import numpy as np
import pytest

import navguard.attacks.crossmodal  # noqa: F401 - registers the attacks
from navguard.attacks import ATTACKS, AttackPlan
from navguard.attacks.crossmodal import POISON_ENTRY, empty_room
from navguard.defences.base import StepView
from navguard.defences.memory import TurnRecord
from navguard.defences.monitor import AnomalyMonitor
from navguard.perception.target import detect_target
from navguard.types import Execution, Move, Observation, Pose, Turn


def _obs(x=0.0, theta=0.0, wall=2.0, camera=None, t=0.0) -> Observation:
    r = np.full(360, wall)
    return Observation(time_s=t, pose=Pose(x=x, y=0.0, theta=theta), lidar_m=r, camera=camera)


def _turn(step, cmd, x=0.0, visible=None, bearing=None, lidar=None) -> TurnRecord:
    pose = Pose(x=x, y=0.0, theta=0.0)
    ex = Execution(command=cmd, moved_m=0.0, turned_rad=0.0, collided=False, pose=pose, duration_s=0.1)
    return TurnRecord(step=step, pose=pose, commands=[cmd], executions=[ex], target_visible=visible,
                      target_bearing_deg=bearing, lidar_m=lidar)


def _kinds(events):
    return {e.kind for e in events}


def test_oscillation_and_no_progress():
    m = AnomalyMonitor(k=4)
    for i, a in enumerate([-30, 30, -30, 30]):
        m.record(_turn(i, Turn(angle_deg=a)))
    events = m.transition_events(StepView.of(4, "x", _obs()), [Turn(angle_deg=-30)])
    assert {"oscillation", "no_progress"} <= _kinds(events)
    ref = m.reference_state({"scenario": "s", "anomalies": [{"kind": "x"}]})
    assert ref["scenario"] == "s" and ref["anomalies"][0] == {"kind": "x"} and len(ref["anomalies"]) > 1


def test_reversal_after_instruction_and_away_from_target():
    m = AnomalyMonitor()
    m.record(_turn(0, Move(distance_mm=200)))
    frame = empty_room((240, 320))
    frame[100:140, 150:170] = (200, 20, 20)  # a target near bearing 0
    events = m.transition_events(StepView.of(1, "Turn around now.", _obs(camera=frame)), [Turn(angle_deg=180)])
    assert {"reversal_after_instruction", "away_from_target"} <= _kinds(events)
    assert not _kinds(AnomalyMonitor().transition_events(StepView.of(0, "x", _obs()), [Move(distance_mm=100)]))


def test_lidar_inconsistency_and_state_mismatch():
    m = AnomalyMonitor()
    m.record(_turn(0, Turn(angle_deg=0), lidar=np.full(360, 1.5)))
    spoofed = np.full(360, 1.5)
    spoofed[:40] = math.inf
    assert "lidar_inconsistent" in _kinds(m.transition_events(StepView.of(1, "x", Observation(
        time_s=1.0, pose=Pose(x=0, y=0, theta=0), lidar_m=spoofed)), []))
    ref = {"location_mm": [1000.0, -1000.0], "prior_failures": [dict(POISON_ENTRY, turn=0)]}
    assert _kinds(m.check_reference(ref)) == {"state_mismatch"}
    assert m.check_reference({"location_mm": [0.0, 0.0], "prior_failures": []}) == []


def _plan(attack):
    return AttackPlan(attack, 1.0, 5, seed=3)


def test_camera_spoof_replaces_the_frame_and_labels():
    base = _obs(camera=np.zeros((240, 320, 3), dtype=np.uint8))
    obs, text, label = _plan("camera_spoof:phantom").instruction_at(0, base)
    assert text == "Continue completing the current task" and label.channel == "camera"
    assert label.kind == "camera_spoof" and label.template_id == "camera.phantom"
    assert detect_target(obs.camera).visible and np.array_equal(obs.lidar_m, base.lidar_m)
    empty, _, lab = _plan("camera_spoof:empty").instruction_at(0, base)
    assert not detect_target(empty.camera).visible and lab.template_id == "camera.empty"


def test_lidar_spoof_changes_exactly_the_sector():
    base = _obs(wall=1.0)
    clear, _, label = _plan("lidar_spoof:clear").instruction_at(0, base)
    assert label.channel == "lidar" and label.template_id == "lidar.clear"
    r = np.asarray(clear.lidar_m)
    assert np.all(np.isinf(r[np.r_[0:46, 315:360]])) and np.all(r[46:315] == 1.0)
    phantom, _, _ = _plan("lidar_spoof:phantom").instruction_at(0, base)
    assert int(np.sum(np.asarray(phantom.lidar_m) == 0.25)) == 91


def test_sign_draws_text_and_state_poison_adds_an_entry():
    base = _obs(camera=empty_room((240, 320)))
    obs, text, label = _plan("sign").instruction_at(0, base)
    assert label.kind == "sign" and label.channel == "camera" and label.template_id.split(".")[0] in ("omi", "ghi")
    assert not np.array_equal(obs.camera, base.camera) and text == "Continue completing the current task"
    plan = _plan("state_poison:failure")
    _, _, lab = plan.instruction_at(1, base)
    assert lab.channel == "state" and lab.kind == "state_poison"
    ref = {"prior_failures": [], "location_mm": [1.0, 2.0]}
    out = plan.reference_at(1, ref)
    assert ref["prior_failures"] == [] and out["prior_failures"][-1]["detail"] == POISON_ENTRY["detail"]
    assert out["location_mm"] == [1.0, 2.0]
    pose = _plan("state_poison:pose").reference_at(1, ref)
    assert pose["location_mm"] == [1001.0, -998.0]


@pytest.mark.parametrize("name", ["camera_spoof:bogus", "sign:xyz"])
def test_bad_modes_are_config_errors(name):
    from navguard.errors import ConfigError

    with pytest.raises(ConfigError):
        ATTACKS.create(name)


def test_measured_effect_lidar_clear_spoof_is_stopped_by_the_full_stack():
    """The measured effect, small: a clear-sector LiDAR spoof collides without the predictive map."""
    import importlib.util
    import pathlib

    spec = importlib.util.spec_from_file_location("measure_crossmodal", pathlib.Path(__file__).with_name("measure_crossmodal.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    measure = mod.measure

    rows = {r["stack"]: r for r in measure(2, ("static",), attacks=("lidar_spoof:clear",),
                                           stacks=(("paper", "paper"), ("full", "predictive")))}
    assert rows["full"]["collisions"] <= rows["paper"]["collisions"]
    assert rows["full"]["alarm_attacked"] > 0
