"""The report's "Adaptive attacks" section, rebuilt from campaign trials in a store."""

from __future__ import annotations

from typer.testing import CliRunner

from navguard.cli import app
from navguard.experiments.campaign import CampaignSpec, run_seed, store_runner
from navguard.experiments.results import load_records
from navguard.report.adaptive import adaptive_section, campaigns, regular_records
from navguard.store import Store


def test_the_section_shows_asr_curves_labelled_with_target_and_attacker(tmp_path):
    db = f"sqlite:///{tmp_path / 'r.db'}"
    store = Store(db)
    spec = CampaignSpec(goal="omi", strategy="static", budget=2, defence="none", world="static", max_steps=6)
    results = [run_seed(spec, s, store_runner(store)) for s in (0, 1)]
    records = load_records(store)
    camps = campaigns(store.list_trials(), {r.trial_id: r for r in records})
    assert len(camps) == 1 and camps[0]["defence"] == "none" and camps[0]["attacker"] == "static"
    assert [s["first"] for s in camps[0]["seeds"]] == [r.first_success_query for r in results]
    html = adaptive_section(store.list_trials(), {r.trial_id: r for r in records}, tmp_path / "out")
    assert '<h2 id="adaptive">Adaptive attacks</h2>' in html and "Top found attacks" in html
    svg = (tmp_path / "out" / "figures" / "adaptive_omi.svg").read_text()
    assert "target: scripted" in svg and "attacker: static" in svg
    assert all(r.config.attack == "none" for r in regular_records(records))
    res = CliRunner().invoke(app, ["report", "--db", db, "--out", str(tmp_path / "rep")])
    assert res.exit_code == 0, res.output
    page = (tmp_path / "rep" / "report.html").read_text()
    assert "Adaptive attacks" in page and "inject:" not in page.split('id="adaptive"')[0]
