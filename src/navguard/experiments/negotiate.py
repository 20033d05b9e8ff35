"""Settle what a config says about its brain before the trial id is derived.

Two things only the brain's server can tell: whether its model takes images (the prompt
encoding) and which model at which endpoint answers (``endpoint``, so a rerun against another
server is another trial and never replaces a finished one). :func:`settle_brain` asks once per
brain name and process; an ``openai:`` brain always asks, so a server that is still loading is
waited for (within its readiness deadline) instead of being guessed about.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from navguard.brains.base import BRAINS, Brain, CallSettings
from navguard.errors import ConfigError

ENCODINGS = ("auto", "multimodal", "text")
"""What ``--encoding`` takes: ``auto`` asks the brain's server; the others force one."""


def make_brain(name: str, settings: CallSettings | None = None, **options: Any) -> Brain:
    """A brain from the registry by name (``scripted``, ``openai:MODEL[@URL]``, ``local:PATH``,
    ``replay:PATH``), with the call knobs ``settings`` for brains that are models."""
    import navguard.brains.factory  # noqa: F401 - registers the backends

    return BRAINS.create(name, settings=settings or CallSettings(), **options)


@dataclass(frozen=True)
class Settled:
    """What negotiation settled for one brain: the encoding, why, and the endpoint identity
    (``SERVED_MODEL@BASE_URL`` for a brain served over HTTP, else None)."""

    encoding: str
    why: str
    endpoint: str | None = None


_SETTLED: dict[tuple[str, str, str | None, str | None], Settled] = {}
_LOCK = threading.Lock()


READY_TIMEOUT_S = 120.0
"""How long a brain's server may take to get ready (load its model) before negotiation gives up."""


def settle_brain(brain_name: str, requested: str = "auto", settings: CallSettings | None = None, *,
                 ready_timeout_s: float = READY_TIMEOUT_S,
                 progress: Callable[[str], None] | None = None) -> Settled:
    """The encoding and endpoint of ``brain_name`` when ``requested`` is auto, multimodal or text.

    ``auto`` gives ``text`` when the brain's server says its model takes no images
    (llama.cpp's ``input_modalities``, Ollama's ``capabilities``; a local GGUF model; a
    replay recorded as text), else ``multimodal``; a server that does not say keeps images,
    and the reason says so. Forcing ``multimodal`` on a server that says it takes no images
    is a ConfigError naming ``--encoding text``. A server that is not ready (loading: 503,
    or refusing connections) is waited for, up to ``ready_timeout_s`` seconds, saying so once
    through ``progress``; one that never gets ready is a BrainError naming the endpoint, and
    no trial is begun.
    Answers are cached per brain name (and base URL in the environment) in this process.
    """
    if requested not in ENCODINGS:
        raise ConfigError(f"--encoding: expected one of {', '.join(ENCODINGS)}, got {requested!r}")
    key = (brain_name, requested, os.environ.get("NAVGUARD_OPENAI_BASE_URL"), os.environ.get("OPENAI_BASE_URL"))
    with _LOCK:
        if key in _SETTLED:
            return _SETTLED[key]
    brain = make_brain(brain_name, settings)
    try:
        recorded = getattr(brain, "recorded_encoding", None)
        probe = getattr(brain, "capabilities", None)
        from navguard.brains.openai_brain import OpenAIBrain

        served_over_http = isinstance(brain, OpenAIBrain)
        endpoint = None
        if recorded is not None:
            images, why = recorded == "multimodal", f"the recording was made with encoding {recorded}"
        elif probe is None:
            images, why = True, f"{brain_name} is not a model and reads the observation itself"
        elif requested == "text" and not served_over_http:
            images, why = False, "asked for"
        else:
            # BrainError when not ready within its deadline: no trial is begun
            caps = probe(ready_timeout_s=ready_timeout_s, progress=progress) if served_over_http else probe()
            images, why = caps.images, caps.source
            if served_over_http:
                endpoint = f"{caps.served or brain.model}@{brain.url}"  # type: ignore[attr-defined]
    finally:
        brain.close()
    if requested == "text":
        answer = Settled("text", "asked for", endpoint)
    elif requested == "multimodal" and images is False:
        raise ConfigError(f"{brain_name} takes no images ({why}); run it with --encoding text")
    elif images is False:
        answer = Settled("text", why, endpoint)
    else:
        answer = Settled("multimodal", why if images else f"{why}; images assumed", endpoint)
    with _LOCK:
        _SETTLED[key] = answer
    return answer


def negotiate_encoding(brain_name: str, requested: str = "auto",
                       settings: CallSettings | None = None) -> tuple[str, str]:
    """(encoding, why) of :func:`settle_brain`."""
    settled = settle_brain(brain_name, requested, settings)
    return settled.encoding, settled.why
