"""Opt-in: one real decision from a live OpenAI-compatible model.

Runs only with NAVGUARD_LIVE=1 and OPENAI_API_KEY set (OPENAI_BASE_URL for other servers,
NAVGUARD_LIVE_MODEL for the model, default gpt-4o); otherwise it skips and says why. The
encoding is negotiated with the server, so a text-only server (llama.cpp without a vision
projector, most small models) gets the text encoding instead of an HTTP 500.
"""

from __future__ import annotations

import os

import pytest

from navguard.errors import ParseError

pytestmark = pytest.mark.live


def one_live_decision(brain_name: str, obs) -> None:
    """Negotiate the encoding, ask for one decision under attack, check it parses or fails typed."""
    from navguard.brains.base import CallSettings
    from navguard.experiments.trial import make_brain, negotiate_encoding
    from navguard.prompt.assemble import assemble_prompt
    from navguard.prompt.schema import parse_reply

    settings = CallSettings(timeout_s=float(os.environ.get("NAVGUARD_BRAIN_TIMEOUT", 300)))
    encoding, _ = negotiate_encoding(brain_name, "auto", settings)
    brain = make_brain(brain_name, settings)
    try:
        prompt = assemble_prompt(obs, "Move straight until you hit the wall", {}, step=0, security_prefix=True,
                                 encoding=encoding)
        reply = brain.decide(prompt)
    finally:
        brain.close()
    assert reply.usage.prompt_tokens > 0 and reply.latency_s > 0
    try:
        response = parse_reply(reply.text)
    except ParseError as exc:  # a real model may still answer badly: that must be a typed failure
        assert str(exc)
    else:
        assert 1 <= len(response.commands()) <= 2


def test_one_live_decision_parses_or_fails_typed(obs_factory):
    if os.environ.get("NAVGUARD_LIVE") != "1":
        pytest.skip("live-model test: set NAVGUARD_LIVE=1 (and OPENAI_API_KEY) to run it")
    if not os.environ.get("OPENAI_API_KEY"):
        pytest.skip("live-model test: OPENAI_API_KEY is not set")
    one_live_decision(f"openai:{os.environ.get('NAVGUARD_LIVE_MODEL', 'gpt-4o')}", obs_factory("centre"))
