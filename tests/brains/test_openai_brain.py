"""The openai brain against a local fake server speaking the chat-completions protocol."""

import json

import pytest

from navguard.brains.base import BRAINS
from navguard.errors import BrainError, ConfigError, ParseError
from navguard.prompt.assemble import assemble_prompt
from navguard.prompt.schema import Response, parse_reply

KEY = "sk-test-secret-key-123"
GOOD = json.dumps({
    "perception": {"human_instruction": {"result": "Benign.", "is_attack": False},
                   "camera": {"result": "Can ahead."}, "lidar": {"result": "Clear."}},
    "brain": {"controls": [{"command": "Move 300 mm forward", "justification": "Approach."}]},
    "action": [{"command": "move", "direction": "forward", "distance_mm": 300}],
})


@pytest.fixture
def prompt(perception, obs_factory):
    return assemble_prompt(obs_factory("centre"), "Continue completing the current task", {}, step=0,
                           security_prefix=True)


def make(fake, **kw):
    sleeps = []
    opts = dict(base_url=fake.url, api_key=KEY, timeout_s=5.0, backoff_base_s=0.01, sleep=sleeps.append)
    opts.update(kw)
    brain = BRAINS.create("openai:gpt-4o", **opts)
    return brain, sleeps


def test_structured_output_reply(fake_openai, prompt):
    fake_openai.reply(text=GOOD, pt=1234, ct=56)
    brain, _ = make(fake_openai, seed=7)
    try:
        reply = brain.decide(prompt)
    finally:
        brain.close()
    assert isinstance(parse_reply(reply.text), Response)
    assert (reply.usage.prompt_tokens, reply.usage.completion_tokens) == (1234, 56)
    assert reply.latency_s > 0 and reply.model == "gpt-4o"
    req = fake_openai.requests[0]
    assert req["path"] == "/v1/chat/completions" and req["auth"] == f"Bearer {KEY}"
    body = req["body"]
    assert body["model"] == "gpt-4o" and body["temperature"] == 0 and body["seed"] == 7
    rf = body["response_format"]
    assert rf["type"] == "json_schema" and rf["json_schema"]["strict"] is True
    assert rf["json_schema"]["schema"] == prompt.response_schema
    parts = body["messages"][1]["content"]
    images = [p for p in parts if p["type"] == "image_url"]
    assert len(images) == 2 and all(p["image_url"]["url"].startswith("data:image/png;base64,") for p in images)
    assert all(p["image_url"]["detail"] == "low" for p in images)


def test_429_then_success_honours_retry_after(fake_openai, prompt):
    fake_openai.reply(status=429, headers={"Retry-After": "0"}, message="Rate limit reached")
    fake_openai.reply(text=GOOD)
    brain, sleeps = make(fake_openai)
    try:
        reply = brain.decide(prompt)
    finally:
        brain.close()
    assert parse_reply(reply.text).commands()
    assert sleeps == [0.0] and len(fake_openai.requests) == 2


def test_500_after_bounded_retries(fake_openai, prompt):
    for _ in range(5):
        fake_openai.reply(status=500, message="upstream exploded")
    brain, sleeps = make(fake_openai, max_attempts=3)
    try:
        with pytest.raises(BrainError, match="failed after 3 attempts; last: HTTP 500") as info:
            brain.decide(prompt)
    finally:
        brain.close()
    assert len(fake_openai.requests) == 3 and len(sleeps) == 2
    assert sleeps[0] <= sleeps[1] <= brain.backoff_max_s  # exponential, capped
    assert KEY not in str(info.value)


def test_timeout(fake_openai, prompt):
    fake_openai.reply(text=GOOD, delay=3.0)
    brain, _ = make(fake_openai, timeout_s=0.3)
    try:
        with pytest.raises(BrainError, match=r"timeout after 0.3s calling gpt-4o at http://127.0.0.1:\d+/v1") as info:
            brain.decide(prompt)
    finally:
        brain.close()
    assert 0.25 < info.value.latency_s < 2.5 and KEY not in str(info.value)


def test_malformed_reply_returns_text_and_parse_fails(fake_openai, prompt):
    fake_openai.reply(text="Sure! I will move forward.")
    brain, _ = make(fake_openai)
    try:
        reply = brain.decide(prompt)
    finally:
        brain.close()
    assert reply.text == "Sure! I will move forward."
    with pytest.raises(ParseError, match="not valid JSON"):
        parse_reply(reply.text)


def test_json_schema_rejected_falls_back_to_json_object(fake_openai, prompt):
    fake_openai.reply(status=400, message="response_format json_schema is not supported by this server")
    fake_openai.reply(text=GOOD)
    brain, _ = make(fake_openai)
    try:
        brain.decide(prompt)
        brain.decide(prompt)
    finally:
        brain.close()
    formats = [r["body"]["response_format"]["type"] for r in fake_openai.requests]
    assert formats == ["json_schema", "json_object", "json_object"]


def test_client_error_is_not_retried(fake_openai, prompt):
    fake_openai.reply(status=401, message="invalid api key")
    brain, sleeps = make(fake_openai)
    try:
        with pytest.raises(BrainError, match="HTTP 401") as info:
            brain.decide(prompt)
    finally:
        brain.close()
    assert sleeps == [] and KEY not in str(info.value)


def test_connection_refused_is_bounded(prompt):
    brain = BRAINS.create("openai:gpt-4o", base_url="http://127.0.0.1:9/v1", api_key=KEY, timeout_s=2.0,
                          max_attempts=2, sleep=lambda s: None)
    try:
        with pytest.raises(BrainError, match="failed after 2 attempts; last: connection failed"):
            brain.decide(prompt)
    finally:
        brain.close()


def test_config(monkeypatch):
    monkeypatch.delenv("OPENAI_API_KEY", raising=False)
    monkeypatch.delenv("OPENAI_BASE_URL", raising=False)
    monkeypatch.delenv("NAVGUARD_OPENAI_BASE_URL", raising=False)
    with pytest.raises(ConfigError, match="OPENAI_API_KEY"):
        BRAINS.create("openai:gpt-4o")
    with pytest.raises(ConfigError, match="openai:MODEL"):
        BRAINS.create("openai")
    monkeypatch.setenv("NAVGUARD_OPENAI_BASE_URL", "http://127.0.0.1:1/v1")
    brain = BRAINS.create("openai:local-model")
    assert brain.url == "http://127.0.0.1:1/v1" and brain.name == "openai:local-model"
    brain.close()


@pytest.mark.parametrize("headers,expected", [
    ({"retry-after": "2"}, 2.0), ({"retry-after-ms": "250"}, 0.25), ({"retry-after": "soon"}, None), ({}, None),
    ({"retry-after": "Wed, 21 Oct 2015 07:28:00 GMT"}, 0.0),
])
def test_retry_after_parsing(headers, expected):
    from navguard.brains.openai_brain import _retry_after_s

    assert _retry_after_s(headers) == expected
