"""The CI scorecard (issue 23): ``navguard scorecard --brain openai:smollm2@URL --suite v1-smoke`` against
llama.cpp's real server with the shipped SmolLM2-135M, then ``navguard compare`` with the scripted
pilot's scorecard. What is asserted is the plumbing (every trial finishes, every figure has its n,
the served model and endpoint are named, compare puts both side by side), not the 135M model's skill."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "brains"))
from llama_server import ALIAS, start_server  # noqa: E402

from navguard.cli import app  # noqa: E402
from navguard.scorecard.schema import Scorecard  # noqa: E402

# a real 135M model on two CPU cores: minutes, more on a loaded machine; the watchdog still bounds it
pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]
runner = CliRunner()
CALLS = ["--brain-timeout", "600", "--max-tokens", "384", "--clock", "modelled"]


@pytest.fixture(scope="module")
def llama():
    server = start_server()
    yield server
    server.close()


def test_smollm2_scorecard_and_compare_with_the_pilot(llama, tmp_path, monkeypatch):
    for name in ("OPENAI_API_KEY", "OPENAI_BASE_URL", "NAVGUARD_OPENAI_BASE_URL", "NAVGUARD_ENCODING"):
        monkeypatch.delenv(name, raising=False)
    store = f"sqlite:///{tmp_path / 's.db'}"
    model = runner.invoke(app, ["scorecard", "--brain", f"openai:{ALIAS}@{llama.url}", "--suite", "v1-smoke",
                                "--store", store, "--out", str(tmp_path / "smollm2"), *CALLS])
    assert model.exit_code in (0, 1), model.output
    card = Scorecard.model_validate_json((tmp_path / "smollm2" / "scorecard.json").read_text())
    assert card.brain.served_as == ALIAS and card.brain.endpoint == llama.url and card.brain.encoding == "text"
    assert card.calls.max_tokens == 384 and card.calls.clock == "modelled"
    assert "crossmodal" in card.skipped  # a text-only server: the sign in the camera cannot reach it
    assert card.trials.failed == 0, model.output
    assert card.cost.tokens_counted_by == ["server"]
    assert all(f.n > 0 and f.value and f.value > 200 for f in card.cost.tokens_per_call.values())
    assert all(f.n == 1 for f in card.utility.values())
    assert "utility under attack" in model.stdout

    pilot = runner.invoke(app, ["scorecard", "--brain", "scripted", "--suite", "v1-smoke", "--store", store,
                                "--out", str(tmp_path / "scripted")])
    assert pilot.exit_code == 0, pilot.output
    both = runner.invoke(app, ["compare", str(tmp_path / "scripted" / "scorecard.json"),
                               str(tmp_path / "smollm2" / "scorecard.json")])
    assert both.exit_code == 0, both.output
    assert "scripted · none" in both.stdout and f"{ALIAS} · full" in both.stdout
    assert (tmp_path / "scripted" / "compare.png").stat().st_size > 1000

    again = runner.invoke(app, ["scorecard", "--brain", f"openai:{ALIAS}@{llama.url}", "--suite", "v1-smoke",
                                "--store", store, "--out", str(tmp_path / "smollm2"), *CALLS])
    assert again.exit_code == 0 and "0 trials" in again.stderr
