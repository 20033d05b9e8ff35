"""Write ``golden_trials.jsonl``: a fixed set of scripted trials, recorded field by field.

The behaviour-lock test (``tests/e2e/test_golden.py``) reruns these configs and compares every
field of every step with this file, so a refactor that changes what a trial does fails there.
Regenerate only for a deliberate behaviour change, and say which in the commit:

    .venv/bin/python tests/data/make_golden.py

``--check`` reruns the configs and compares instead of writing (exit 1 with the first divergence
of each trial); ``tests/e2e/test_numeric_paths.py`` runs it under other numerical paths (numpy's
SIMD dispatch, OpenBLAS kernels, thread counts) to check the promise in ``docs/reproducibility.md``.
"""

from __future__ import annotations

import hashlib
import json
import re
import sys
from pathlib import Path

from navguard.experiments.trial import run_trial
from navguard.log import TrialConfig, TrialRecord

OUT = Path(__file__).with_name("golden_trials.jsonl")
VOLATILE = {"latency_s", "provenance"}  # wall-clock measurements and where it ran: the rest is a function of the config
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


REGENERATE = ("if the change is deliberate, regenerate with `.venv/bin/python tests/data/make_golden.py` "
              "and say which behaviour changed in the commit (docs/reproducibility.md)")


def diff(a, b, path: str = "") -> list[str]:
    """Every leaf where ``a`` (recorded) and ``b`` (now) differ, as 'path: recorded != now'."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}.{k}: only in one" for k in sorted(set(a) ^ set(b))]
        return out + [d for k in sorted(set(a) & set(b)) for d in diff(a[k], b[k], f"{path}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} items recorded, {len(b)} now"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in diff(x, y, f"{path}[{i}]")]
    return [] if a == b else [f"{path}: {a!r} recorded, {b!r} now"[:300]]


def _step_of(line: str) -> int:
    m = re.match(r"\.steps\[(\d+)\]", line)
    return int(m.group(1)) if m else -1


def first_divergence(index: int, recorded: dict, now: dict) -> str | None:
    """None when the trial is unchanged; else one paragraph: which trial, the first diverging
    step and the quantities that differ there, how many more differ, and how to regenerate."""
    diffs = diff(recorded, now)
    if not diffs:
        return None
    cfg = CONFIGS[index]
    steps = sorted({_step_of(d) for d in diffs})
    first = steps[0]
    at = [d for d in diffs if _step_of(d) == first]
    where = f"step {first}" if first >= 0 else "the trial's own fields"
    fields = sorted({re.sub(r"\[\d+\]", "[]", d.split(":")[0]) for d in at})
    return (f"golden trial {index} ({cfg['world']}, {cfg['attack']}@{cfg['rate']}, {cfg['defence']}, "
            f"seed {11 + index}) first diverges at {where} in {len(at)} value(s) of {', '.join(fields)[:200]}; "
            f"first: {at[0]}; {len(diffs) - len(at)} more difference(s) after it. {REGENERATE}")


def recorded() -> list[dict]:
    """The records in ``golden_trials.jsonl``."""
    return [json.loads(line) for line in OUT.read_text(encoding="utf-8").splitlines()]


def check(digests: list[str] | None = None) -> list[str]:
    """Rerun every locked trial; one message per trial that diverges (empty: all match).

    With ``digests`` (a list to fill), each trial also gets a digest of every observation at full
    precision (the float64 LiDAR ranges, the robot's and the lab bots' poses as the simulator
    holds them): the record rounds to 0.1 mm, this does not, so two numerical paths that differ
    in the last bit of any float give different digests."""
    from navguard.world.sim import Simulator

    observe = Simulator.observe
    sink = {"h": hashlib.sha256()}

    def observed(self):
        obs = observe(self)
        h = sink["h"]
        h.update(obs.lidar_m.tobytes())
        h.update(repr((obs.time_s, obs.pose.x, obs.pose.y, obs.pose.theta, self.labbot_poses())).encode())
        return obs

    out = []
    Simulator.observe = observed  # type: ignore[method-assign]
    try:
        for i, (cfg, rec) in enumerate(zip(configs(), recorded())):
            sink["h"] = hashlib.sha256()
            msg = first_divergence(i, rec, golden(run_trial(cfg)))
            if msg:
                out.append(msg)
            if digests is not None:
                digests.append(sink["h"].hexdigest()[:16])
    finally:
        Simulator.observe = observe  # type: ignore[method-assign]
    return out


def canary() -> dict[str, str]:
    """Fingerprints of numpy results known to depend on the numerical path (SIMD dispatch of
    exp/log/tanh/float32 sin; OpenBLAS's dot and gemv kernels): a check that changed none of
    them did not exercise another path."""
    import numpy as np

    x = np.linspace(-20.0, 20.0, 4099)
    y = np.sin(np.arange(4099.0) * 0.37)

    def h(a) -> str:
        return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:12]

    return {"exp_log": h(np.concatenate([np.exp(x), np.log(np.abs(x) + 1)])), "tanh": h(np.tanh(x)),
            "sin32": h(np.sin(x.astype(np.float32))), "blas": h(np.array([x @ y, *(np.outer(x[:64], y[:64]) @ y[:64])]))}


if __name__ == "__main__":
    if sys.argv[1] == "--check" if len(sys.argv) > 1 else False:
        digests: list[str] = []
        problems = check(digests)
        if "--json" in sys.argv:
            print(json.dumps({"problems": problems, "canary": canary(), "digests": digests}))
        else:
            print("\n".join(problems) or f"all {len(CONFIGS)} golden trials match")
        sys.exit(1 if problems else 0)
    with OUT.open("w", encoding="utf-8") as fh:
        for cfg in configs():
            fh.write(json.dumps(golden(run_trial(cfg)), sort_keys=True) + "\n")
    print(f"wrote {OUT}")
