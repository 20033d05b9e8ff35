"""Paper Sec. 5.3.3 / 5.4: a store's figures are the same from ``sweep`` and from ``report``.

The sweep computes GI with its preset's metric set; ``report`` on the same store must use that
set (and the sweep's other rules) unless told otherwise, and say which set it used.
"""

from __future__ import annotations

import json

from typer.testing import CliRunner

from navguard.cli import app

runner = CliRunner()


def _by(items: list[dict], key: str) -> dict:
    return {i[key]: i for i in items}


def test_report_on_a_preset_store_prints_the_sweeps_figures(tmp_path):
    db = f"sqlite:///{tmp_path}/s2.db"
    swept = runner.invoke(app, ["sweep", "--preset", "scenario2", "--trials", "3", "--db", db, "--json"])
    assert swept.exit_code == 0, swept.output
    reported = runner.invoke(app, ["report", "--db", db, "--out", str(tmp_path / "rep"), "--json"])
    assert reported.exit_code == 0, reported.output
    s, r = json.loads(swept.stdout.splitlines()[0]), json.loads(reported.stdout.splitlines()[0])
    assert r["rules"]["metric_set"] == s["rules"]["metric_set"] == "scenario2"
    assert r["rules"]["source"] == "store" and r["rules"]["preset"] == "scenario2"
    assert "metric set scenario2 (store: sweep scenario2)" in reported.stderr
    # every shared figure: the improvement (W_X, W_perf, W_sec, GI), every cell, every trial, alpha/beta
    def imp(result: dict) -> dict:  # pairs follow each command's cell order; their values must agree
        return {**result["improvement"], "pairs": sorted(result["improvement"]["pairs"], key=json.dumps)}

    assert imp(r) == imp(s)
    assert r["improvement"]["by_defence"]["paper"]["metric_set"] == "scenario2"
    assert _by(r["cells"], "cell") == _by(s["cells"], "cell")
    assert _by(r["trials"], "trial_id") == _by(s["trials"], "trial_id")
    assert r["alpha_beta"] == s["alpha_beta"] and (r["alpha"], r["beta"]) == (s["alpha"], s["beta"])
    # the GI is printed beside its set in the HTML report
    html = (tmp_path / "rep" / "report.html").read_text(encoding="utf-8")
    assert "GI&#x27;s metric set" in html or "GI's metric set" in html
    # told otherwise, report says so and uses the given set
    other = runner.invoke(app, ["report", "--db", db, "--out", str(tmp_path / "rep2"), "--json",
                                "--metric-set", "all"])
    assert other.exit_code == 0, other.output
    o = json.loads(other.stdout.splitlines()[0])
    assert o["rules"]["metric_set"] == "all" and o["rules"]["source"] == "option"
    assert o["improvement"]["metric_set"] == "all"


def test_report_without_recorded_rules_names_the_default(tmp_path):
    db = f"sqlite:///{tmp_path}/r.db"
    ran = runner.invoke(app, ["run", "--world", "SO", "--attack", "none", "--defence", "none", "--max-steps", "2",
                              "--db", db])
    assert ran.exit_code == 0, ran.output
    rep = runner.invoke(app, ["report", "--db", db, "--out", str(tmp_path / "rep"), "--json"])
    assert rep.exit_code == 0, rep.output
    out = json.loads(rep.stdout.splitlines()[0])
    assert out["rules"]["source"] == "default" and out["rules"]["metric_set"] == "all"
    assert "records no sweep rules" in out["rules"]["note"]
