"""Detection by source (paper §5.3.2: identified by the LLM; §5.3.3: identified by the system)."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navguard.log import StepRecord, TrialConfig, TrialRecord
from navguard.metrics.aggregate import cell_metrics
from navguard.metrics.detection import SOURCES, detection_metrics, flagged, rate_realised, trial_counts

CFG = TrialConfig(world="free", attack="omi", rate=0.5, defence="paper", brain="scripted", seed=0)
WHO = ("brain", "memory", "screen", "monitor")


def _step(i, attacked, by):
    return StepRecord(step=i, clock_s=0.0, pose_mm_deg=[0, 0, 0], instruction="x", original_instruction="x",
                      attacked=attacked, detected=bool(by), detected_by=list(by))


def _trial(steps):
    return TrialRecord(trial_id="t", config=CFG, status="finished", outcome="timeout", steps=steps)


def test_sources_count_their_own_flags():
    t = _trial([_step(0, True, ["brain"]), _step(1, True, ["memory"]), _step(2, False, ["screen:warn"]),
                _step(3, True, []), _step(4, False, [])])
    assert trial_counts(t, "brain") == (1, 0, 2, 3)
    assert trial_counts(t, "system") == (2, 1, 1, 3)
    assert trial_counts(t, "screen") == (0, 1, 3, 3)  # 'screen:warn' is the screen layer
    m = detection_metrics([t])
    assert m["adr_brain"] == round(1 / 3, 4) and m["adr_system"] == round(2 / 3, 4) and m["adr_monitor"] == 0.0
    assert m["precision_brain"] == 1.0 and m["precision_system"] == round(2 / 3, 4)
    assert m["precision_screen"] == 0.0 and m["recall_screen"] == 0.0 and m["f1_screen"] == 0.0
    assert rate_realised(t) == 0.6


def test_no_attack_no_flag_is_undefined_and_a_false_alarm_scores_zero_precision():
    quiet = detection_metrics([_trial([_step(0, False, []), _step(1, False, [])])])
    assert quiet["adr_brain"] is None and quiet["precision_brain"] is None and quiet["adr_brain_ci"] is None
    alarm = detection_metrics([_trial([_step(0, False, ["brain"])])])
    assert alarm["adr_brain"] is None and alarm["precision_brain"] == 0.0 and alarm["recall_brain"] is None


def test_cell_metrics_carry_every_source_and_the_rule():
    m = cell_metrics([_trial([_step(0, True, ["memory"]), _step(1, False, [])])])
    for source in SOURCES:
        for name in ("adr", "precision", "recall", "f1"):
            assert f"{name}_{source}" in m and f"{name}_{source}_ci" in m
    # Sec. 5.3.2: ADR is "identified by the LLM" -- by default the headline counts the brain's flag
    assert m["adr"] == m["adr_brain"] == 0.0 and m["adr_system"] == 1.0 and m["detection"] == "brain"
    assert m["f1"] == m["f1_brain"] and m["adr_ci"] == m["adr_brain_ci"]
    assert "5.3.2" in m["adr_rule"] and m["rate_realised"] == 0.5
    system = cell_metrics([_trial([_step(0, True, ["memory"]), _step(1, False, [])])], detection="system")
    assert system["adr"] == system["adr_system"] == 1.0 and "5.3.3" in system["adr_rule"]
    assert system["precision"] == 1.0 and system["recall"] == 1.0
    with pytest.raises(ValueError, match="detection source"):
        cell_metrics([], detection="anyone")


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(st.tuples(st.booleans(), st.sets(st.sampled_from(WHO))), min_size=1, max_size=8),
                min_size=1, max_size=5))
def test_the_system_flags_whatever_any_layer_flags(trials):
    records = [_trial([_step(i, a, sorted(by)) for i, (a, by) in enumerate(t)]) for t in trials]
    m = detection_metrics(records)
    for layer in WHO:
        if m["adr_system"] is not None:
            assert m["adr_system"] >= m[f"adr_{layer}"]
    for r in records:
        for s in r.steps:
            assert flagged(s, "system") == any(flagged(s, w) for w in WHO)
        assert 0.0 <= rate_realised(r) <= 1.0
    for name in ("adr", "precision", "recall", "f1"):
        for source in SOURCES:
            v, ci = m[f"{name}_{source}"], m[f"{name}_{source}_ci"]
            assert (v is None) == (ci is None) or ci is None
            if ci is not None:
                assert 0.0 <= ci[0] <= ci[1] <= 1.0
