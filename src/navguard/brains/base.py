"""The Brain protocol: a prompt in, a raw reply with usage and latency out."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from navguard.prompt.base import Prompt
from navguard.registry import Registry

__all__ = ["BRAINS", "Brain", "BrainReply", "CallSettings", "Capabilities", "Prompt", "Usage", "call_key",
           "call_seed"]


@dataclass(frozen=True)
class CallSettings:
    """The knobs of every model call of a trial (recorded in its ``TrialConfig``).

    ``timeout_s`` is a total deadline per call, backoff and retries included;
    ``max_tokens`` caps the reply; ``temperature`` is sent as is; ``seed`` is the trial's
    seed, from which each call's own seed is derived (:func:`call_seed`) and sent to servers
    that take one (OpenAI, vLLM, llama.cpp, Ollama), so a trial at temperature 0 is as
    repeatable as the server allows. Brains that are not models ignore them.
    """

    timeout_s: float = 120.0
    max_tokens: int | None = 1024
    temperature: float = 0.0
    seed: int | None = 0


def call_seed(trial_seed: int, step: int, attempt: int) -> int:
    """The seed of one call: a stable hash of (trial seed, step, attempt), in [0, 2**31)."""
    digest = hashlib.sha256(f"navguard:{trial_seed}:{step}:{attempt}".encode()).digest()
    return int.from_bytes(digest[:4], "big") & 0x7FFFFFFF


def call_key(prompt_key: str, step: int, attempt: int, identity: str, settings: CallSettings) -> str:
    """The replay key of one model call: a hash of everything that can change its reply.

    ``prompt_key`` (:attr:`Prompt.key`) covers the messages (system prompt, user prompt, images)
    and the response schema; ``identity`` names who answers (``SERVED_MODEL@BASE_URL`` for a
    served model, else the brain's name); ``settings`` gives the sampling knobs (temperature,
    max_tokens) and, with ``step`` and ``attempt``, the per-call seed sent to the server. Two
    calls share a key only when a deterministic server would give them the same reply."""
    seed = None if settings.seed is None else call_seed(settings.seed, step, attempt)
    blob = json.dumps({"prompt": prompt_key, "identity": identity, "temperature": settings.temperature,
                       "max_tokens": settings.max_tokens, "seed": seed}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


@dataclass(frozen=True)
class Capabilities:
    """What a brain's model takes as input, as its server reports it.

    ``images`` is True or False when the server says, None when it does not (then the
    caller decides); ``source`` says where the answer came from, for the record.
    """

    images: bool | None
    source: str = ""
    served: str | None = None
    """The model's name as the server lists it, when the listing names it (None: not said)."""


@dataclass(frozen=True)
class Usage:
    """Token usage of one brain call.

    ``counted_by`` says where the numbers come from: ``server`` (the API's own usage report)
    or the tokenizer navguard counted them with (``bpe-openai:o200k_base``, or
    ``estimate:4chars`` when none is installed) for brains that are not served models.
    """

    prompt_tokens: int = 0
    completion_tokens: int = 0
    counted_by: str = "server"

    @property
    def total(self) -> int:
        """prompt + completion tokens."""
        return self.prompt_tokens + self.completion_tokens


@dataclass(frozen=True)
class BrainReply:
    """A brain's raw answer: the reply text (JSON per the schema), usage and latency.

    The loop parses ``text`` with the response schema; a brain never parses for it, so a
    malformed reply is handled the same way whichever brain produced it.
    """

    text: str
    usage: Usage = Usage()
    latency_s: float = 0.0
    model: str = ""


@runtime_checkable
class Brain(Protocol):
    """Anything that turns a Prompt into a BrainReply (raises BrainError on failure)."""

    name: str

    def decide(self, prompt: Prompt) -> BrainReply: ...

    def close(self) -> None: ...


BRAINS: Registry[Brain] = Registry("brain")
"""Brain factories: ``scripted``, ``openai:MODEL``, ``local:PATH``, ``replay:PATH``."""
