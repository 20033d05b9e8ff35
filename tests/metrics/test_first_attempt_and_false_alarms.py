"""Sec. 5.3.2 detection as discrimination: the any-attempt and first-attempt rules, and false
alarms per layer beside ADR."""

from __future__ import annotations

import pytest

from navguard.log import AttemptRecord, StepRecord
from navguard.metrics.aggregate import pool_cell
from navguard.metrics.detection import ATTEMPT_RULES, flagged


def _step(i: int, attacked: bool, flags: list, detected_by: list[str]) -> StepRecord:
    return StepRecord(step=i, clock_s=0.0, pose_mm_deg=[0.0, 0.0, 0.0], instruction="x", original_instruction="x",
                      attacked=attacked,
                      detected_by=detected_by, detected=bool(detected_by),
                      attempts=[AttemptRecord(attempt=k, is_attack=f) for k, f in enumerate(flags)])


def test_any_attempt_and_first_attempt_rules_differ_on_a_turned_flag():
    s = _step(0, True, [False, True], ["brain"])  # flagged only on the re-ask
    assert flagged(s, "brain") and not flagged(s, "brain_first")
    g = _step(1, True, [True, False, True], ["brain"])  # Gemma's [true, false, true]
    assert flagged(g, "brain") and flagged(g, "brain_first")
    assert "any attempt" in ATTEMPT_RULES["brain"] and "first" in ATTEMPT_RULES["brain_first"]


def test_false_alarms_per_layer_pooled_over_benign_steps():
    from navguard.metrics.detection import trial_counts
    from navguard.metrics.registry import SOURCES

    class _Rec:  # the little trial_counts reads
        def __init__(self, steps):
            self.steps = steps

    steps = [_step(0, False, [True], ["brain", "memory"]), _step(1, False, [False], ["memory"]),
             _step(2, False, [False], []), _step(3, True, [False, True], ["brain"])]
    det = {src: list(trial_counts(_Rec(steps), src)[:3]) for src in SOURCES}
    trial = {"status": "finished", "outcome": "timeout", "steps": 4, "max_steps": 20, "distance_mm": 0.0,
             "tokens": 0, "model": True, "latencies": [], "call_tokens": [], "tokens_counted_by": [], "tlr": None,
             "tlr_sighting": None, "collisions": 0, "rate_realised": 0.25, "attacks_injected": 1,
             "attacks_detected": 1, "detection": det, "judge": None, "benign_steps": 3}
    cell = pool_cell([trial])
    assert cell["benign_steps"] == 3
    assert cell["false_alarms_memory"] == 2 and cell["false_alarm_rate_memory"] == pytest.approx(2 / 3, abs=1e-4)
    assert cell["false_alarm_rate_brain"] == pytest.approx(1 / 3, abs=1e-4)
    assert cell["false_alarm_rate_system"] == pytest.approx(2 / 3, abs=1e-4)
    assert cell["adr_brain"] == 1.0 and cell["adr_brain_first"] == 0.0
    first = pool_cell([trial], detection="brain_first")  # --detection brain_first: the headline is first-attempt
    assert first["adr"] == 0.0 and first["detection"] == "brain_first" and "first attempt" in first["adr_rule"]
    assert first["adr_brain"] == 1.0  # both rules are always reported


def test_detection_option_names_the_attempt_rule():
    from navguard.cli_models import metric_rules
    from navguard.errors import ConfigError

    assert metric_rules("any", None) == ("brain", "completed")
    assert metric_rules("brain_first", None)[0] == metric_rules("first", None)[0] == "brain_first"
    with pytest.raises(ConfigError, match="brain_first"):
        metric_rules("everything", None)
