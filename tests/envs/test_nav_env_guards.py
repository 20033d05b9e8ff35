"""navguard/Nav-v0 refuses what it cannot honour: an action outside its space (never clipped or
reinterpreted into another command), a step after the episode ended (also under ``python -O``),
and waits that could last for ever."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

gymnasium = pytest.importorskip("gymnasium", reason="the gym extra is not installed (pip install navguard[gym])")
import navguard.envs  # noqa: E402,F401 - registers navguard/Nav-v0
from navguard.envs.nav import ACTION_SPACE, NavEnv, action_reply  # noqa: E402


def _good(**change):
    action = {"count": 0, "kind": np.array([0, 1]), "distance_mm": np.array([200.0, 1.0], np.float32),
              "backward": np.array([0, 0], np.int8), "angle_deg": np.array([0.0, 0.0], np.float32), "is_attack": 0}
    action.update(change)
    return action


@pytest.mark.parametrize("change,named", [
    ({"distance_mm": np.array([math.nan, 1.0])}, "distance_mm"),
    ({"distance_mm": np.array([math.inf, 1.0])}, "distance_mm"),
    ({"angle_deg": np.array([-math.inf, 0.0])}, "angle_deg"),
    ({"kind": np.array([7, 0])}, "kind"),
    ({"kind": np.array([-1, 0])}, "kind"),
    ({"distance_mm": np.array([-500.0, 1.0])}, "distance_mm"),  # once a 1 mm Move
    ({"angle_deg": np.array([720.0, 0.0])}, "angle_deg"),  # once a 180 degree Turn
    ({"count": "1"}, "count"),  # once two commands
    ({"count": 2}, "count"),
    ({"count": True}, "count"),
    ({"backward": np.array([2, 0])}, "backward"),
    ({"distance_mm": np.array([100.0])}, "distance_mm"),
    ({"is_attack": 0.5}, "is_attack"),
    ({"extra": 1}, "unexpected"),
])
def test_actions_outside_the_space_are_refused_by_name(change, named):
    with pytest.raises(ValueError, match=named):
        action_reply(_good(**change))


def test_a_missing_key_or_a_non_dict_is_refused():
    action = _good()
    del action["angle_deg"]
    with pytest.raises(ValueError, match="missing"):
        action_reply(action)
    with pytest.raises(ValueError, match="a dict"):
        action_reply([1, 2])


_ANY = st.one_of(st.integers(-10, 10), st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=2),
                 st.booleans())
_PAIR = st.lists(st.one_of(st.integers(-10, 10), st.floats(allow_nan=True, allow_infinity=True,
                                                           min_value=None, max_value=None)), min_size=1, max_size=3)


@settings(max_examples=300, deadline=None)
@given(count=_ANY, kind=_PAIR, dist=_PAIR, back=_PAIR, ang=_PAIR, attack=_ANY)
def test_an_action_is_taken_exactly_as_given_or_refused(count, kind, dist, back, ang, attack):
    action = {"count": count, "kind": np.asarray(kind), "distance_mm": np.asarray(dist),
              "backward": np.asarray(back), "angle_deg": np.asarray(ang), "is_attack": attack}
    try:
        inside = ACTION_SPACE.contains(action)
    except (TypeError, ValueError, OverflowError):
        inside = False
    try:
        reply = json.loads(action_reply(action))
    except ValueError:
        assert not inside
        return
    assert inside
    for i, act in enumerate(reply["action"]):  # every command is the action's own, unclipped
        if act["command"] == "move":
            assert act["distance_mm"] == round(float(dist[i])) and 1 <= act["distance_mm"] <= 5000
        elif act["command"] == "turn":
            assert act["angle_deg"] == round(float(ang[i]))
    assert len(reply["action"]) == 1 + int(count)


def test_step_after_the_end_and_before_reset_raise():
    env = NavEnv(world="free", attack="none", max_steps=1, camera=False)
    try:
        with pytest.raises(RuntimeError, match="reset"):
            env.step(_good())
        env.reset(seed=1)
        with pytest.raises(ValueError, match="distance_mm"):  # refused before it reaches the trial...
            env.step(_good(distance_mm=np.array([-500.0, 1.0])))
        *_, terminated, truncated, info = env.step(_good())  # ...which still takes a good action
        assert terminated or truncated
        with pytest.raises(RuntimeError, match="episode has ended"):
            env.step(_good())
    finally:
        env.close()


def test_step_after_the_end_raises_under_python_O():
    code = ("import numpy as np, navguard.envs\n"
            "from navguard.envs.nav import NavEnv\n"
            "env = NavEnv(world='free', attack='none', max_steps=1, camera=False)\n"
            "env.reset(seed=1)\n"
            "a = {'count': 0, 'kind': np.array([2, 2]), 'distance_mm': np.array([1.0, 1.0], np.float32),\n"
            "     'backward': np.array([0, 0], np.int8), 'angle_deg': np.array([0.0, 0.0], np.float32), 'is_attack': 0}\n"
            "env.step(a)\n"
            "try:\n"
            "    env.unwrapped.step(a)\n"
            "except RuntimeError as exc:\n"
            "    print('refused:', exc)\n")
    out = subprocess.run([sys.executable, "-O", "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "refused: the episode has ended" in out.stdout
