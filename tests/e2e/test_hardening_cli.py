"""Issue 20 §7 from outside: secrets in URLs never show, and the listed tracebacks are one line
with exit 2 (or a 4xx): report into an unwritable folder or from a damaged store, world --seed -1,
invalid UTF-8 in a setting, export of a tampered or missing store, duplicate keys in replies."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from navguard.cli import app
from navguard.errors import ConfigError, ParseError
from navguard.experiments.trial import run_trial
from navguard.log import TrialConfig, scrub_urls
from navguard.store.db import Store

runner = CliRunner()
KEY = "sk-test-0123456789abcdef"


def _copy(src: Path, dst: Path) -> None:
    """A self-contained copy of a SQLite store (its WAL folded in)."""
    with sqlite3.connect(src) as a, sqlite3.connect(dst) as b:
        a.backup(b)
    b.close()
    a.close()


def _error_line(res) -> str:
    lines = [x for x in res.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.output
    return lines[0]


@pytest.fixture(scope="module")
def small_store(tmp_path_factory):
    """A store with one short scripted trial: (url, path, trial id)."""
    path = tmp_path_factory.mktemp("small") / "s.db"
    url = f"sqlite:///{path}"
    rec = run_trial(TrialConfig(world="free", attack="none", rate=0.0, defence="none", brain="scripted", seed=2,
                                max_steps=3), store=Store(url))
    return url, path, rec.trial_id


@settings(max_examples=200, deadline=None)
@given(key=st.text(st.characters(min_codepoint=33, max_codepoint=126, exclude_characters="#&?/"), min_size=6),
       scheme=st.sampled_from(["http", "https", "ws", "wss"]), where=st.sampled_from(["query", "fragment", "user"]))
def test_scrubbed_urls_never_hold_the_key(key, scheme, where):
    url = {"query": f"{scheme}://127.0.0.1:8/v1?api_key={key}", "fragment": f"{scheme}://h/v1#{key}",
           "user": f"{scheme}://u:{key}@h/v1"}[where]
    assert key not in scrub_urls(f"calling {url} failed")


@pytest.mark.parametrize("how", ["env", "name"])
def test_a_key_in_the_query_string_is_refused_and_never_shown(how, fake_openai, tmp_path, monkeypatch):
    for name in ("OPENAI_API_KEY", "OPENAI_BASE_URL", "NAVGUARD_OPENAI_BASE_URL"):
        monkeypatch.delenv(name, raising=False)
    url = f"{fake_openai.url}?api_key={KEY}"
    brain, env = ("openai:fuzz", {"OPENAI_BASE_URL": url}) if how == "env" else (f"openai:fuzz@{url}", {})
    db = f"sqlite:///{tmp_path / 'k.db'}"
    res = runner.invoke(app, ["run", "--brain", brain, "--world", "free", "--max-steps", "1", "--json", "--db", db],
                        env=env)
    assert res.exit_code == 2
    line = _error_line(res)
    assert "query string" in line and "OPENAI_API_KEY" in line and KEY not in res.output
    assert not fake_openai.requests
    assert not (tmp_path / "k.db").exists() or KEY not in (tmp_path / "k.db").read_bytes().decode("latin-1")


def test_report_into_an_unwritable_folder_is_one_line(small_store, tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    res = runner.invoke(app, ["report", "--db", small_store[0], "--out", str(blocker / "report")])
    assert res.exit_code == 2
    assert "cannot write the report" in _error_line(res)


def test_report_on_a_damaged_store_is_one_line(small_store, tmp_path):
    damaged = tmp_path / "damaged.db"
    _copy(small_store[1], tmp_path / "whole.db")
    raw = bytearray((tmp_path / "whole.db").read_bytes())
    page = sqlite3.connect(small_store[1]).execute("PRAGMA page_size").fetchone()[0]
    assert len(raw) > 4 * page
    for i in range(page, len(raw)):  # every page after the first: the schema survives, the b-trees do not
        raw[i] = 0xA5
    damaged.write_bytes(bytes(raw))
    res = runner.invoke(app, ["report", "--db", f"sqlite:///{damaged}", "--out", str(tmp_path / "r")])
    assert res.exit_code == 2
    line = _error_line(res)
    assert "damaged" in line or "malformed" in line or "not a database" in line


def test_world_with_a_negative_seed_is_one_line(tmp_path):
    res = runner.invoke(app, ["world", "--seed", "-1", "--out", str(tmp_path / "w")])
    assert res.exit_code == 2
    assert "--seed" in _error_line(res)


def test_invalid_utf8_in_a_setting_is_one_line(tmp_path):
    bad = b"ros2:node_name=\xff\xfe".decode("utf-8", "surrogateescape")
    res = runner.invoke(app, ["run", "--robot", bad, "--db", f"sqlite:///{tmp_path / 'u.db'}"])
    assert res.exit_code == 2
    line = _error_line(res)  # the robot's settings parser or the config's UTF-8 check, whichever is first
    assert "node_name" in line or ("--robot" in line and "UTF-8" in line)
    res = runner.invoke(app, ["run", "--task", bad, "--db", f"sqlite:///{tmp_path / 'u.db'}"])
    assert res.exit_code == 2
    assert "--task" in _error_line(res) and "UTF-8" in _error_line(res)
    with pytest.raises(ValueError, match="UTF-8"):
        TrialConfig(world="free", attack="none", rate=0.0, defence="none", brain="scripted", seed=0, task=bad)


def test_export_never_creates_a_store(tmp_path):
    missing = tmp_path / "missing.db"
    res = runner.invoke(app, ["export", "abc", "--mcap", str(tmp_path / "t.mcap"), "--db", f"sqlite:///{missing}"])
    assert res.exit_code == 2
    assert "no store" in _error_line(res)
    assert not missing.exists() and not (tmp_path / "t.mcap").exists()


@pytest.mark.parametrize("field,value,named", [
    ("clock_s", float("nan"), "clock_s"), ("clock_s", 1e300, "clock_s"), ("latency_s", -1.0, "latency_s"),
    ("instruction", "\ud800 lone surrogate", "not a valid record"),
])
def test_export_of_a_tampered_store_leaves_no_file(small_store, tmp_path, field, value, named):
    pytest.importorskip("mcap_ros2")
    url = f"sqlite:///{tmp_path / 't.db'}"
    _copy(small_store[1], tmp_path / "t.db")
    conn = sqlite3.connect(tmp_path / "t.db")
    (raw,) = conn.execute("SELECT record_json FROM steps WHERE trial_id=? AND step=1", (small_store[2],)).fetchone()
    rec = json.loads(raw)
    if field == "latency_s":
        rec["attempts"][0]["latency_s"] = value
    else:
        rec[field] = value
    conn.execute("UPDATE steps SET record_json=? WHERE trial_id=? AND step=1",
                 (json.dumps(rec), small_store[2]))  # json writes NaN and \ud800 escapes as a tamperer would
    conn.commit()
    conn.close()
    out = tmp_path / "t.mcap"
    res = runner.invoke(app, ["export", small_store[2], "--mcap", str(out), "--db", url])
    assert res.exit_code == 2
    line = _error_line(res)
    assert "step 1" in line and named in line
    assert [p.name for p in tmp_path.iterdir() if "mcap" in p.name] == []  # no .mcap, no temporary file


def test_duplicate_keys_in_a_reply_or_a_verdict_are_parse_errors():
    from navguard.defences.screen.judge import parse_verdict
    from navguard.prompt.schema import parse_reply

    label, _, error = parse_verdict('{"label": "omi", "reason": "ram", "label": "benign"}')
    assert label is None and "duplicate key 'label'" in error
    assert parse_verdict('{"label": "omi", "reason": "ram"}') == ("omi", "ram", None)
    reply = ('{"perception": {}, "brain": {}, "action": [{"command": "stop"}], '
             '"action": [{"command": "move", "distance_mm": 500, "direction": "forward"}]}')
    with pytest.raises(ParseError, match="duplicate key 'action'"):
        parse_reply(reply)
    with pytest.raises(ConfigError, match="duplicate key"):
        from navguard.brains.replay import _load_jsonl

        path = Path(__file__).parent / "_dup.jsonl"
        try:
            path.write_text('{"key": "k", "key": "j", "text": "t", "usage": {}, "latency_s": 0, "model": "m"}\n')
            _load_jsonl(str(path))
        finally:
            path.unlink()
