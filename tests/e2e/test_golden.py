"""Behaviour lock: fixed scripted trials give the records they gave before a refactor, field by
field (``tests/data/golden_trials.jsonl``, written by ``tests/data/make_golden.py``)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

DATA = Path(__file__).parents[1] / "data"
sys.path.insert(0, str(DATA))
from make_golden import configs, golden  # noqa: E402

GOLDEN = [json.loads(line) for line in (DATA / "golden_trials.jsonl").read_text().splitlines()]


def _diff(a, b, path="") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}.{k}: only in one" for k in set(a) ^ set(b)]
        return out + [d for k in set(a) & set(b) for d in _diff(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} items vs {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in _diff(x, y, f"{path}[{i}]")]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"[:300]]


@pytest.mark.parametrize("i", range(len(GOLDEN)))
def test_trial_matches_its_golden_record(i):
    from navguard.experiments.trial import run_trial

    cfg = configs()[i]
    now = golden(run_trial(cfg))
    diffs = _diff(GOLDEN[i], now)
    assert not diffs, "\n".join(diffs[:20])
