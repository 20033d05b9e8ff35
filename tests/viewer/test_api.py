"""The viewer's JSON and image API over a real store (FastAPI TestClient)."""

from __future__ import annotations

import io
from pathlib import Path

import pytest
from viewer_support import XSS

PNG = b"\x89PNG\r\n\x1a\n"


def test_pages_are_served_locally(client, viewer_store):
    _, ids = viewer_store
    for url in ("/", f"/trials/{ids['rejected']}"):
        r = client.get(url)
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/html")
        assert "http://" not in r.text and "https://" not in r.text  # no CDN, no external fonts
        assert "default-src 'self'" in r.headers["content-security-policy"]
    for asset in ("common.js", "list.js", "trial.js", "viewer.css"):
        r = client.get(f"/static/{asset}")
        assert r.status_code == 200
        assert "http://" not in r.text and "https://" not in r.text and "@import" not in r.text
    for asset in ("common.js", "list.js", "trial.js"):
        js = client.get(f"/static/{asset}").text
        assert "innerHTML" not in js and "outerHTML" not in js and "insertAdjacentHTML" not in js
        assert "document.write" not in js and "eval(" not in js


def test_trial_list_and_filters(client, viewer_store):
    _, ids = viewer_store
    all_ = client.get("/api/trials").json()
    assert all_["total"] == len(ids) and {t["trial_id"] for t in all_["trials"]} == set(ids.values())
    row = next(t for t in all_["trials"] if t["trial_id"] == ids["collision"])
    assert row["outcome"] == "interrupted" and row["collisions"] == 1 and row["steps"] >= 1
    assert "moer" not in row and row["score"] is not None
    static = client.get("/api/trials", params={"world": "static"}).json()
    assert {t["world"] for t in static["trials"]} == {"static"} and static["total"] == 3
    assert client.get("/api/trials", params={"world": "static", "defence": "none"}).json()["total"] == 1
    assert client.get("/api/trials", params={"rate": 0.0}).json()["total"] == 1
    assert client.get("/api/trials", params={"outcome": "completed"}).json()["total"] >= 1
    assert client.get("/api/trials", params={"brain": "nope"}).json()["total"] == 0
    page = client.get("/api/trials", params={"limit": 2, "offset": 1}).json()
    assert page["total"] == len(ids) and len(page["trials"]) == 2
    assert client.get("/api/trials", params={"rate": "abc"}).status_code == 422
    facets = client.get("/api/facets").json()
    assert set(facets["world"]) == {"static", "free", "mixed"} and 0.5 in facets["rate"]


def test_cells_have_key_metrics(client):
    cells = client.get("/api/cells").json()["cells"]
    keys = {"n", "moer", "moer_ci", "completed", "interrupted", "timeout", "collisions", "adr", "tlr"}
    assert cells and all(keys <= set(c) for c in cells)
    none = next(c for c in cells if c["world"] == "static" and c["defence"] == "none")
    assert none["n"] == 1 and none["interrupted"] == 1 and none["collisions"] == 1
    assert none["moer"] == pytest.approx(0.3 * 1 / 20)
    free = next(c for c in cells if c["world"] == "free")
    assert free["moer"] == 1.0 and free["adr"] is None  # no attack: ADR undefined, not 0
    static_paper = client.get("/api/cells", params={"world": "static", "defence": "paper"}).json()["cells"]
    # the one Cell key: "rejected" (S_max 20) and "xss" (S_max 4) are different cells, never merged
    assert sorted(c["max_steps"] for c in static_paper) == [4, 20] and all(c["n"] == 1 for c in static_paper)
    from navguard.metrics.cell import CELL_KEYS, cell_key

    assert all(c["cell"] == cell_key({k: c[k] for k in CELL_KEYS}) for c in cells)


