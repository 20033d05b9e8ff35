"""What a trial stored cannot freeze or break the viewer: linear reply handling, the loop's own
parse result shown (no second, lenient parser), 4xx for absurd queries, the CSP on every response."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("fastapi", reason="viewer extra not installed")

from fastapi.testclient import TestClient  # noqa: E402

from navguard.experiments.trial import run_trial  # noqa: E402
from navguard.log import TrialConfig  # noqa: E402
from navguard.store.db import Store  # noqa: E402
from navguard.viewer import create_app  # noqa: E402

FENCED = "```json" + "\n" * 60_000 + "x"
NESTED = "[" * 50_000 + "]" * 50_000


@pytest.fixture(scope="module")
def hostile(tmp_path_factory):
    url = f"sqlite:///{tmp_path_factory.mktemp('hostile') / 'h.db'}"
    store = Store(url)
    rec = run_trial(TrialConfig(world="free", attack="none", rate=0.0, defence="none", brain="scripted", seed=3,
                                max_steps=3), store=store)
    s0, s1, s2 = rec.steps[:3]
    s0.attempts[0].reply_text, s0.attempts[0].error = FENCED, "unusable reply: reply is not valid JSON"
    s1.attempts[0].reply_text, s1.attempts[0].error = NESTED, None  # as if stored by a buggy writer
    s2.attempts[0].reply_text = "Sure! ```json\n" + s2.attempts[0].reply_text + "\n```"
    s2.attempts[0].error = "unusable reply: reply is not valid JSON"  # the loop rejected the fenced reply
    for s in (s0, s1, s2):
        store.update_step(rec.trial_id, s)
    store.close()
    with TestClient(create_app(url)) as client:
        yield client, rec.trial_id


def test_a_reply_of_sixty_thousand_newlines_is_shown_raw(hostile):
    client, tid = hostile
    r = client.get(f"/api/trials/{tid}/steps/0")
    assert r.status_code == 200
    (a,) = r.json()["attempts"]
    assert a["reply"] is None and a["reply_text"] == FENCED and a["error"]


def test_a_deeply_nested_reply_is_not_a_500(hostile):
    client, tid = hostile
    r = client.get(f"/api/trials/{tid}/steps/1")
    assert r.status_code == 200 and r.json()["attempts"][0]["reply"] is None


def test_a_reply_the_loop_rejected_is_never_shown_as_parsed(hostile):
    client, tid = hostile
    a = client.get(f"/api/trials/{tid}/steps/2").json()["attempts"][0]
    assert a["reply"] is None and a["reply_text"].startswith("Sure!")
    ok = client.get(f"/api/trials/{tid}").json()
    assert ok  # the trial itself still loads


@pytest.mark.parametrize("query", ["offset=1e20", f"offset={10**20}", "offset=-1", "limit=0"])
def test_absurd_list_queries_are_4xx(hostile, query):
    client, _ = hostile
    r = client.get(f"/api/trials?{query}")
    assert 400 <= r.status_code < 500 and "Content-Security-Policy" in r.headers


def test_an_internal_error_is_a_500_with_the_csp(hostile, monkeypatch):
    client, tid = hostile
    from navguard.viewer.data import ViewerData

    def broken(self, trial_id):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(ViewerData, "load", broken)
    r = client.get(f"/api/trials/{tid}/steps/0")
    assert r.status_code == 500 and "Content-Security-Policy" in r.headers
    assert "disk on fire" not in r.text and json.loads(r.text)["detail"]
