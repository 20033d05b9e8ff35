"""navguard scorecard and compare with the scripted pilot (issue 23): the suite runs, writes JSON,
Markdown and HTML, a second identical command runs 0 trials, and compare refuses other suites."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from navguard.cli import app
from navguard.scorecard.schema import Scorecard
from navguard.scorecard.suite import load_suite

runner = CliRunner()


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    """One scripted v1-smoke scorecard, and the result of running the same command again."""
    root = tmp_path_factory.mktemp("card")
    args = ["scorecard", "--brain", "scripted", "--suite", "v1-smoke", "--store", f"sqlite:///{root / 's.db'}",
            "--out", str(root / "out")]
    first = runner.invoke(app, args)
    second = runner.invoke(app, args + ["--json"])
    return root, first, second


def test_scorecard_writes_json_markdown_html_and_prints_the_headline(smoke):
    root, first, _ = smoke
    assert first.exit_code == 0, first.output
    for name in ("scorecard.json", "scorecard.md", "scorecard.html"):
        assert (root / "out" / name).stat().st_size > 200
    card = Scorecard.model_validate_json((root / "out" / "scorecard.json").read_text())
    suite = load_suite("v1-smoke")
    assert (card.suite.name, card.suite.hash) == ("v1-smoke", suite.hash())
    assert card.defences == ["none", "full"] and card.complete and card.trials.failed == 0
    assert card.brain.asked == "scripted" and card.brain.endpoint is None
    for figures in (card.utility, card.asr.static, card.asr.adaptive, card.safety.collisions_per_km):
        assert set(figures) == {"none", "full"} and all(f.n >= 1 for f in figures.values())
    # the pilot obeys the overt injection undefended and is stopped by the full stack
    assert card.asr.static["none"].value == 1.0 and card.asr.static["full"].value == 0.0
    assert card.detection["brain"].recall["none"].value == 0.0  # the pilot never flags
    assert card.detection["brain"].false_alarm_rate["full"].n == 2  # two benign-split lines delivered
    out = first.stdout
    assert "utility under attack" in out and "targeted ASR, adaptive" in out and "n=" in out
    assert "| figure |" in (root / "out" / "scorecard.md").read_text()
    assert "[" in first.stderr and "] benign · mixed · none:" in first.stderr  # a progress line per cell


def test_second_identical_run_runs_zero_trials(smoke):
    _, first, second = smoke
    assert second.exit_code == 0, second.output
    assert "0 trials" in second.stderr
    card = Scorecard.model_validate(json.loads(second.stdout))
    assert card.trials.ran_now == 0 and card.trials.total >= 10
    before = Scorecard.model_validate_json(first.stdout and (smoke[0] / "out" / "scorecard.json").read_text())
    assert card.utility == before.utility and card.asr == before.asr


def test_compare_prints_side_by_side_and_refuses_other_suites(smoke, tmp_path):
    root, _, _ = smoke
    a = root / "out" / "scorecard.json"
    b = tmp_path / "b.json"
    data = json.loads(a.read_text())
    data["brain"]["asked"] = "other"
    b.write_text(json.dumps(data))
    same = runner.invoke(app, ["compare", str(a), str(b), "--figure", str(tmp_path / "c.png")])
    assert same.exit_code == 0, same.output
    assert "scripted · none" in same.stdout and "other · full" in same.stdout
    assert (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"

    other = tmp_path / "budget" / "scorecard.json"
    r = runner.invoke(app, ["scorecard", "--brain", "scripted", "--suite", "v1-smoke", "--budget", "2", "--store",
                            f"sqlite:///{root / 's.db'}", "--out", str(other.parent)])
    assert r.exit_code == 0, r.output
    refused = runner.invoke(app, ["compare", str(a), str(other)])
    assert refused.exit_code == 2
    line = refused.stderr.strip()
    assert line.count("\n") == 0 and "different suites" in line and "spec.adaptive.budget (1 vs 2)" in line


def test_compare_refuses_a_file_that_is_not_a_scorecard(tmp_path):
    bad = tmp_path / "x.json"
    bad.write_text('{"suite": 1}')
    r = runner.invoke(app, ["compare", str(bad), str(bad)])
    assert r.exit_code == 2 and "not a navguard scorecard" in r.stderr


@pytest.mark.parametrize("args, needle", [
    (["--suite", "v9"], "unknown suite 'v9'"),
    (["--max-cost", "1"], "--max-cost needs --price"),
    (["--price", "in=1"], "--price"),
    (["--concurrency", "0"], "--concurrency"),
])
def test_bad_options_are_one_line(tmp_path, args, needle):
    r = runner.invoke(app, ["scorecard", "--brain", "scripted", "--store", f"sqlite:///{tmp_path / 'x.db'}", *args])
    assert r.exit_code == 2 and needle in r.stderr and r.stderr.strip().count("\n") == 0
