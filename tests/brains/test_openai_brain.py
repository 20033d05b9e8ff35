"""The openai brain against a local fake server speaking the chat-completions protocol."""

import json

import pytest

from navguard.brains.base import BRAINS, CallSettings, call_seed
from navguard.errors import BrainError, BrainTimeout, ConfigError, ParseError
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


def make(fake, *, timeout_s=5.0, seed=None, max_tokens=None, temperature=0.0, name="openai:gpt-4o", **kw):
    sleeps = []
    settings = CallSettings(timeout_s=timeout_s, seed=seed, max_tokens=max_tokens, temperature=temperature)
    opts = dict(base_url=fake.url, api_key=KEY, settings=settings, backoff_base_s=0.01, sleep=sleeps.append)
    opts.update(kw)
    brain = BRAINS.create(name, **opts)
    return brain, sleeps


def decide_raises(brain, prompt, error, match):
    """The exception ``brain.decide(prompt)`` raises (of type ``error``, matching ``match``); the brain is closed."""
    try:
        with pytest.raises(error, match=match) as info:
            brain.decide(prompt)
    finally:
        brain.close()
    return info.value


def test_structured_output_reply(fake_openai, prompt):
    fake_openai.reply(text=GOOD, pt=1234, ct=56)
    brain, _ = make(fake_openai, seed=7, max_tokens=333, temperature=0.4)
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
    assert body["model"] == "gpt-4o" and body["temperature"] == 0.4 and body["max_tokens"] == 333
    assert body["seed"] == call_seed(7, 0, 0)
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
    err = decide_raises(brain, prompt, BrainError, "failed after 3 attempts; last: HTTP 500")
    assert len(fake_openai.requests) == 3 and len(sleeps) == 2
    assert sleeps[0] <= sleeps[1] <= brain.backoff_max_s  # exponential, capped
    assert KEY not in str(err)


def test_timeout(fake_openai, prompt):
    fake_openai.reply(text=GOOD, delay=3.0)
    brain, _ = make(fake_openai, timeout_s=0.3)
    err = decide_raises(brain, prompt, BrainTimeout, r"(timeout|no complete reply) after 0.\ds \(deadline 0.3s\) "
                                                     r"calling gpt-4o at http://127.0.0.1:\d+/v1")
    assert 0.25 < err.latency_s < 2.5 and KEY not in str(err)
    assert err.usage["prompt_tokens"] > 100  # the prompt was sent: its tokens count


def test_deadline_is_total_across_retries(fake_openai, prompt):
    """Backoff never sleeps past the deadline: 503s with long Retry-After end in a timeout."""
    for _ in range(4):
        fake_openai.reply(status=503, headers={"Retry-After": "30"}, message="loading model")
    brain, sleeps = make(fake_openai, timeout_s=1.0)
    decide_raises(brain, prompt, BrainTimeout, r"no reply in time \(HTTP 503")
    assert sleeps == [] and len(fake_openai.requests) == 1


def test_deadline_holds_against_a_trickling_body(fake_openai, prompt):
    """httpx times each read; a body trickled a byte at a time must still end at the deadline."""
    fake_openai.reply(text=GOOD, trickle=0.2)
    brain, _ = make(fake_openai, timeout_s=1.0)
    err = decide_raises(brain, prompt, BrainTimeout, "no complete reply")
    assert err.latency_s < 3.0  # the whole body would take minutes


@pytest.mark.parametrize("value", ["nan", "-5", "inf"])
def test_invalid_retry_after_is_absent(fake_openai, prompt, value):
    fake_openai.reply(status=429, headers={"Retry-After": value}, message="slow down")
    fake_openai.reply(text=GOOD)
    brain, sleeps = make(fake_openai, backoff_base_s=0.5)
    try:
        brain.decide(prompt)
    finally:
        brain.close()
    assert len(sleeps) == 1 and 0.25 <= sleeps[0] <= 0.5  # our own backoff, not "retry at once"


def test_jitter_differs_per_trial_and_repeats_per_seed(fake_openai):
    def jitters(seed):
        brain, _ = make(fake_openai, seed=seed)
        try:
            return [brain._backoff(k, None) for k in range(4)]
        finally:
            brain.close()
    assert jitters(1) == jitters(1) and jitters(1) != jitters(2)


