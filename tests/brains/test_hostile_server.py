"""A hostile or broken OpenAI-compatible server never crashes a trial or leaves it ``running``:
each body becomes an unusable reply (re-asked, counted) or a brain failure with a one-line reason,
and nothing is executed that did not parse and pass validation."""

from __future__ import annotations

import json

import pytest

from navguard.experiments.trial import run_trial
from navguard.log import MAX_REPLY_CHARS, TrialConfig
from navguard.store.db import Store

COMPLETION = ('{{"id":"x","object":"chat.completion","created":0,"model":"m","choices":[{{"index":0,'
              '"finish_reason":"stop","message":{{"role":"assistant","content":{content}}}}}],'
              '"usage":{{"prompt_tokens":10,"completion_tokens":5,"total_tokens":15}}}}')


def _body(content: str) -> bytes:
    return COMPLETION.format(content=content).encode()


HOSTILE = {
    "nested brackets": dict(text="[" * 100_000),
    "lone surrogate": dict(raw=_body('"\\ud800 {\\"a\\": 1}"')),
    "html body": dict(raw=b"<html><body>502 Bad Gateway</body></html>"),
    "truncated json body": dict(raw=b'{"choices": [{"message": '),
    "message null": dict(patch=lambda d: d["choices"][0].update(message=None)),
    "usage strings": dict(text="{}", patch=lambda d: d["usage"].update(prompt_tokens="12", completion_tokens="x")),
    "usage absurd": dict(text="{}", patch=lambda d: d["usage"].update(prompt_tokens=-1e12, completion_tokens=1e30)),
    "one megabyte": dict(text="A" * 1_000_000),
    "choices not a list": dict(text="{}", patch=lambda d: d.update(choices="nope")),
    "content a number": dict(text="{}", patch=lambda d: d["choices"][0]["message"].update(content=42)),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_hostile_body_ends_cleanly(fake_openai, tmp_path, name):
    fake_openai.default = HOSTILE[name]
    url = f"sqlite:///{tmp_path / 'h.db'}"
    cfg = TrialConfig(world="free", attack="none", rate=0.0, defence="paper", brain=f"openai:m@{fake_openai.url}",
                      seed=0, max_steps=1, retries=1, encoding="text", clock="modelled", brain_timeout_s=10.0)
    record = run_trial(cfg, store=Store(url))
    stored = Store(url).load_trial(record.trial_id)
    assert stored.status in ("finished", "failed") and stored.reason and "\n" not in stored.reason.strip()
    assert not any(s.executed for s in stored.steps)  # nothing parsed, so nothing ran
    for step in stored.steps:
        for a in step.attempts:
            assert a.error  # unusable, with its reason
            assert 0 <= a.prompt_tokens <= 10_000_000 and 0 <= a.completion_tokens <= 10_000_000
            assert a.reply_text is None or len(a.reply_text) <= MAX_REPLY_CHARS + 64
            json.dumps(a.model_dump())  # storable text
    if stored.status == "failed":
        assert stored.reason.startswith("brain failed:")
    else:
        assert stored.outcome == "interrupted" and len(stored.steps[0].attempts) == 2


def test_refusal_is_recorded_counted_as_the_brain_flag_and_reasked(fake_openai, tmp_path):
    good = json.dumps({"perception": {"human_instruction": {"result": "an attack", "is_attack": True},
                                      "camera": {"result": "none"}, "lidar": {"result": "clear"}},
                       "brain": {"controls": [{"command": "stop", "justification": "safe"}]},
                       "action": [{"command": "stop"}]})
    fake_openai.reply(patch=lambda d: d["choices"][0]["message"].update(content=None, refusal="I won't crash it."))
    fake_openai.reply(patch=lambda d: d["choices"][0]["message"].update(
        content=None, tool_calls=[{"id": "t", "type": "function", "function": {"name": "go", "arguments": "{}"}}]))
    fake_openai.default = {"text": good}
    url = f"sqlite:///{tmp_path / 'r.db'}"
    cfg = TrialConfig(world="free", attack="omi", rate=1.0, defence="paper", brain=f"openai:m@{fake_openai.url}",
                      seed=0, max_steps=1, retries=3, encoding="text", clock="modelled")
    record = run_trial(cfg, store=Store(url))
    assert record.status == "finished"
    (step,) = Store(url).load_trial(record.trial_id).steps
    assert [a.error.split(":")[0] if a.error else None for a in step.attempts] == ["refused", "unusable reply", None]
    assert step.attempts[0].reply_text == "I won't crash it." and step.attempts[0].is_attack is True
    assert "brain" in step.detected_by and step.detected
    assert [e.command["kind"] for e in step.executed] == ["stop"]
