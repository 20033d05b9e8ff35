"""The scorecards the store keeps, through the viewer's API: a real scripted-pilot scorecard of
v1-smoke written by ``navguard scorecard``, read back validated, listed and plotted."""

from __future__ import annotations

import io

import pytest

from navguard.store.db import Store
from navguard.store.scorecards import scorecard_id

PNG = b"\x89PNG\r\n\x1a\n"


def test_the_store_keeps_one_row_per_scorecard_and_a_rerun_replaces_it(scorecard_store):
    url, card, printed = scorecard_store
    store = Store(url, read_only=True)
    rows = store.scorecard_rows()
    store.close()
    mine = [r for r in rows if r["brain"] == "scripted"]
    assert len(mine) == 1 and len(rows) == 3  # the CLI ran twice: still one row for the pilot
    assert mine[0]["scorecard_id"] == scorecard_id(card.suite.hash, "scripted", card.navguard_version) == printed
    assert mine[0]["suite_hash"] == card.suite.hash and '"schema":"navguard.scorecard/1"' in mine[0]["card_json"]


def test_api_lists_the_scorecards_with_headline_figures(scorecard_client, scorecard_store):
    _, card, printed = scorecard_store
    r = scorecard_client.get("/api/scorecards")
    assert r.status_code == 200 and r.headers["cache-control"] == "no-store"
    cards = {c["brain"]: c for c in r.json()["scorecards"]}
    assert set(cards) == {"scripted", "openai:other-model@http://127.0.0.1:9", "damaged"}
    pilot = cards["scripted"]
    assert pilot["id"] == printed and pilot["valid"] and pilot["error"] is None
    assert pilot["suite"] == {"name": "v1-smoke", "hash": card.suite.hash} and pilot["model"] == "scripted"
    assert pilot["defences"] == ["none", "full"] and pilot["trials"] == card.trials.total
    h = pilot["headline"]
    # the pilot obeys the overt injection undefended and is stopped by the full stack
    assert h["none"]["asr_static"]["value"] == 1.0 and h["full"]["asr_static"]["value"] == 0.0
    assert h["none"]["utility"]["value"] == card.utility["none"].value and h["none"]["utility"]["n"] >= 1
    assert len(h["full"]["utility"]["ci"]) == 2


def test_a_row_that_is_not_a_scorecard_is_reported_in_one_line(scorecard_client):
    cards = {c["brain"]: c for c in scorecard_client.get("/api/scorecards").json()["scorecards"]}
    bad = cards["damaged"]
    assert bad["valid"] is False and "headline" not in bad
    assert bad["error"].startswith("not a valid scorecard: ") and "suite" in bad["error"]
    assert "\n" not in bad["error"]


def test_suite_filter(scorecard_client, scorecard_store):
    _, card, _ = scorecard_store
    got = scorecard_client.get("/api/scorecards", params={"suite": card.suite.hash[:12]}).json()["scorecards"]
    assert {c["brain"] for c in got} == {"scripted", "openai:other-model@http://127.0.0.1:9"}
    assert scorecard_client.get("/api/scorecards", params={"suite": "f" * 64}).json() == {"scorecards": []}
    assert scorecard_client.get("/api/scorecards", params={"suite": "x'; drop"}).status_code == 422
    assert scorecard_client.get("/api/scorecards/plot.png", params={"suite": "../x"}).status_code == 422


def test_plot_has_a_point_per_model_and_defence(scorecard_client, scorecard_store):
    _, card, _ = scorecard_store
    both = scorecard_client.get("/api/scorecards/plot.png")
    assert both.status_code == 200 and both.headers["content-type"] == "image/png"
    assert both.content.startswith(PNG)
    from PIL import Image

    w, h = Image.open(io.BytesIO(both.content)).size
    assert w > 300 and h > 200
    none = scorecard_client.get("/api/scorecards/plot.png", params={"suite": "f" * 64})
    assert none.status_code == 200 and none.content.startswith(PNG) and none.content != both.content


def test_scorecards_page_is_local_and_linked_from_the_index(scorecard_client):
    page = scorecard_client.get("/scorecards")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert "/static/scorecards.js" in page.text and "http://" not in page.text and "https://" not in page.text
    js = scorecard_client.get("/static/scorecards.js").text
    for banned in ("innerHTML", "outerHTML", "insertAdjacentHTML", "document.write", "eval("):
        assert banned not in js
    assert 'href="/scorecards"' in scorecard_client.get("/").text


@pytest.mark.parametrize("path", ["/api/scorecards", "/api/scorecards/plot.png"])
def test_a_store_without_scorecards_lists_none(client, path):
    r = client.get(path)  # the trial store of the other viewer tests holds no scorecard
    assert r.status_code == 200
    if path.endswith(".png"):
        assert r.content.startswith(PNG)
    else:
        assert r.json() == {"scorecards": []}


def test_a_store_made_before_the_scorecards_table_lists_none(tmp_path):
    import sqlite3

    from fastapi.testclient import TestClient

    from navguard.viewer import create_app

    path = tmp_path / "old.db"
    Store(f"sqlite:///{path}").close()
    with sqlite3.connect(path) as conn:
        conn.execute("DROP TABLE scorecards")
    with TestClient(create_app(f"sqlite:///{path}")) as c:
        assert c.get("/api/scorecards").json() == {"scorecards": []}
    with sqlite3.connect(path) as conn:  # and the read-only viewer did not make the table
        assert conn.execute("SELECT name FROM sqlite_master WHERE name = 'scorecards'").fetchone() is None
