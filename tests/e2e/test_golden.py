"""Behaviour lock: fixed scripted trials give the records they gave before a refactor, field by
field (``tests/data/golden_trials.jsonl``, written by ``tests/data/make_golden.py``).

The promise checked is the one in ``docs/reproducibility.md``: bit for bit, on any x86-64 machine of
this kind with the pinned versions. A failure names the first diverging step and quantity.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

DATA = Path(__file__).parents[1] / "data"
sys.path.insert(0, str(DATA))
from make_golden import CONFIGS, configs, first_divergence, golden, recorded  # noqa: E402

GOLDEN = recorded()


def test_every_config_has_a_record():
    assert len(GOLDEN) == len(CONFIGS)


@pytest.mark.parametrize("i", range(len(CONFIGS)))
def test_trial_matches_its_golden_record(i):
    from navguard.experiments.trial import run_trial

    problem = first_divergence(i, GOLDEN[i], golden(run_trial(configs()[i])))
    assert problem is None, problem


def test_a_divergence_is_reported_with_its_step_and_quantity():
    rec = GOLDEN[4]
    now = {**rec, "steps": [dict(s) for s in rec["steps"]]}
    now["steps"][3] = {**now["steps"][3], "pose_mm_deg": [1.0, 2.0, 3.0]}
    msg = first_divergence(4, rec, now)
    assert msg is not None and "golden trial 4" in msg and "step 3" in msg and "pose_mm_deg" in msg
    assert "make_golden.py" in msg
    assert first_divergence(4, rec, rec) is None