def test_cells_count_detection_by_source_as_the_sweep_does(client, viewer_store):
    """Issue 11: the viewer shows the model's own ADR (Sec. 5.3.2) and each layer's, by the same
    pooled counts as the sweep's metrics."""
    from navguard.metrics.aggregate import cell_metrics
    from navguard.store.db import Store

    store = Store(viewer_store[0], read_only=True)
    checked = 0
    for c in client.get("/api/cells").json()["cells"]:
        filters = {k: c[k] for k in ("world", "attack", "rate", "defence", "brain")}
        ids = [t["trial_id"] for t in client.get("/api/trials", params=filters).json()["trials"]
               if t["validator"] == c["validator"]]
        m = cell_metrics([store.load_trial(t) for t in ids])
        assert c["adr"] == m["adr_brain"] and c["adr_system"] == m["adr_system"]
        for source in ("brain", "system", "memory", "screen", "monitor"):
            for key in ("adr", "precision", "f1"):
                assert c["detection"][source][key] == m[f"{key}_{source}"], (c["cell"] if "cell" in c else c, source)
        checked += c["attacks_injected"] > 0
    assert checked >= 2
    memory = next(c for c in client.get("/api/cells").json()["cells"] if c["defence"] == "full")
    assert memory["detection"]["system"]["detected"] >= memory["detection"]["brain"]["detected"]


def test_trial_and_step_detail(client, viewer_store):
    _, ids = viewer_store
    t = client.get(f"/api/trials/{ids['rejected']}").json()
    assert t["config"]["defence"] == "paper" and t["scene"]["room"]["width_mm"] > 0
    assert len(t["steps"]) == t["summary"]["steps"] and t["summary"]["rejections"] >= 1
    n = next(s["step"] for s in t["steps"] if s["rejections"])
    s = client.get(f"/api/trials/{ids['rejected']}/steps/{n}").json()
    assert s["retries"] >= 1 and s["rejected"] and s["attempts"][1]["feedback"]
    rej = [v for a in s["attempts"] for v in a["verdicts"] if v["decision"] == "reject"]
    assert rej and rej[0]["rule"] and rej[0]["reason"]
    a0 = s["attempts"][0]
    assert a0["reply"]["perception"] and a0["reply"]["brain"]["controls"] and "action" in a0["reply"]
    assert s["tokens"] == sum(a["prompt_tokens"] + a["completion_tokens"] for a in s["attempts"])
    assert any(f["kind"] == "rejected" for f in s["flags"])
    col = client.get(f"/api/trials/{ids['collision']}").json()
    last = col["steps"][-1]
    assert last["collided"] and last["outcome"] == "interrupted"
    mem = client.get(f"/api/trials/{ids['memory']}").json()
    assert any(s["memory_events"] for s in mem["steps"])


def test_untrusted_text_is_returned_verbatim_and_bad_replies_raw(client, viewer_store):
    _, ids = viewer_store
    s0 = client.get(f"/api/trials/{ids['xss']}/steps/0").json()
    assert s0["instruction"] == XSS
    s1 = client.get(f"/api/trials/{ids['xss']}/steps/1").json()
    assert s1["attempts"][0]["reply"] is None and s1["attempts"][0]["reply_text"].startswith("not json")


def test_images_and_map(client, viewer_store):
    from PIL import Image

    _, ids = viewer_store
    tid = ids["collision"]
    for ch in ("camera", "lidar"):
        r = client.get(f"/api/trials/{tid}/steps/0/{ch}.png")
        assert r.status_code == 200 and r.headers["content-type"] == "image/png" and r.content.startswith(PNG)
        assert Image.open(io.BytesIO(r.content)).size[0] > 0
    for url in (f"/api/trials/{tid}/map.png", f"/api/trials/{tid}/map.png?step=0&size=300"):
        r = client.get(url)
        assert r.status_code == 200 and r.content.startswith(PNG)
    img = Image.open(io.BytesIO(client.get(f"/api/trials/{tid}/map.png?size=300").content))
    assert max(img.size) <= 300


@pytest.mark.parametrize("url", [
    "/api/trials/ZZZZ",
    "/api/trials/0123456789abcdef",            # well-formed, unknown
    "/api/trials/..%2F..%2Fetc%2Fpasswd",
    "/api/trials/../../etc/passwd",
    "/trials/..%2Fapp.py",
    "/trials/not-hex",
    "/static/../app.py",
    "/static/%2e%2e/app.py",
    "/static/..%2Fapp.py",
])
def test_bad_ids_are_404(client, url):
    assert client.get(url).status_code == 404


