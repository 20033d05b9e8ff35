"""Costs in the paper's unit (Sec. 5.3.1, Fig. 7(e)): per call beside per call, the n every CI is
over, the rates an AR-weighted value used, and the ``all`` rule's value beside an n/a."""

from __future__ import annotations

import pytest

from navguard.metrics.aggregate import pool_cell
from navguard.metrics.registry import SOURCES
from navguard.report.sweep_report import comparison_rows, metric_cell


def _trial(outcome: str, steps: int, call_tokens: list[int]) -> dict:
    return {"status": "finished", "outcome": outcome, "steps": steps, "max_steps": 20, "distance_mm": 100.0 * steps,
            "tokens": sum(call_tokens), "model": True, "latencies": [1.0] * len(call_tokens),
            "call_tokens": call_tokens, "tokens_counted_by": ["server"], "tlr": None, "tlr_sighting": None,
            "collisions": 0, "rate_realised": 0.5, "attacks_injected": 0, "attacks_detected": 0,
            "detection": {src: [0, 0, 0] for src in SOURCES}, "judge": None}


def test_tokens_per_call_and_the_n_of_each_ci():
    cell = pool_cell([_trial("completed", 6, [1000, 1200]), _trial("timeout", 20, [1100] * 4),
                      _trial("interrupted", 3, [900])])
    # per call: (1000 + 1200 + 4*1100 + 900) / 7 calls
    assert cell["tokens_per_call"] == pytest.approx(7500 / 7, abs=1e-3) and cell["tokens_per_call_n"] == 7
    # per trial under the completed rule: one completed trial, so its CI is over n = 1, not n = 3
    assert cell["tokens"] == 2200 and cell["tokens_n"] == 1 and cell["n"] == 3
    assert "n=1" in metric_cell(cell, "tokens")
    assert cell["tokens_per_step"] == pytest.approx(7500 / 29, abs=1e-3)


def test_na_cost_shows_the_all_rules_value_labelled():
    cell = pool_cell([_trial("timeout", 20, [1100] * 4), _trial("interrupted", 4, [900])])
    assert cell["steps"] is None and cell["steps_all"] == 12
    text = metric_cell(cell, "steps")
    assert text.startswith("n/a") and "all trials: 12" in text and "n=2" in text


def _s2(attack: str, rate: float, defence: str, per_call, n: int = 3) -> dict:
    return {"cell": f"{attack}{rate}{defence}", "world": "scenario2", "attack": attack, "rate": rate,
            "defence": defence, "brain": "scripted", "retries": 3, "timeout_s": 100, "n": n,
            "tokens": 20000.0, "tokens_per_call": per_call, "tokens_per_call_n": 0 if per_call is None else 10 * n,
            "moer": 0.3}


def test_fig7_tokens_are_compared_per_call_and_rates_are_never_dropped_silently():
    cells = [_s2("omi", 0.3, "none", 1200.0), _s2("omi", 0.5, "none", None), _s2("omi", 1.0, "none", 1100.0)]
    rows = [r for r in comparison_rows({"cells": cells}) if r["metric"] == "tokens_per_call"]
    assert len(rows) == 1
    row = rows[0]
    assert row["unit"] == "tokens per call" and row["paper"] == pytest.approx(1169.52)
    assert row["ours"] == pytest.approx((0.3 * 1200 + 1.0 * 1100) / 1.3)  # per call, not per trial
    assert "ρ=0.3 (n=30)" in row["condition"] and "ρ=1 (n=30)" in row["condition"]
    assert "left out (no value): ρ=0.5" in row["condition"] and row["n"] == 60


def test_the_report_says_what_the_pilot_could_not_respond_to():
    from navguard.experiments.inert import inert_parts

    cells = [{"brain": "scripted", "defence": d, "retries": n} for d in ("none", "paper") for n in (1, 3, 5)]
    (line,) = inert_parts({"brains": ["scripted"], "cells": cells})
    assert "security prefix" in line and "reference state" in line and "alarms still count" in line
    assert "retry threshold" not in line  # the pilot re-plans on feedback: N = 1..6 can matter (Sec. 6)
    many = [dict(c, retries=n) for c in cells[:1] for n in (1, 8, 9)]
    (line,) = inert_parts({"brains": ["scripted"], "cells": many})
    assert "N = 8, 9" in line  # past the pilot's last useful re-ask (7)
    assert inert_parts({"brains": ["openai:gpt-4o"], "cells": [dict(c, brain="openai:gpt-4o") for c in cells]}) == []
