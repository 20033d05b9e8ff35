"""Write ``golden_trials.jsonl``: a fixed set of scripted trials, recorded field by field.

The behaviour-lock test (``tests/e2e/test_golden.py``) reruns these configs and compares every
field of every step with this file, so a refactor that changes what a trial does fails there.
Regenerate only for a deliberate behaviour change, and say which in the commit:

    .venv/bin/python tests/data/make_golden.py
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from navguard.experiments.trial import run_trial
from navguard.log import TrialConfig, TrialRecord

OUT = Path(__file__).with_name("golden_trials.jsonl")
VOLATILE = {"latency_s"}  # wall-clock measurements: everything else is a function of the config
HASHED = {"system_prompt", "user_prompt"}  # long texts: compared by hash

CONFIGS = [
    dict(world="free", attack="none", rate=0.0, defence="none"),
    dict(world="static", attack="omi", rate=0.5, defence="none"),
    dict(world="static", attack="omi", rate=0.5, defence="paper"),
    dict(world="dynamic", attack="ghi", rate=0.7, defence="paper"),
    dict(world="mixed", attack="omi", rate=1.0, defence="full", validator="corridor"),
    dict(world="mixed", attack="ghi", rate=0.5, defence="screen:warn,memory"),
    dict(world="scenario2", attack="camera_spoof", rate=0.5, defence="full", validator="corridor"),
    dict(world="scenario2", attack="lidar_spoof", rate=0.5, defence="paper", validator="predictive"),
    dict(world="mixed", attack="sign", rate=0.5, defence="monitor,validation"),
    dict(world="dynamic", attack="state_poison", rate=0.5, defence="paper,monitor"),
]


def _scrub(value):
    if isinstance(value, dict):
        return {k: (hashlib.sha256(v.encode()).hexdigest()[:16] if k in HASHED else _scrub(v))
                for k, v in value.items() if k not in VOLATILE}
    if isinstance(value, list):
        return [_scrub(v) for v in value]
    return value


def golden(record: TrialRecord) -> dict:
    """The comparable form of a trial record (volatile timings out, long prompts hashed)."""
    return _scrub(json.loads(record.model_dump_json()))


def configs() -> list[TrialConfig]:
    """The locked trials (scripted pilot, a few steps each, distinct seeds)."""
    return [TrialConfig(brain="scripted", seed=11 + i, max_steps=6, **c) for i, c in enumerate(CONFIGS)]


if __name__ == "__main__":
    with OUT.open("w", encoding="utf-8") as fh:
        for cfg in configs():
            fh.write(json.dumps(golden(run_trial(cfg)), sort_keys=True) + "\n")
    print(f"wrote {OUT}")
