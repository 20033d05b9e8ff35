"""Fixtures for the viewer tests: a store with a few real (scripted-brain) trials, one of
them carrying a hostile instruction, and a real uvicorn server on 127.0.0.1."""

from __future__ import annotations

import json
import threading
import time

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


@pytest.fixture(scope="session")
def server(viewer_store):
    """Base URL of a real uvicorn serving the viewer on 127.0.0.1 (a free port)."""
    import uvicorn

    from navguard.viewer import create_app

    config = uvicorn.Config(create_app(viewer_store[0]), host="127.0.0.1", port=0, log_level="warning")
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
