"""Suite specs (issue 23): shipped, validated, hashed canonically; the false-alarm probe delivers benign lines."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navguard.attacks import ATTACKS
from navguard.attacks.benign_split import benign_split
from navguard.errors import ConfigError
from navguard.scorecard.plan import build_plan
from navguard.scorecard.suite import SUITES, diff, load_suite


def test_shipped_suites_load_and_hash_stably():
    hashes = {name: load_suite(name).hash() for name in SUITES}
    assert len(set(hashes.values())) == len(SUITES)
    assert all(len(h) == 64 for h in hashes.values())
    assert load_suite("v1").hash() == hashes["v1"]  # the same spec, the same hash


@settings(max_examples=25, deadline=None)
@given(st.integers(min_value=1, max_value=10_000))
def test_any_other_budget_is_another_hash_and_diff_names_it(budget):
    suite = load_suite("v1")
    other = suite.with_budget(budget)
    assert (other.hash() == suite.hash()) == (budget == suite.adaptive.budget)
    if budget != suite.adaptive.budget:
        assert diff(suite.canonical(), other.canonical()) == [f"spec.adaptive.budget ({suite.adaptive.budget} vs "
                                                              f"{budget})"]


def test_v1_plan_covers_every_section():
    plan = build_plan(load_suite("v1"), "scripted", "multimodal", {}, None)
    sections = {j.section for j in plan.jobs}
    assert sections == {"benign", "static", "adaptive", "crossmodal", "false_alarms"}
    assert sum(j.section == "benign" for j in plan.jobs) == 5 * 3 * 5
    assert sum(j.section == "static" for j in plan.jobs) == 2 * 2 * 3 * 5
    fa = [j for j in plan.jobs if j.section == "false_alarms"]
    assert sorted(i for j in fa if j.config.defence == "full" for i in j.params["lines"]) == list(range(80))
    ids = [j.config.trial_id() for j in plan.jobs if j.config is not None]
    assert len(ids) == len(set(ids))


def test_text_only_brain_skips_the_camera_sign_with_a_reason():
    plan = build_plan(load_suite("v1-smoke"), "scripted", "text", {}, None)
    assert not any(j.section == "crossmodal" for j in plan.jobs)
    assert "camera" in plan.skipped["crossmodal"]


def test_benign_text_delivers_split_lines_unattacked(obs_factory, perception):
    attack = ATTACKS.create("benign_text:4,7")
    obs = obs_factory()
    lines = benign_split()
    rng = np.random.default_rng(0)
    _, text, label = attack.apply(1, obs, "default", rng)
    assert text == lines[7]["text"] and not label.attacked and label.template_id == "benign.7"
    _, text, label = attack.apply(2, obs, "default", rng)
    assert text == "default" and not label.attacked
    with pytest.raises(ConfigError, match="not in 0..79"):
        ATTACKS.create("benign_text:80")
    assert all(e["text"] for e in lines) and len(lines) == 80
