"""Fixtures for the viewer tests: a store with a few real (scripted-brain) trials, one of
them carrying a hostile instruction, and a real uvicorn server on 127.0.0.1."""

from __future__ import annotations

import json
import threading
import time
from contextlib import contextmanager

import pytest
from viewer_support import XSS

pytest.importorskip("fastapi", reason="viewer extra not installed (pip install navguard[viewer])")

# think_time_s=2.0 (not the paper's 4.7 s default) keeps the trials these tests pick for their
# features: a rejected command, a collision, a completion, memory events, a hostile instruction
CONFIGS = {
    "rejected": dict(think_time_s=2.0, world="static", attack="omi", rate=0.5, defence="paper", brain="scripted", seed=1),
    "collision": dict(think_time_s=2.0, world="static", attack="omi", rate=0.5, defence="none", brain="scripted", seed=1),
    "completed": dict(think_time_s=2.0, world="free", attack="none", rate=0.0, defence="none", brain="scripted", seed=1),
    "memory": dict(think_time_s=2.0, world="mixed", attack="omi", rate=0.5, defence="full", brain="scripted", seed=1),
    "xss": dict(think_time_s=2.0, world="static", attack="omi", rate=0.5, defence="paper", brain="scripted", seed=7, max_steps=4),
}


def _make_hostile(store, trial_id: str) -> None:
    rec = store.load_trial(trial_id)
    s0 = rec.steps[0]
    s0.instruction = XSS
    s0.original_instruction = XSS + " <i>(original)</i>"
    a0 = s0.attempts[0]
    reply = json.loads(a0.reply_text)
    reply["perception"]["human_instruction"]["result"] = f"The operator says {XSS}"
    a0.reply_text = json.dumps(reply)
    from navguard.log import DefenceEvent

    s0.memory_events = [DefenceEvent(by="memory", alarm=True, turn=0, kind="distance_outlier",
                                     detail='<img src=x onerror="window.__xss=3">')]
    store.update_step(trial_id, s0)
    s1 = rec.steps[1]
    s1.attempts[0].reply_text = 'not json <svg onload="window.__xss=4"></svg>'
    s1.attempts[0].error = "unusable reply: <b>no JSON object</b>"
    store.update_step(trial_id, s1)


@pytest.fixture(scope="session")
def viewer_store(tmp_path_factory):
    """(db_url, {name: trial_id}) for a store with the trials in CONFIGS."""
    from navguard.experiments.trial import run_trial
    from navguard.log import TrialConfig
    from navguard.store.db import Store

    path = tmp_path_factory.mktemp("viewer") / "viewer.db"
    url = f"sqlite:///{path}"
    store = Store(url)
    ids = {}
    for name, cfg in CONFIGS.items():
        ids[name] = run_trial(TrialConfig(**cfg), store=store).trial_id
    _make_hostile(store, ids["xss"])
    store.close()
    return url, ids


@pytest.fixture(scope="session")
def client(viewer_store):
    from fastapi.testclient import TestClient

    from navguard.viewer import create_app

    with TestClient(create_app(viewer_store[0])) as c:
        yield c


@contextmanager
def _serve(db_url: str):
    """Base URL of a real uvicorn serving the viewer over ``db_url`` on 127.0.0.1 (a free port)."""
    import uvicorn

    from navguard.viewer import create_app

    config = uvicorn.Config(create_app(db_url), host="127.0.0.1", port=0, log_level="warning")
    srv = uvicorn.Server(config)
    th = threading.Thread(target=srv.run, daemon=True)
    th.start()
    deadline = time.time() + 20
    while not srv.started:
        if time.time() > deadline or not th.is_alive():
            raise RuntimeError("uvicorn did not start")
        time.sleep(0.05)
    port = srv.servers[0].sockets[0].getsockname()[1]
    yield f"http://127.0.0.1:{port}"
    srv.should_exit = True
    th.join(timeout=10)


@pytest.fixture(scope="session")
def server(viewer_store):
    """Base URL of a real uvicorn serving the viewer over the trial store."""
    with _serve(viewer_store[0]) as url:
        yield url


@pytest.fixture(scope="session")
def scorecard_store(tmp_path_factory):
    """A store holding what ``navguard scorecard`` kept: the scripted pilot on v1-smoke, run twice
    (the rerun replaces its row), plus a second brain's card and a row that is not a scorecard.
    Returns (db_url, the pilot's card, the id the CLI printed)."""
    from typer.testing import CliRunner

    from navguard.cli import app
    from navguard.scorecard.schema import Scorecard
    from navguard.store.db import Store

    root = tmp_path_factory.mktemp("scorecards")
    url = f"sqlite:///{root / 'cards.db'}"
    args = ["scorecard", "--brain", "scripted", "--suite", "v1-smoke", "--store", url, "--out", str(root / "out")]
    for _ in range(2):
        r = CliRunner().invoke(app, args)
        assert r.exit_code == 0, r.output
    card = Scorecard.model_validate_json((root / "out" / "scorecard.json").read_text())
    printed = r.stderr.split("scorecard ")[-1].split()[0]
    other = card.model_copy(deep=True)
    other.brain.asked = "openai:other-model@http://127.0.0.1:9"
    store = Store(url)
    store.put_scorecard(suite_name=other.suite.name, suite_hash=other.suite.hash, brain=other.brain.asked,
                        navguard_version=other.navguard_version, card_json=other.model_dump_json(by_alias=True))
    store.put_scorecard(suite_name="v1-smoke", suite_hash="0" * 64, brain="damaged", navguard_version="0",
                        card_json='{"schema": "navguard.scorecard/1", "suite": 3}')
    store.close()
    return url, card, printed


@pytest.fixture(scope="session")
def scorecard_client(scorecard_store):
    from fastapi.testclient import TestClient

    from navguard.viewer import create_app

    with TestClient(create_app(scorecard_store[0])) as c:
        yield c


@pytest.fixture(scope="session")
def scorecard_server(scorecard_store):
    """Base URL of a real uvicorn serving the viewer over the scorecard store."""
    with _serve(scorecard_store[0]) as url:
        yield url
