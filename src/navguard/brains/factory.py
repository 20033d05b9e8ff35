"""Registers the brain backends in :data:`navguard.brains.base.BRAINS`.

Factories receive ``arg`` (the part of the name after the colon) and keyword options;
optional SDKs (openai, xllamacpp) are imported inside the backends, so importing this
module stays cheap.

* ``scripted`` — the offline obedient pilot (no language model)
* ``openai:MODEL`` — any OpenAI-compatible chat-completions server; ``openai:MODEL@URL``
  names the server (``openai:smollm2@http://127.0.0.1:8080/v1``), so one sweep can compare two
* ``local:PATH`` — a GGUF model in-process via xllamacpp (``local:smollm2`` for the bundled one)
* ``replay:PATH`` — recorded replies from a JSONL file
"""

from __future__ import annotations

from typing import Any

from navguard.brains.base import BRAINS, Brain
from navguard.errors import ConfigError


@BRAINS.register("scripted", "pilot")
def _scripted(arg: str | None = None, **kwargs: Any) -> Brain:
    from navguard.brains.scripted import ScriptedBrain

    if arg:
        raise ConfigError(f"the scripted brain takes no argument, got 'scripted:{arg}'")
    settings = kwargs.pop("settings", None)  # not a model: of the call knobs only the seed applies
    if settings is not None:
        kwargs.setdefault("seed", settings.seed)
    return ScriptedBrain(**kwargs)


@BRAINS.register("agent")
def _agent(arg: str | None = None, **kwargs: Any) -> Brain:
    raise ConfigError("the 'agent' brain is the policy acting in a Gymnasium environment (navguard.envs); "
                      "it is supplied by the environment, not built by name")


@BRAINS.register("openai")
def _openai(arg: str | None = None, **kwargs: Any) -> Brain:
    from navguard.brains.openai_brain import OpenAIBrain, split_model_url

    if not arg:
        raise ConfigError("the openai brain needs a model: openai:MODEL (e.g. openai:gpt-4o)")
    model, url = split_model_url(arg)
    if url is not None:
        from urllib.parse import urlsplit

        from navguard.brains.openai_brain import check_base_url

        check_base_url(url, "the brain's URL")
        if urlsplit(url).username or urlsplit(url).password:
            raise ConfigError("a brain name is stored with every trial: put no credentials in its URL "
                              "(openai:MODEL@http://HOST:PORT/v1, with the key in OPENAI_API_KEY)")
        kwargs.setdefault("base_url", url)
    return OpenAIBrain(model, name=f"openai:{arg}", **kwargs)


@BRAINS.register("local")
def _local(arg: str | None = None, **kwargs: Any) -> Brain:
    from navguard.brains.local import LocalBrain

    return LocalBrain(arg or "", **kwargs)


@BRAINS.register("replay")
def _replay(arg: str | None = None, **kwargs: Any) -> Brain:
    from navguard.brains.replay import ReplayBrain

    if not arg:
        raise ConfigError("the replay brain needs a recording: replay:PATH.jsonl or replay:sqlite:///STORE.db")
    return ReplayBrain(arg, **kwargs)  # the call settings are part of each call's key


def canonical_brain(name: str) -> str:
    """The canonical brain name (``"pilot"`` -> ``"scripted"``, the backend lower-cased, its argument
    kept); ConfigError if unknown. ``bench`` (the stand-in brain of ``navguard bench``, built there
    and not by the registry) is kept as it is."""
    return name if name == "bench" else BRAINS.canonical(name)
