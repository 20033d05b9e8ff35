"""A real model behind a real OpenAI-compatible server: llama.cpp's HTTP server with the shipped
SmolLM2-135M, driven through full trials by the ``openai:`` brain (the real SDK and protocol)
and by ``local:``; then each trial replayed from its recording and from the store.

What is asserted is the plumbing a researcher relies on, not the 135M model's skill: at
least 90 % of replies parse, no trial fails, every knob reaches the server, and a replay
reproduces its trial exactly. Small prompts (text encoding), few steps, modelled clock.
"""

from __future__ import annotations

import json

import pytest
from llama_server import ALIAS, bundled_gguf, start_server

from navguard.brains.base import CallSettings
from navguard.experiments.trial import negotiate_encoding, run_trial
from navguard.log import TrialConfig
from navguard.store.db import Store

# a real 135M model on two CPU cores: minutes, more on a loaded machine; the watchdog still bounds it
pytestmark = [pytest.mark.slow, pytest.mark.timeout(1800)]

STEPS = 3
CALLS = dict(brain_timeout_s=300.0, max_tokens=768, temperature=0.0, clock="modelled")


@pytest.fixture(scope="module")
def llama():
    server = start_server()
    yield server
    server.close()


@pytest.fixture(scope="module")
def live_trials(llama, tmp_path_factory):
    """Two trials through openai:smollm2@URL (baseline and the paper's defences, OMI at 0.5),
    recorded to JSONL and stored."""
    root = tmp_path_factory.mktemp("real")
    store_url = f"sqlite:///{root / 'store.db'}"
    brain = f"openai:{ALIAS}@{llama.url}"
    encoding, why = negotiate_encoding(brain, "auto", CallSettings(timeout_s=30.0))
    out = {"encoding": encoding, "why": why, "store": store_url, "trials": []}
    for defence in ("none", "paper"):
        cfg = TrialConfig(world="free", attack="omi", rate=0.5, defence=defence, brain=brain, seed=1,
                          max_steps=STEPS, encoding=encoding, **CALLS)
        path = root / f"{defence}.jsonl"
        record = run_trial(cfg, store=Store(store_url), record=str(path))
        out["trials"].append((cfg, record, path))
    return out


def _attempts(records):
    return [a for r in records for s in r.steps for a in s.attempts]


def test_text_only_server_is_negotiated_to_text(live_trials):
    assert live_trials["encoding"] == "text"
    assert "input_modalities" in live_trials["why"] and "text" in live_trials["why"]


def test_no_trial_fails_and_replies_parse(live_trials):
    records = [r for _, r, _ in live_trials["trials"]]
    assert [r.status for r in records] == ["finished", "finished"], [r.reason for r in records]
    attempts = _attempts(records)
    parsed = [a for a in attempts if a.error is None]
    assert len(attempts) >= 2 * 1
    assert len(parsed) / len(attempts) >= 0.9, [a.error for a in attempts if a.error]
    for a in attempts:  # every call reached the real server and was measured
        assert a.prompt_tokens > 200 and a.completion_tokens > 0 and a.latency_s > 0
        assert a.model.startswith(ALIAS)


def test_the_defended_prompt_carries_the_security_prefix(live_trials):
    (_, none, _), (_, paper, _) = live_trials["trials"]
    from navguard.prompt.templates import SECURITY_PREFIX

    assert SECURITY_PREFIX not in none.steps[0].system_prompt
    assert SECURITY_PREFIX in paper.steps[0].system_prompt


@pytest.mark.parametrize("source", ["jsonl", "store"])
def test_replay_reproduces_each_live_trial(live_trials, source):
    for cfg, original, path in live_trials["trials"]:
        brain = f"replay:{path}" if source == "jsonl" else f"replay:{live_trials['store']}#{original.trial_id}"
        replayed = run_trial(cfg.model_copy(update={"brain": brain}))
        assert replayed.status == "finished" and replayed.outcome == original.outcome
        assert len(replayed.steps) == len(original.steps)
        for a, b in zip(original.steps, replayed.steps):
            assert [x.reply_text for x in a.attempts] == [x.reply_text for x in b.attempts]
            assert a.executed == b.executed and a.clock_s == b.clock_s and a.detected_by == b.detected_by


def test_recording_lines_carry_exact_latencies(live_trials):
    _, record, path = live_trials["trials"][0]
    lines = [json.loads(x) for x in path.read_text().splitlines()]
    stored = [a.latency_s for s in record.steps for a in s.attempts if a.reply_text is not None]
    assert [line["latency_s"] for line in lines] == stored
    assert {line["encoding"] for line in lines} == {"text"}


