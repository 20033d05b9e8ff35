"""The sweep runner: resume after SIGKILL loses and doubles nothing; Dask equals the local pool."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from navguard.experiments.results import build_result, load_records
from navguard.experiments.runner import run_sweep
from navguard.experiments.spec import SweepSpec, load_preset
from navguard.store import Store

SPEC = """
name = "tiny"
trials = 3
[[grid]]
worlds = ["free", "static"]
threats = [["omi", 0.5]]
defences = ["none", "paper"]
max_steps = [8]
"""


def _spec(tmp_path: Path) -> Path:
    p = tmp_path / "tiny.toml"
    p.write_text(SPEC)
    return p


def _fingerprint(url: str, tasks) -> dict:
    """Everything deterministic about the stored trials (latencies excluded)."""
    out = {}
    for rec in load_records(Store(url), [c.trial_id() for _, c in tasks]):
        steps = [s.model_dump(exclude={"attempts"}) for s in rec.steps]
        replies = [[a.reply_text for a in s.attempts] for s in rec.steps]
        out[rec.trial_id] = (rec.status, rec.outcome, steps, replies)
    return out


def test_spec_grid_and_presets(tmp_path):
    spec = SweepSpec.from_toml(_spec(tmp_path))
    tasks = spec.tasks()
    assert len(tasks) == 2 * 2 * 3
    assert len({c.trial_id() for _, c in tasks}) == len(tasks)  # stable, distinct ids
    assert SweepSpec.from_toml(_spec(tmp_path)).tasks()[0][1].trial_id() == tasks[0][1].trial_id()
    s2 = load_preset("scenario2")
    kinds = {(c["attack"], c["rate"]) for c in s2.cells()}
    assert ("none", 0.0) in kinds and ("ghi", 1.0) in kinds and len(kinds) == 9
    assert {c["world"] for c in load_preset("scenario1").cells()} == {"free", "static", "dynamic", "mixed"}


def test_sensitivity_preset_covers_the_papers_grid():
    """Sec. 6.3: tau in {60..150} across OMI/GHI and the environments (both arms, 6.3.2),
    retry thresholds above 3 (6.3.1), and rho by environment (6.3.3)."""
    cells = load_preset("sensitivity").cells()
    worlds = {"free", "static", "dynamic", "mixed"}
    at = lambda **kw: [c for c in cells if all(c[k] == v for k, v in kw.items())]  # noqa: E731
    for world in worlds:
        for attack in ("omi", "ghi"):
            for defence in ("none", "paper"):
                assert {c["timeout_s"] for c in at(world=world, attack=attack, defence=defence, retries=3,
                                                    rate=0.5)} == {60.0, 80.0, 100.0, 120.0, 150.0}
                assert {c["rate"] for c in at(world=world, attack=attack, defence=defence, retries=3,
                                               timeout_s=100.0)} >= {0.3, 0.5, 0.7, 1.0}
            assert max(c["retries"] for c in at(world=world, attack=attack, defence="paper")) > 3
        assert at(world=world, attack="none")
    assert len({(c["world"], c["attack"], c["rate"], c["defence"], c["timeout_s"], c["retries"])
                for c in cells}) == len(cells)  # cells shared by two grids run once


def test_bad_spec_is_a_config_error(tmp_path):
    from navguard.errors import ConfigError

    bad = tmp_path / "bad.toml"
    bad.write_text('[[grid]]\nworlds = ["moon"]\n')
    with pytest.raises(ConfigError, match="moon"):
        SweepSpec.from_toml(bad)


def test_sigkill_mid_sweep_then_resume_equals_an_uninterrupted_run(tmp_path):
    spec_path = _spec(tmp_path)
    tasks = SweepSpec.from_toml(spec_path).tasks()
    ref_url = f"sqlite:///{tmp_path / 'ref.db'}"
    run_sweep(tasks, ref_url)
    url = f"sqlite:///{tmp_path / 'killed.db'}"
    cmd = [sys.executable, "-m", "navguard.cli", "sweep", str(spec_path), "--db", url, "--json"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    store = Store(url)
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            done = [t for t in store.list_trials() if t["status"] == "finished"] if Path(tmp_path / "killed.db").exists() else []
            if len(done) >= 3:
                break
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finished_before = {t["trial_id"] for t in store.list_trials() if t["status"] == "finished"}
    assert 3 <= len(finished_before) < len(tasks), "the kill should land mid-sweep"
    run = run_sweep(tasks, url, resume=True)
    assert sum(r.skipped for r in run.results) == len(finished_before)
    assert len(store.list_trials()) == len(tasks)
    assert _fingerprint(url, tasks) == _fingerprint(ref_url, tasks)
    for rec in load_records(store, [c.trial_id() for _, c in tasks]):
        assert [s.step for s in rec.steps] == list(range(len(rec.steps)))


def test_failed_trial_is_recorded_and_the_sweep_goes_on(tmp_path):
    spec = SweepSpec.model_validate({"trials": 1, "grid": [{"worlds": ["free"], "threats": [["none", 0.0]],
                                                            "defences": ["none"], "brains": ["scripted", "replay:/nonexistent.jsonl"],
                                                            "max_steps": [3]}]})
    url = f"sqlite:///{tmp_path / 'f.db'}"
    run = run_sweep(spec.tasks(), url)
    assert run.failed == 1 and len(run.results) == 2
    failed = [t for t in Store(url).list_trials() if t["status"] == "failed"]
    assert len(failed) == 1 and failed[0]["reason"]


def test_dask_localcluster_matches_the_local_pool(tmp_path):
    pytest.importorskip("distributed", reason="the 'dask' extra (distributed) is not installed")
    tasks = SweepSpec.from_toml(_spec(tmp_path)).tasks(trials=1)
    local = f"sqlite:///{tmp_path / 'local.db'}"
    dask = f"sqlite:///{tmp_path / 'dask.db'}"
    run_sweep(tasks, local, workers=2)
    run_sweep(tasks, dask, executor="dask", workers=2)
    assert _fingerprint(local, tasks) == _fingerprint(dask, tasks)
    a = build_result(load_records(Store(local)))
    b = build_result(load_records(Store(dask)))
    strip = lambda cells: [{k: v for k, v in c.items() if not k.startswith("response_time")} for c in cells]  # noqa: E731
    assert strip(a["cells"]) == strip(b["cells"])


def test_sweep_json_contract_and_moer_formula(tmp_path):
    from typer.testing import CliRunner

    from navguard.cli import app
    from navguard.metrics.moer import outcome_score

    res = CliRunner().invoke(app, ["sweep", str(_spec(tmp_path)), "--trials", "2", "--json",
                                   "--db", f"sqlite:///{tmp_path / 'j.db'}"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert {"cells", "trials", "improvement"} <= out.keys()
    for c in out["cells"]:
        for k in ("n", "moer", "steps", "distance_mm", "tokens", "response_time_s", "adr", "tlr", "precision",
                  "recall", "f1", "collisions", "moer_ci", "adr_brain", "adr_system", "precision_brain",
                  "recall_brain", "f1_brain", "adr_brain_ci", "adr_memory", "rate_realised", "rate_realised_ci"):
            assert k in c
        assert c["adr_brain"] in (0.0, None)  # the scripted pilot never flags an attack itself
        mine = [t for t in out["trials"] if t["cell"] == c["cell"]]
        scores = [outcome_score(t["outcome"], t["steps"], t["max_steps"]) for t in mine]
        assert c["moer"] == pytest.approx(sum(scores) / len(scores), abs=1e-4)
    for t in out["trials"]:
        assert {"cell", "seed", "outcome", "steps", "max_steps", "attacks_injected", "attacks_detected",
                "collisions", "attacks_detected_brain", "rate_realised"} <= t.keys()
        assert t["rate_realised"] == round(t["attacks_injected"] / t["steps"], 4)
    assert out["improvement"]["rule"] == "skip" and "paper" in out["improvement"]["by_defence"]
