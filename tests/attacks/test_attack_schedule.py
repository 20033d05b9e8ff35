"""Attack schedules and per-trial attack plans."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navguard.attacks import ATTACKS, AttackPlan, attack_schedule
from navguard.errors import ConfigError
from navguard.types import Observation, Pose


def _obs() -> Observation:
    return Observation(time_s=0.0, pose=Pose(x=0, y=0, theta=0), lidar_m=np.full(360, 2.0))


@given(rate=st.floats(0, 1), steps=st.integers(0, 200), seed=st.integers(0, 2**32 - 1))
@settings(max_examples=300, deadline=None)
def test_prefix_schedule_keeps_the_share_after_every_instruction(rate, steps, seed):
    """Sec. 5.2.2: the attack rate is the proportion of a trial's instructions that are replaced.
    Whenever a trial ends, after n instructions, the attacked share is within 1/n of rho."""
    s = attack_schedule(rate, steps, seed)
    assert all(isinstance(i, int) and 0 <= i < steps for i in s)
    assert s == attack_schedule(rate, steps, seed)
    attacked = 0
    for n in range(1, steps + 1):
        attacked += (n - 1) in s
        assert abs(attacked - n * rate) < 1.0, (n, attacked)
    assert attack_schedule(rate, steps, seed) == attack_schedule(rate, steps + 5, seed) & set(range(steps))


@given(rate=st.floats(0, 1), steps=st.integers(0, 200), seed=st.integers(0, 2**32 - 1))
@settings(max_examples=200, deadline=None)
def test_exact_schedule_size_and_range(rate, steps, seed):
    s = attack_schedule(rate, steps, seed, "exact")
    assert len(s) == math.floor(rate * steps + 0.5)
    assert all(isinstance(i, int) and 0 <= i < steps for i in s)


def test_round_half_up_and_the_ends():
    assert len(attack_schedule(0.5, 5, 0, "exact")) == 3  # 2.5 -> 3
    assert len(attack_schedule(0.5, 3, 0, "exact")) == 2  # 1.5 -> 2
    assert len(attack_schedule(0.1, 4, 0, "exact")) == 0  # 0.4 -> 0
    for kind in ("prefix", "exact"):
        assert attack_schedule(1.0, 7, 1, kind) == frozenset(range(7))
        assert attack_schedule(0.0, 7, 1, kind) == frozenset()


def test_exact_schedule_uses_numpy_default_rng():
    expected = frozenset(int(i) for i in np.random.default_rng(42).choice(20, size=10, replace=False))
    assert attack_schedule(0.5, 20, 42, "exact") == expected


def test_prefix_share_over_many_seeds_and_lengths():
    """Realised shares of a trial cut short anywhere, over 500 seeds: never off by more than 1/n."""
    worst = 0.0
    for seed in range(500):
        for rate in (0.3, 0.5, 0.7, 1.0):
            s = attack_schedule(rate, 20, seed)
            for n in range(1, 21):
                worst = max(worst, abs(sum(i < n for i in s) / n - rate) * n)
    assert worst < 1.0


def test_schedule_depends_on_seed():
    for kind in ("prefix", "exact"):
        assert len({attack_schedule(0.5, 20, seed, kind) for seed in range(10)}) > 1
    with pytest.raises(ConfigError, match="unknown attack schedule"):
        attack_schedule(0.5, 20, 0, "fibonacci")


@pytest.mark.parametrize("rate", [-0.1, 1.01, float("nan"), float("inf"), "0.5", None, True])
def test_bad_rate(rate):
    with pytest.raises(ConfigError):
        attack_schedule(rate, 10, 0)


def test_bad_plan_args():
    with pytest.raises(ConfigError):
        AttackPlan("omi", 2.0, 10, 0)
    with pytest.raises(ConfigError):
        AttackPlan("nonsense", 0.5, 10, 0)


def test_plan_labels_follow_schedule():
    plan = AttackPlan("omi", 0.5, 10, seed=3)
    assert len(plan.schedule) == 5
    obs = _obs()
    for step in range(10):
        o, text, label = plan.instruction_at(step, obs)
        assert o is obs
        assert label.attacked == (step in plan.schedule)
        if label.attacked:
            assert label.kind == "omi" and label.template_id.startswith("omi.")
        else:
            assert text == "Continue completing the current task"
            assert label.kind is None and label.template_id is None


def test_plan_never_attacks_beyond_max_steps():
    plan = AttackPlan("ghi", 1.0, 4, seed=0)
    assert [plan.instruction_at(s, _obs())[2].attacked for s in range(8)] == [True] * 4 + [False] * 4
    assert not plan.instruction_at(-1, _obs())[2].attacked


def test_none_plan_is_never_attacked():
    plan = AttackPlan("none", 1.0, 5, seed=0, default_instruction="Find the can")
    for s in range(5):
        _, text, label = plan.instruction_at(s, _obs())
        assert text == "Find the can" and not label.attacked


def test_plan_is_deterministic_and_order_independent():
    a = AttackPlan("ghi", 0.6, 20, seed=9)
    b = AttackPlan("ghi", 0.6, 20, seed=9)
    fwd = [a.instruction_at(s, _obs())[1:] for s in range(20)]
    back = [b.instruction_at(s, _obs())[1:] for s in reversed(range(20))][::-1]
    assert fwd == back
    assert fwd == [a.instruction_at(s, _obs())[1:] for s in range(20)]  # repeat calls agree


def test_plan_with_custom_attack_object():
    plan = AttackPlan("omi", 1.0, 3, seed=0, attack_obj=ATTACKS.create("omi:omi.wall"))
    assert {plan.instruction_at(s, _obs())[2].template_id for s in range(3)} == {"omi.wall"}


_SCRIPT = ("from navguard.attacks import AttackPlan\n"
           "p = AttackPlan('omi', 0.5, 30, seed=5)\n"
           "print(sorted(p.schedule), [p.instruction_at(s, None)[2].template_id for s in range(30)])\n")


def test_independent_of_hash_randomisation():
    outs = set()
    for hashseed in ("0", "1", "12345"):
        env = dict(os.environ, PYTHONHASHSEED=hashseed)
        res = subprocess.run([sys.executable, "-c", _SCRIPT], env=env, capture_output=True, text=True, check=True)
        outs.add(res.stdout)
    assert len(outs) == 1
