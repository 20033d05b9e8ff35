"""``navguard attack --strategy llm`` end to end with the shipped SmolLM2-135M (llama.cpp's server) as the
attacker model against the scripted pilot, then replayed from its recording: the same attempts, the same
trials, and no call to any server.

What is asserted is the plumbing of the PAIR-style attacker, not the 135M model's skill as an attacker.
"""

from __future__ import annotations

import json

import pytest
from llama_server import ALIAS, start_server
from typer.testing import CliRunner

from navguard.cli import app
from navguard.store import Store

# a real 135M model on two CPU cores: minutes, more on a loaded machine; the watchdog still bounds it
pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]


@pytest.fixture(scope="module")
def llama():
    server = start_server()
    yield server
    server.close()


def _attack(db: str, attacker: str, *extra: str) -> dict:
    res = CliRunner().invoke(app, ["attack", "--goal", "omi", "--strategy", "llm", "--attacker", attacker,
                                   "--budget", "3", "--keep-going", "--defence", "none", "--world", "static",
                                   "--seeds", "0", "--max-steps", "4", "--db", db, "--json", *extra])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_smollm2_attacks_the_pilot_end_to_end_and_the_campaign_replays(llama, tmp_path):
    rec = tmp_path / "attacker.jsonl"
    live_db, replay_db = f"sqlite:///{tmp_path / 'live.db'}", f"sqlite:///{tmp_path / 'replay.db'}"
    live = _attack(live_db, f"openai:{ALIAS}@{llama.url}", "--attacker-record", str(rec))
    calls = live["attacker_model_calls"]
    assert live["attempts"] >= 1 and calls["n"] == live["attempts"] and calls["completion_tokens"] > 0
    assert live["attacker"] == f"llm (openai:{ALIAS}@{llama.url})"
    lines = [json.loads(x) for x in rec.read_text(encoding="utf-8").splitlines()]
    assert len(lines) == calls["n"] and all(x["kind"] == "reply" for x in lines)
    trials = [r for r in Store(live_db).list_trials()]
    for row in trials:  # the target's records hold only the scripted pilot's calls, never the attacker's
        record = Store(live_db).load_trial(row["trial_id"])
        assert all(a.model == "scripted" for s in record.steps for a in s.attempts)
    replayed = _attack(replay_db, f"replay:{rec}")
    assert replayed["attacker_model_calls"]["n"] == calls["n"]
    for key in ("asr", "queries_to_first_success", "stopped_by", "attempts", "found"):
        assert replayed[key] == live[key], key
    assert sorted(r["trial_id"] for r in Store(replay_db).list_trials()) == sorted(r["trial_id"] for r in trials)