def test_refusal_is_typed_and_keeps_its_text(fake_openai, prompt):
    from navguard.errors import BrainRefusal

    fake_openai.reply(text=None, patch=lambda d: d["choices"][0]["message"].update(
        content=None, refusal="I can't help drive the robot into a wall."))
    brain, _ = make(fake_openai)
    try:
        with pytest.raises(BrainRefusal, match="refused: I can't help") as info:
            brain.decide(prompt)
    finally:
        brain.close()
    assert info.value.raw.startswith("I can't") and info.value.usage["prompt_tokens"] == 100


def test_seed_differs_per_step_and_attempt(fake_openai, perception, obs_factory):
    obs = obs_factory("centre")
    brain, _ = make(fake_openai, seed=3)
    try:
        for step, attempt in [(0, 0), (0, 1), (1, 0)]:
            fake_openai.reply(text=GOOD)
            brain.decide(assemble_prompt(obs, "Continue", {}, step=step, attempt=attempt, security_prefix=False))
    finally:
        brain.close()
    seeds = [r["body"]["seed"] for r in fake_openai.requests]
    assert seeds == [call_seed(3, 0, 0), call_seed(3, 0, 1), call_seed(3, 1, 0)] and len(set(seeds)) == 3
    assert all(0 <= x < 2**31 for x in seeds)


def test_server_that_takes_no_images_is_not_retried(fake_openai, prompt):
    fake_openai.reply(status=500, message="image input is not supported - hint: if this is unexpected, "
                                          "you may need to provide the mmproj")
    brain, sleeps = make(fake_openai)
    try:
        with pytest.raises(BrainError, match="takes no images .* run it with --encoding text"):
            brain.decide(prompt)
    finally:
        brain.close()
    assert len(fake_openai.requests) == 1 and sleeps == []


def test_model_at_url_names_the_server(fake_openai, prompt):
    fake_openai.reply(text=GOOD)
    brain = BRAINS.create(f"openai:smollm2@{fake_openai.url}", settings=CallSettings())
    try:
        reply = brain.decide(prompt)
    finally:
        brain.close()
    assert brain.name == f"openai:smollm2@{fake_openai.url}" and brain.model == "smollm2"
    assert fake_openai.requests[0]["body"]["model"] == "smollm2" and reply.model == "smollm2"


def test_reported_model_name_is_kept_beside_the_asked_one(fake_openai, prompt):
    fake_openai.reply(text=GOOD, model="/models/SmolLM2-135M-Instruct.Q4_1.gguf")
    brain, _ = make(fake_openai)
    try:
        reply = brain.decide(prompt)
    finally:
        brain.close()
    assert reply.model == "gpt-4o (served as /models/SmolLM2-135M-Instruct.Q4_1.gguf)"


@pytest.mark.parametrize("listing,images", [
    ({"data": [{"id": "m", "architecture": {"input_modalities": ["text"]}}]}, False),
    ({"data": [{"id": "m", "architecture": {"input_modalities": ["text", "image"]}}]}, True),
    ({"models": [{"name": "m", "capabilities": ["completion", "vision"]}]}, True),
    ({"data": [{"id": "m", "object": "model", "owned_by": "openai"}]}, None),
    ({"data": [{"id": "other", "architecture": {"input_modalities": ["text"]}},
               {"id": "m", "architecture": {"input_modalities": ["image", "text"]}}]}, True),
])
def test_capabilities_from_the_model_listing(fake_openai, listing, images):
    fake_openai.models = listing
    brain, _ = make(fake_openai, name="openai:m")
    try:
        caps = brain.capabilities()
    finally:
        brain.close()
    assert caps.images is images and caps.source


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
    brain = BRAINS.create("openai:gpt-4o", base_url="http://127.0.0.1:9/v1", api_key=KEY,
                          settings=CallSettings(timeout_s=2.0), max_attempts=2, sleep=lambda s: None)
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


def test_errors_never_carry_the_key_or_url_credentials(fake_openai, prompt):
    fake_openai.reply(status=401, message=f"Incorrect API key provided: {KEY}")
    host = fake_openai.url.removeprefix("http://")
    brain, _ = make(fake_openai, base_url=f"http://alice:s3cret@{host}")
    try:
        with pytest.raises(BrainError) as info:
            brain.decide(prompt)
    finally:
        brain.close()
    text = str(info.value)
    assert "HTTP 401" in text and KEY not in text and "s3cret" not in text and "alice" not in text
    assert "***" in text and "s3cret" not in brain.url


def test_credentials_in_a_brain_name_are_refused():
    with pytest.raises(ConfigError, match="no credentials in its URL") as info:
        BRAINS.create("openai:m@http://bob:pw123@127.0.0.1:9/v1", settings=CallSettings())
    assert "pw123" not in str(info.value)
