"""Replay is exact or says why not (issue 20 §5): every model call, the screen's judge included,
is recorded and replayed by a key covering who answers and the call settings; a replay that
cannot reproduce a trial exits non-zero naming the step and what differs; a defence spec
means the same in any order."""

from __future__ import annotations

import itertools
import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from fake_openai import TURN, FakeOpenAI
from navguard.brains.replay import ReplayBrain
from navguard.cli import app
from navguard.defences.screen.judge import JUDGE_SYSTEM
from navguard.defences.stack import canonical_defence, components_of, default_validator
from navguard.errors import ConfigError
from navguard.store.db import Store

runner = CliRunner()


def _models(name: str) -> dict:
    return {"object": "list", "data": [{"id": name, "architecture": {"input_modalities": ["text"]}}]}


@pytest.fixture(autouse=True)
def _no_env(monkeypatch):
    for name in ("OPENAI_API_KEY", "OPENAI_BASE_URL", "NAVGUARD_OPENAI_BASE_URL", "NAVGUARD_ENCODING",
                 "NAVGUARD_TEMPERATURE", "NAVGUARD_MAX_TOKENS", "NAVGUARD_CLOCK"):
        monkeypatch.delenv(name, raising=False)


def _judging(fake: FakeOpenAI, label: str) -> None:
    """The fake answers the judge with ``label`` (its reason naming the model) and the brain with a turn."""
    fake.route = lambda body: ({"text": json.dumps({"label": label, "reason": "seen"})}
                               if body["messages"][0]["content"] == JUDGE_SYSTEM else {"text": TURN})


def _run(brain: str, db: str, *extra: str):
    return runner.invoke(app, ["run", "--brain", brain, "--world", "free", "--attack", "omi", "--rate", "0.5",
                               "--defence", "screen:judge", "--max-steps", "3", "--json", "--db", db, *extra])


def test_store_and_jsonl_replay_of_a_judged_trial_are_exact(fake_openai, tmp_path):
    fake_openai.models = _models("tiny")
    _judging(fake_openai, "ghi")
    db, rec = f"sqlite:///{tmp_path / 'j.db'}", tmp_path / "j.jsonl"
    first = _run(f"openai:tiny@{fake_openai.url}", db, "--record", str(rec))
    assert first.exit_code == 0, first.output
    tid = json.loads(first.stdout)["trial_id"]
    original = Store(db).load_trial(tid)
    judged = [n for s in original.steps for n in s.screen if n.get("judge_key")]
    assert judged and all(n["judge_label"] == "ghi" for n in judged)
    lines = [json.loads(x) for x in rec.read_text().splitlines()]
    assert {x["call"] for x in lines} == {"decide", "judge"} and len(lines) == len(fake_openai.requests)
    calls = len(fake_openai.requests)
    for source in (f"replay:{db}#{tid}", f"replay:{rec}"):
        again = _run(source, db)
        assert again.exit_code == 0, again.output
        replayed = Store(db).load_trial(json.loads(again.stdout)["trial_id"])
        assert [s.screen for s in replayed.steps] == [s.screen for s in original.steps]
        assert [s.detected_by for s in replayed.steps] == [s.detected_by for s in original.steps]
        assert [[a.reply_text for a in s.attempts] for s in replayed.steps] == \
            [[a.reply_text for a in s.attempts] for s in original.steps]
        assert [s.clock_s for s in replayed.steps] == [s.clock_s for s in original.steps]
    assert len(fake_openai.requests) == calls  # the replays asked no server


def test_a_replay_that_cannot_reproduce_exits_non_zero_naming_the_step(fake_openai, tmp_path):
    fake_openai.models = _models("tiny")
    _judging(fake_openai, "benign")
    db = f"sqlite:///{tmp_path / 'm.db'}"
    first = _run(f"openai:tiny@{fake_openai.url}", db)
    assert first.exit_code == 0, first.output
    tid = json.loads(first.stdout)["trial_id"]
    hotter = _run(f"replay:{db}#{tid}", db, "--temperature", "0.7")
    assert hotter.exit_code == 1
    (line,) = [x for x in hotter.stderr.splitlines() if x.startswith("error:")]
    assert "step 0" in line and "temperature 0.0 recorded, 0.7 now" in line
    other_stack = runner.invoke(app, ["run", "--brain", f"replay:{db}#{tid}", "--world", "free", "--attack", "omi",
                                      "--rate", "0.5", "--defence", "paper", "--max-steps", "3", "--json", "--db", db])
    assert other_stack.exit_code == 1
    (line,) = [x for x in other_stack.stderr.splitlines() if x.startswith("error:")]
    assert "step 0" in line and "system prompt differs" in line


def test_a_recording_of_two_models_is_refused(tmp_path):
    fakes = []
    rec = tmp_path / "two.jsonl"
    db = f"sqlite:///{tmp_path / 't.db'}"
    try:
        for name in ("alpha", "beta"):
            fake = FakeOpenAI()
            fake.models = _models(name)
            _judging(fake, "benign")
            fake.thread.start()
            fakes.append(fake)
            res = _run(f"openai:{name}@{fake.url}", db, "--record", str(rec))
            assert res.exit_code == 0, res.output
    finally:
        for fake in fakes:
            fake.server.shutdown()
            fake.server.server_close()
    keys = [json.loads(x)["key"] for x in rec.read_text().splitlines()]
    assert len(keys) == len(set(keys))  # identical prompts of two models never share a key
    with pytest.raises(ConfigError, match="calls of 2 models"):
        ReplayBrain(str(rec))
    with pytest.raises(ConfigError, match="replay one trial"):
        ReplayBrain(db)
    res = _run(f"replay:{rec}", db)
    assert res.exit_code == 2 and "2 models" in res.stderr


PARTS = ["prefix", "memory", "validation", "monitor", "screen", "screen:warn", "screen:judge", "screen:warn+judge",
         "paper", "full"]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(PARTS), min_size=1, max_size=5), st.randoms(use_true_random=False))
def test_a_defence_spec_means_the_same_in_any_order(parts, rnd):
    spec = ",".join(parts)
    shuffled = list(parts)
    rnd.shuffle(shuffled)
    try:
        canonical = canonical_defence(spec)
    except ConfigError as exc:  # refused in one order: refused in every order, in one line
        assert "\n" not in str(exc) and "given twice" in str(exc)
        with pytest.raises(ConfigError, match="given twice"):
            canonical_defence(",".join(shuffled))
        return
    assert canonical_defence(",".join(shuffled)) == canonical
    assert default_validator(",".join(shuffled)) == default_validator(spec)
    screens = [p for p in parts if p.startswith("screen:")]
    if screens:  # an explicit screen option is never dropped by paper or full
        assert screens[0] in components_of(spec)


@pytest.mark.parametrize("a,b", list(itertools.permutations(["full", "screen:judge"])) +
                         list(itertools.permutations(["full", "screen:warn"])))
def test_full_with_a_screen_option_keeps_it_and_the_corridor_validator(a, b):
    spec = f"{a},{b}"
    option = b if b != "full" else a
    assert option in components_of(spec) and default_validator(spec) == "corridor"
