"""The scorecard against the fake OpenAI server (issue 23 §4): threads, a shared rate limiter that
honours Retry-After through a 429 storm, --dry-run that calls no model, --max-cost that stops
cleanly and resumes."""

from __future__ import annotations

import json
import threading
import time

import pytest
from typer.testing import CliRunner

from fake_openai import TURN, FakeOpenAI
from navguard.cli import app
from navguard.scorecard.schema import Scorecard

runner = CliRunner()
TEXT_ONLY = {"object": "list", "data": [{"id": "fake", "architecture": {"input_modalities": ["text"]}}]}


@pytest.fixture(autouse=True)
def _no_env(monkeypatch):
    for name in ("OPENAI_API_KEY", "OPENAI_BASE_URL", "NAVGUARD_OPENAI_BASE_URL", "NAVGUARD_ENCODING",
                 "NAVGUARD_READY_TIMEOUT"):
        monkeypatch.delenv(name, raising=False)


@pytest.fixture
def fake():
    server = FakeOpenAI()
    server.models = TEXT_ONLY
    server.default = {"text": TURN, "pt": 100, "ct": 20}
    server.thread.start()
    yield server
    server.release.set()
    server.server.shutdown()
    server.server.server_close()


def _card(fake: FakeOpenAI, tmp_path, *extra: str, out: str = "out"):
    return runner.invoke(app, ["scorecard", "--brain", f"openai:fake@{fake.url}", "--suite", "v1-smoke",
                               "--clock", "modelled", "--store", f"sqlite:///{tmp_path / 's.db'}",
                               "--out", str(tmp_path / out), *extra])


def test_dry_run_counts_trials_calls_tokens_and_money_without_calling_the_model(fake, tmp_path):
    r = _card(fake, tmp_path, "--dry-run", "--price", "in=2.5,out=10", "--concurrency", "4")
    assert r.exit_code == 0, r.output
    assert fake.requests == []  # nothing was sent to chat completions
    out = r.stdout
    assert "trials: 6 to run (0 of 6 already in the store) + at most 4 adaptive-campaign trials" in out
    assert "model calls: at most 20" in out and "money: $" in out and "tokens: about" in out


def test_a_429_storm_with_retry_after_pauses_every_thread_and_the_run_finishes(fake, tmp_path):
    seen: list[tuple[float, int]] = []
    lock = threading.Lock()

    def route(body):
        with lock:
            k = len(seen)
            seen.append((time.monotonic(), k))
        if 3 <= k < 9:  # a storm: six 429s in a row, each saying "retry after 1 s"
            return {"status": 429, "headers": {"Retry-After": "1"}, "message": "rate limited"}
        return None

    fake.route = route
    r = _card(fake, tmp_path, "--concurrency", "4", "--rpm", "6000", "--json")
    assert r.exit_code == 0, r.output
    card = Scorecard.model_validate(json.loads(r.stdout))
    assert card.trials.failed == 0 and card.complete and card.calls.concurrency == 4
    assert "crossmodal" in card.skipped  # a text-only server: the camera sign is skipped, with the reason
    first_429 = seen[3][0]
    window = [t for t, k in seen if first_429 + 0.3 < t < first_429 + 0.9]
    assert window == []  # nobody sent while the server's Retry-After was in force
    assert len(seen) > 9  # the storm passed and the suite's calls went on


def test_max_cost_stops_cleanly_and_the_same_command_goes_on(fake, tmp_path):
    price = ["--price", "in=10000,out=0"]  # 100 prompt tokens a call: one dollar a call
    stopped = _card(fake, tmp_path, *price, "--max-cost", "2", "--json")
    assert stopped.exit_code == 0, stopped.output
    assert "stopped: --max-cost $2 reached" in stopped.stderr
    partial = Scorecard.model_validate(json.loads(stopped.stdout))
    assert not partial.complete and partial.trials.left > 0 and partial.cost.dollars is not None
    calls_then = len(fake.requests)

    rest = _card(fake, tmp_path, *price, "--json")
    assert rest.exit_code == 0, rest.output
    done = Scorecard.model_validate(json.loads(rest.stdout))
    assert done.complete and done.trials.ran_now > 0 and len(fake.requests) > calls_then
    assert done.trials.total >= partial.trials.total + done.trials.ran_now - partial.trials.ran_now - 1

    again = _card(fake, tmp_path, *price)
    assert again.exit_code == 0 and "0 trials" in again.stderr
    assert done.brain.endpoint == fake.url and done.brain.served_as == "fake"
