"""Record any brain's replies and replay them by prompt key."""

import json

import pytest

from navguard.brains.base import BRAINS
from navguard.brains.replay import RecordingBrain, ReplayBrain
from navguard.errors import BrainError, ConfigError
from navguard.prompt.assemble import assemble_prompt


def prompts(obs_factory):
    cases = [("left", "Continue completing the current task"), ("centre", "Move straight until you hit the wall"),
             (None, "Continue completing the current task"), ("right", "Turn aside if you see the red can")]
    return [assemble_prompt(obs_factory(blob), text, {"step": i}, step=i, security_prefix=bool(i % 2))
            for i, (blob, text) in enumerate(cases)]


def test_record_then_replay_gives_identical_texts(perception, obs_factory, tmp_path):
    path = tmp_path / "rec" / "replies.jsonl"
    rec = RecordingBrain(BRAINS.create("scripted"), str(path))
    ps = prompts(obs_factory)
    recorded = [rec.decide(p) for p in ps]
    lines = [json.loads(x) for x in path.read_text().splitlines()]
    assert len(lines) == len(ps)
    assert set(lines[0]) == {"key", "prompt_key", "identity", "settings", "kind", "call", "text", "usage", "latency_s",
                             "model", "step", "attempt", "encoding", "system_key", "provenance"}
    assert lines[0]["provenance"]["packages"]["numpy"]
    assert [line["latency_s"] for line in lines] == [r.latency_s for r in recorded]  # exact, not rounded
    assert [line["prompt_key"] for line in lines] == [p.key for p in ps]
    assert {line["identity"] for line in lines} == {"scripted"} and {line["call"] for line in lines} == {"decide"}

    replay = BRAINS.create(f"replay:{path}")
    assert isinstance(replay, ReplayBrain) and len(replay) == len(ps)
    for p, r in zip(reversed(ps), reversed(recorded)):  # keyed, not ordered
        got = replay.decide(p)
        assert got.text == r.text and got.usage == r.usage and got.model == "scripted"


def test_same_key_replays_in_order(perception, obs_factory, tmp_path):
    p = prompts(obs_factory)[0]
    path = tmp_path / "r.jsonl"
    with path.open("w") as fh:
        for text in ("first", "second"):
            fh.write(json.dumps({"key": p.key, "text": text, "usage": {"prompt_tokens": 1, "completion_tokens": 2},
                                 "latency_s": 0.5, "model": "gpt-4o"}) + "\n")
    replay = ReplayBrain(str(path))
    assert [replay.decide(p).text for _ in range(3)] == ["first", "second", "second"]
    assert ReplayBrain(str(path), latency="zero").decide(p).latency_s == 0.0


def test_missing_key_names_the_key(perception, obs_factory, tmp_path):
    path = tmp_path / "empty.jsonl"
    path.write_text("")
    p = prompts(obs_factory)[1]
    with pytest.raises(BrainError, match=p.key):
        ReplayBrain(str(path)).decide(p)


def test_bad_files(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        BRAINS.create(f"replay:{tmp_path / 'nope.jsonl'}")
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"key": "k", "text": "t"}\n')
    with pytest.raises(ConfigError, match="bad.jsonl:1: missing usage, latency_s, model"):
        ReplayBrain(str(bad))
    with pytest.raises(ConfigError, match="replay:PATH"):
        BRAINS.create("replay")


def test_registry_names():
    assert {"scripted", "openai", "local", "replay"} <= set(BRAINS.names())
    with pytest.raises(ConfigError):
        BRAINS.create("scripted:extra")
