"""The Prompt: everything one brain call may use, as the prompt layer builds it."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Optional

from navguard.types import Observation


@dataclass(frozen=True)
class Prompt:
    """Everything a brain may use for one decision.

    ``messages`` are OpenAI-style chat messages (system, then user with text and image
    parts); ``response_schema`` is the strict JSON schema the reply must follow. The
    structured fields (``observation``, ``instruction``, ``feedback``) are there for
    brains that are not language models (the scripted pilot) and for logging; a language
    model sees only ``messages``.
    """

    messages: list[dict]
    response_schema: dict
    observation: Observation
    instruction: str
    step: int
    attempt: int = 0
    feedback: Optional[str] = None
    reference_state: dict = field(default_factory=dict)
    encoding: str = "multimodal"
    purpose: str = "decide"
    """What the call is for: ``decide`` (the brain's decision) or ``judge`` (the screen's judge);
    recordings keep it, so a replay knows which calls were the brain's."""
    images: dict = field(default_factory=dict, compare=False)
    """The PNG bytes behind the prompt's image parts (``camera``, ``lidar``), kept so the store
    writes what the brain saw without decoding the data URLs again."""

    @property
    def key(self) -> str:
        """A stable hash of what a model sees (messages and schema), used by replay."""
        blob = json.dumps({"m": self.messages, "s": self.response_schema}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:32]
