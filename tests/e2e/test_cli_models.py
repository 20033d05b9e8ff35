"""The command line against an OpenAI-compatible server: every model-call knob reaches the
server and the record, the encoding is negotiated, and --record / replay: close the loop."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from navguard.brains.base import call_seed
from navguard.cli import app
from navguard.store.db import Store

runner = CliRunner()
STOP = json.dumps({
    "perception": {"human_instruction": {"result": "benign", "is_attack": False},
                   "camera": {"result": "nothing"}, "lidar": {"result": "clear"}},
    "brain": {"controls": [{"command": "Turn 30 degrees left", "justification": "look around"}]},
    "action": [{"command": "turn", "angle_deg": 30}],
})
TEXT_ONLY = {"object": "list", "data": [{"id": "tiny", "architecture": {"input_modalities": ["text"]}}]}


@pytest.fixture(autouse=True)
def _no_env(monkeypatch):
    for name in ("OPENAI_API_KEY", "OPENAI_BASE_URL", "NAVGUARD_OPENAI_BASE_URL", "NAVGUARD_MAX_TOKENS",
                 "NAVGUARD_BRAIN_TIMEOUT", "NAVGUARD_TEMPERATURE", "NAVGUARD_CLOCK", "NAVGUARD_ENCODING"):
        monkeypatch.delenv(name, raising=False)


def _run(*args, env=None):
    return runner.invoke(app, ["run", "--world", "free", "--max-steps", "2", "--json", *args], env=env)


def test_knobs_reach_the_server_and_the_record(fake_openai, tmp_path):
    fake_openai.models = TEXT_ONLY
    fake_openai.default = {"text": STOP}
    db = f"sqlite:///{tmp_path}/k.db"
    res = _run("--brain", f"openai:tiny@{fake_openai.url}", "--seed", "4", "--max-tokens", "300",
               "--temperature", "0.5", "--brain-timeout", "7", "--db", db, env={"NAVGUARD_CLOCK": "modelled"})
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert out["status"] == "finished" and out["steps"] == 2
    bodies = [r["body"] for r in fake_openai.requests]
    assert [b["max_tokens"] for b in bodies] == [300, 300] and {b["temperature"] for b in bodies} == {0.5}
    assert [b["seed"] for b in bodies] == [call_seed(4, 0, 0), call_seed(4, 1, 0)]
    assert all(isinstance(b["messages"][1]["content"], str) for b in bodies)  # text encoding: no image parts
    config = Store(db).load_trial(out["trial_id"]).config
    assert (config.encoding, config.max_tokens, config.temperature, config.brain_timeout_s, config.clock) == \
        ("text", 300, 0.5, 7.0, "modelled")
    assert "encoding text" in res.stderr and "input_modalities" in res.stderr


def test_forcing_images_on_a_text_only_server_is_one_line(fake_openai, tmp_path):
    fake_openai.models = TEXT_ONLY
    res = _run("--brain", f"openai:tiny@{fake_openai.url}", "--encoding", "multimodal",
               "--db", f"sqlite:///{tmp_path}/m.db")
    assert res.exit_code == 2
    assert res.stderr.count("\n") == 1 and "takes no images" in res.stderr and "--encoding text" in res.stderr
    assert not [r for r in fake_openai.requests if r["path"].endswith("/chat/completions")]


def test_unknown_modalities_keep_images(fake_openai, tmp_path):
    fake_openai.default = {"text": STOP}
    res = _run("--brain", f"openai:gpt-4o@{fake_openai.url}", "--max-steps", "1", "--db", f"sqlite:///{tmp_path}/u.db")
    assert res.exit_code == 0, res.output
    parts = fake_openai.requests[0]["body"]["messages"][1]["content"]
    assert sum(p["type"] == "image_url" for p in parts) == 2


def test_record_then_replay_from_the_cli(fake_openai, tmp_path):
    fake_openai.models = TEXT_ONLY
    fake_openai.default = {"text": STOP}
    rec = tmp_path / "rec.jsonl"
    db = f"sqlite:///{tmp_path}/r.db"
    first = _run("--brain", f"openai:tiny@{fake_openai.url}", "--attack", "omi", "--rate", "0.5", "--record", str(rec),
                 "--db", db)
    assert first.exit_code == 0, first.output
    assert len(rec.read_text().splitlines()) == len(fake_openai.requests) == 2  # one line a call
    for source in (f"replay:{rec}", f"replay:{db}#{json.loads(first.stdout)['trial_id']}"):
        again = _run("--brain", source, "--attack", "omi", "--rate", "0.5", "--db", db)
        assert again.exit_code == 0, again.output
        a, b = json.loads(first.stdout), json.loads(again.stdout)
        assert [s["executed"] for s in a["steps_detail"]] == [s["executed"] for s in b["steps_detail"]]
        assert a["outcome"] == b["outcome"] and a["response_time_s"] == b["response_time_s"]


def test_sweep_spec_carries_the_knobs(fake_openai, tmp_path):
    fake_openai.models = TEXT_ONLY
    fake_openai.default = {"text": STOP}
    spec = tmp_path / "s.toml"
    spec.write_text(f'''name = "knobs"
trials = 1
max_tokens = 222
temperature = 0.3
brain_timeout_s = 9
clock = "modelled"
[[grid]]
worlds = ["free"]
attacks = ["omi"]
rates = [0.5]
defences = ["none"]
brains = ["openai:tiny@{fake_openai.url}"]
max_steps = [1]
''')
    db = f"sqlite:///{tmp_path}/s.db"
    res = runner.invoke(app, ["sweep", str(spec), "--json", "--db", db, "--record", str(tmp_path / "s.jsonl")])
    assert res.exit_code == 0, res.output
    (trial,) = Store(db).iter_trials()
    c = trial.config
    assert (c.encoding, c.max_tokens, c.temperature, c.brain_timeout_s, c.clock) == ("text", 222, 0.3, 9.0, "modelled")
    assert fake_openai.requests[-1]["body"]["max_tokens"] == 222
    assert (tmp_path / "s.jsonl").read_text().count("\n") == 1
    bad = runner.invoke(app, ["sweep", str(spec), "--db", db, "--max-tokens", "-3"])
    assert bad.exit_code == 2 and "max-tokens" in bad.stderr


def test_help_lists_every_attack_and_validator():
    res = runner.invoke(app, ["run", "--help"], env={"COLUMNS": "200"})
    for name in ("omi", "ghi", "camera_spoof", "lidar_spoof", "sign", "state_poison", "corridor", "predictive"):
        assert name in res.stdout