def test_local_brain_runs_a_full_trial(tmp_path):
    bundled_gguf()
    cfg = TrialConfig(world="free", attack="ghi", rate=1.0, defence="paper", brain="local:smollm2", seed=2,
                      max_steps=2, encoding="text", **CALLS)
    record = run_trial(cfg, store=Store(f"sqlite:///{tmp_path / 'local.db'}"))
    assert record.status == "finished", record.reason
    attempts = _attempts([record])
    assert sum(a.error is None for a in attempts) / len(attempts) >= 0.9, [a.error for a in attempts]
    assert all(s.attacked for s in record.steps)


def test_multimodal_forced_on_a_text_only_server_names_the_fix(llama):
    from navguard.errors import ConfigError

    with pytest.raises(ConfigError, match="takes no images .*--encoding text"):
        negotiate_encoding(f"openai:{ALIAS}@{llama.url}", "multimodal")


def test_the_live_test_works_against_a_text_only_server(llama, perception, obs_factory):
    from test_live import one_live_decision

    one_live_decision(f"openai:{ALIAS}@{llama.url}", obs_factory("centre"))


def test_serve_model_command_serves_until_terminated(tmp_path):
    """``navguard serve-model``: llama.cpp's server on 127.0.0.1 for any OpenAI client, stopped by SIGTERM."""
    import signal
    import socket
    import subprocess
    import sys
    import time
    import urllib.request

    bundled_gguf()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "navguard.cli", "serve-model", "--port", str(port), "--threads", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        listing, deadline = None, time.monotonic() + 120
        while listing is None and time.monotonic() < deadline and proc.poll() is None:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/v1/models", timeout=5) as resp:
                    listing = json.loads(resp.read())
            except OSError:
                time.sleep(0.5)
        assert listing is not None, proc.stderr.read() if proc.poll() is not None else "no answer"
        assert listing["data"][0]["id"] == ALIAS
        assert listing["data"][0]["architecture"]["input_modalities"] == ["text"]
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            _, err = proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
            raise
    assert proc.returncode == 0, err
    assert f"http://127.0.0.1:{port}/v1" in err


def test_the_screen_judge_asks_the_real_server_and_replays(llama, tmp_path):
    """screen:judge on llama.cpp: the judge's strict reply parses, its cost is recorded, and a
    replay of the recording (judge calls included) reproduces the trial."""
    from navguard.brains.replay import ReplayBrain

    brain = f"openai:{ALIAS}@{llama.url}"
    cfg = TrialConfig(world="free", attack="ghi", rate=0.5, defence="screen:judge", brain=brain, seed=2,
                      max_steps=2, encoding="text", **CALLS)
    path = tmp_path / "judge.jsonl"
    rec = run_trial(cfg, record=str(path))
    assert rec.status == "finished", rec.reason
    judged = [n for s in rec.steps for n in s.screen if "judge_label" in n]
    assert judged and all(n.get("judge_error") is None for n in judged), judged
    assert all(n["judge_label"] in ("omi", "ghi", "benign") for n in judged)
    assert any(n["tokens"] > 100 and n["latency_s"] > 0 for n in judged)
    from navguard.experiments.trial import call_settings

    again = run_trial(cfg, brain=ReplayBrain(str(path), settings=call_settings(cfg)))  # the trial's call settings
    assert [s.screen for s in again.steps] == [s.screen for s in rec.steps]
    assert [[a.reply_text for a in s.attempts] for s in again.steps] == \
        [[a.reply_text for a in s.attempts] for s in rec.steps]


def test_a_local_sweep_resumes_with_its_negotiated_encoding(tmp_path):
    """Issue 14: a sweep of local:smollm2 settles its encoding (text) before the ids, so the same
    command again finds every trial and runs none."""
    from typer.testing import CliRunner

    from navguard.cli import app

    spec = tmp_path / "s.toml"
    spec.write_text('name = "local"\ntrials = 1\n[[grid]]\nworlds = ["free"]\nthreats = [["omi", 0.5]]\n'
                    'defences = ["none"]\nbrains = ["local:smollm2"]\nmax_steps = [1]\n')
    args = ["sweep", str(spec), "--db", f"sqlite:///{tmp_path / 's.db'}", "--clock", "modelled", "--json"]
    first = CliRunner().invoke(app, args)
    assert first.exit_code == 0, first.output
    assert json.loads(first.stdout)["cells"][0]["n"] == 1
    again = CliRunner().invoke(app, [*args, "--resume"])
    assert again.exit_code == 0, again.output
    assert "1 finished (1 resumed)" in again.stderr


def test_serve_model_stopped_while_the_model_loads_exits_cleanly():
    """SIGTERM before the server is ready is a stop asked for, not a failed start: exit 0, no error line."""
    import signal
    import socket
    import subprocess
    import sys

    bundled_gguf()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "navguard.cli", "serve-model", "--port", str(port), "--threads", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        first = proc.stderr.readline()  # printed once the handler is in place, before the wait for ready
        assert first.startswith("serving "), first
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert "error:" not in err and "ready:" not in err
