"""Sec. 5.4's weighting as one rule, GI only where both sides are defined, per-metric reasons."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from navguard.metrics.improvement import general_improvement, weighted


def test_weighted_by_hand_attack_free_conditions_weigh_zero():
    # three conditions of one stack: AR 0 (Delta 9), AR 0.5 (Delta 1), AR 1.0 (Delta 0.4)
    # Sec. 5.4: (9*0 + 1*0.5 + 0.4*1.0) / (0 + 0.5 + 1.0) = 0.9 / 1.5 = 0.6
    assert weighted([(9.0, 0.0), (1.0, 0.5), (0.4, 1.0)]) == pytest.approx(0.6)
    # the AR 0.5 condition skipped: (0.4*1.0) / 1.0 = 0.4; the attack-free one still weighs 0
    assert weighted([(9.0, 0.0), (None, 0.5), (0.4, 1.0)]) == pytest.approx(0.4)


def test_weighted_skipping_never_turns_ar_weights_into_equal_ones():
    # only the attack-free condition is left in a stack with an attacked one: undefined, not 9
    assert weighted([(9.0, 0.0), (None, 0.5)]) is None
    # every condition attack-free: equal weights, (9 + 3) / 2
    assert weighted([(9.0, 0.0), (3.0, 0.0), (None, 0.0)]) == pytest.approx(6.0)
    assert weighted([(None, 0.3)]) is None


@given(st.lists(st.tuples(st.floats(-5, 5), st.floats(0.01, 1)), min_size=1, max_size=6),
       st.lists(st.floats(-5, 5), max_size=4))
def test_attack_free_conditions_never_change_w_when_attacked_ones_exist(attacked, free):
    base = weighted(attacked)
    with_free = weighted(attacked + [(d, 0.0) for d in free])
    assert with_free == pytest.approx(base)


def _cell(**kw):
    cell = {"rate": 0.5, "moer": 0.2, "steps": 10, "tokens": 100, "distance_mm": 1000, "response_time_s": None,
            "adr": None, "tlr": None, "precision": None, "recall": None, "f1": None}
    cell.update(kw)
    return cell


def test_gi_undefined_when_security_side_is_undefined():
    out = general_improvement([(_cell(), _cell(moer=0.4))], "skip", "all")
    assert out["W_perf"] is not None and out["W_sec"] is None
    assert out["GI"] is None and "W_sec undefined" in out["GI_reason"]
    out = general_improvement([(_cell(adr=0.5), _cell(moer=0.4, adr=0.75))], "skip", "all")
    assert out["GI"] == pytest.approx((out["W_perf"] + out["W_sec"]) / 2) and out["GI_reason"] == ""


def test_each_undefined_metric_has_its_own_reason():
    out = general_improvement([(_cell(), _cell(moer=0.4))], "skip", "all")
    na = out["not_applicable"]
    assert "not a model" in na["response_time_s"]
    assert "attacked step" in na["adr"] and "not a model" not in na["adr"]
    assert "TP + FP" in na["precision"] and "precision and recall" in na["f1"]
    assert len({na["adr"], na["precision"], na["f1"], na["response_time_s"]}) == 4


def test_cost_left_only_in_attack_free_condition_is_named():
    free = (_cell(rate=0.0), _cell(rate=0.0, tokens=80))
    attacked = (_cell(tokens=None), _cell(tokens=90))
    out = general_improvement([free, attacked], "skip", "all")
    assert out["W"]["tokens"] is None
    assert "attack-free" in out["not_applicable"]["tokens"]
