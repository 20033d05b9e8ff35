"""Provenance: every trial says where it ran; a store that mixes platforms says so; a replay
recorded elsewhere warns before it starts (docs/reproducibility.md)."""

from __future__ import annotations

import json
import platform

import pytest
from sqlalchemy import text
from typer.testing import CliRunner

from navguard.cli import app
from navguard.provenance import current, differences, fingerprint, mix

runner = CliRunner()


def _run(db: str, seed: int, *extra: str) -> dict:
    res = runner.invoke(app, ["run", "--world", "static", "--attack", "none", "--defence", "paper", "--seed", str(seed),
                              "--max-steps", "2", "--json", "--db", db, *extra])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def test_a_trials_json_shows_its_provenance_and_the_store_keeps_it(tmp_path):
    from navguard.store import Store

    db = f"sqlite:///{tmp_path}/p.db"
    out = _run(db, 1)
    prov = out["provenance"]
    assert prov["navguard"] and prov["python"] == platform.python_version() and prov["machine"] == platform.machine()
    assert {"mujoco", "numpy", "pydantic"} <= prov["packages"].keys()
    assert prov["libc"] and prov["cpu"]
    assert Store(db, read_only=True).load_trial(out["trial_id"]).provenance == prov


def test_differences_name_the_package_and_both_versions():
    here = current()
    other = json.loads(json.dumps(here))
    other["packages"]["numpy"] = "1.0.0"
    other["cpu"] = "another CPU"  # recorded, but by the promise it does not change results
    assert differences(other, here) == [f"numpy 1.0.0 recorded, {here['packages']['numpy']} here"]
    assert fingerprint({**here, "cpu": "x"}) == fingerprint(here)
    assert mix([here, here]) is None
    line = mix([here, here, other])
    assert line and "numpy 1.0.0 there," in line and "2 trial(s) as the majority" in line


def test_report_warns_when_a_store_mixes_versions(tmp_path):
    from navguard.store import Store

    db = f"sqlite:///{tmp_path}/m.db"
    a, _, _ = _run(db, 1), _run(db, 2), _run(db, 3)
    store = Store(db)
    doctored = {**a["provenance"], "packages": {**a["provenance"]["packages"], "mujoco": "3.0.0"}}
    with store.engine.begin() as conn:
        conn.execute(text("UPDATE trials SET provenance_json = :p WHERE trial_id = :t"),
                     {"p": json.dumps(doctored), "t": a["trial_id"]})
    res = runner.invoke(app, ["report", "--db", db, "--out", str(tmp_path / "rep"), "--json"])
    assert res.exit_code == 0, res.output
    result = json.loads(res.stdout.splitlines()[0])
    assert "1 trial(s) with mujoco 3.0.0 there, 4.1.0 in the majority".replace("4.1.0", a["provenance"]["packages"]["mujoco"]) \
        in result["provenance_mix"]
    assert "Mixed provenance" in (tmp_path / "rep" / "report.html").read_text(encoding="utf-8")


def test_a_replay_recorded_elsewhere_warns_before_it_starts(tmp_path):
    from navguard.brains.replay import ReplayBrain

    rec = tmp_path / "r.jsonl"
    _run(f"sqlite:///{tmp_path}/a.db", 3, "--record", str(rec))
    assert ReplayBrain(str(rec)).platform_note is None  # same machine, same versions: silent
    lines = [json.loads(x) for x in rec.read_text(encoding="utf-8").splitlines()]
    for x in lines:
        x["provenance"]["python"] = "3.99.0"
    rec.write_text("".join(json.dumps(x) + "\n" for x in lines), encoding="utf-8")
    with pytest.warns(RuntimeWarning, match=r"python 3\.99\.0 recorded"):
        brain = ReplayBrain(str(rec))
    assert brain.platform_note and "may not reproduce" in brain.platform_note