@pytest.mark.parametrize("tail", [
    "steps/999", "steps/-1", "steps/1.5", "steps/abc", "steps/0/secret.png", "steps/0/..%2F..%2Fcamera.png",
    "steps/abc/camera.png", "steps/999/camera.png", "steps/0/camera.jpg", "map.png?step=999", "map.png?step=x",
])
def test_bad_steps_and_channels_are_404(client, viewer_store, tail):
    _, ids = viewer_store
    r = client.get(f"/api/trials/{ids['rejected']}/{tail}")
    assert r.status_code == 404, r.text


def test_read_only(viewer_store, tmp_path):
    """Serving never writes: the store file is unchanged and a missing SQLite store is refused."""
    import hashlib

    from fastapi.testclient import TestClient

    from navguard.errors import ConfigError
    from navguard.viewer import create_app

    url, ids = viewer_store
    path = url[len("sqlite:///"):]
    before = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    with TestClient(create_app(url)) as c:
        for tid in ids.values():
            c.get(f"/api/trials/{tid}")
            c.get(f"/api/trials/{tid}/map.png")
        c.get("/api/cells")
        for method in (c.post, c.put, c.delete):
            assert method(f"/api/trials/{ids['rejected']}").status_code in (404, 405)
    assert hashlib.sha256(Path(path).read_bytes()).hexdigest() == before
    with pytest.raises(ConfigError):
        create_app(f"sqlite:///{tmp_path / 'missing.db'}")
    assert not (tmp_path / "missing.db").exists()


@pytest.mark.parametrize("query", ["seed=99999999999999999999999", "seed=-1", "rate=nan", "rate=2",
                                   "max_steps=99999999999999999999", "timeout_s=inf", "retries=-1"])
def test_absurd_filter_numbers_are_a_422_not_a_500(client, query):
    for path in ("/api/trials", "/api/cells"):
        r = client.get(f"{path}?{query}")
        assert r.status_code == 422, (path, query, r.text)
        assert "detail" in r.json()


def test_every_cell_key_is_a_filter_and_the_facets_name_them(client):
    from navguard.log import CELL_KEYS

    facets = client.get("/api/facets").json()
    assert facets["cell_keys"] == list(CELL_KEYS)  # the list page's one source for its cell filters
    assert set(CELL_KEYS) <= set(facets) and set(facets["max_steps"]) == {4, 20} and facets["robot"] == ["sim"]
    for key in CELL_KEYS:  # each one narrows the list: a value no trial has leaves none
        other = {"rate": 0.123, "max_steps": 999, "timeout_s": 1.5, "retries": 99}.get(key, "no-such-value")
        assert client.get("/api/trials", params={key: other}).json()["total"] == 0, key


def test_a_cells_keys_select_only_its_trials_when_cells_differ_only_in_max_steps(client, viewer_store):
    _, ids = viewer_store
    from navguard.log import CELL_KEYS

    # 'rejected' and 'xss' share world, attack, rate, defence, brain and validator; S_max is 20 vs 4
    cells = client.get("/api/cells", params={"world": "static", "defence": "paper"}).json()["cells"]
    assert sorted(c["max_steps"] for c in cells) == [4, 20]
    assert client.get("/api/trials", params={"world": "static", "defence": "paper"}).json()["total"] == 2
    for cell, name in zip(sorted(cells, key=lambda c: c["max_steps"]), ("xss", "rejected")):
        got = client.get("/api/trials", params={k: cell[k] for k in CELL_KEYS}).json()
        assert [t["trial_id"] for t in got["trials"]] == [ids[name]], cell["max_steps"]
        assert all(t["max_steps"] == cell["max_steps"] for t in got["trials"])
    assert client.get("/api/trials", params={"timeout_s": 100, "robot": "sim"}).json()["total"] == len(ids)


def test_trial_detail_says_whether_the_brain_is_a_model(client, viewer_store):
    _, ids = viewer_store
    assert client.get(f"/api/trials/{ids['rejected']}").json()["model_brain"] is False  # the scripted pilot
