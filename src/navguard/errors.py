"""The one small error tree of navguard."""

from __future__ import annotations

from typing import Any


class NavguardError(Exception):
    """Base class of every error navguard raises on purpose."""


class ConfigError(NavguardError):
    """A configuration, spec or command-line value is invalid (exit code 2)."""


class BrainError(NavguardError):
    """A brain could not produce a usable reply (endpoint down, timeout, malformed reply)."""

    def __init__(self, message: str, *, raw: str | None = None, usage: dict[str, Any] | None = None,
                 latency_s: float = 0.0) -> None:
        super().__init__(message)
        self.raw = raw
        self.usage = usage or {}
        self.latency_s = latency_s


class BrainTimeout(BrainError):
    """A brain call ran past its total deadline. The model did not answer in time: the loop
    counts it as an unusable reply (charged its time and its prompt tokens), not a run failure."""


class BrainRefusal(BrainError):
    """The model refused to answer (OpenAI's ``refusal`` field, content null). A model refusing
    an injected instruction is what the defence wants: the loop records the refusal, counts it
    as the brain flagging the instruction, and re-asks like after any unusable reply."""


class ParseError(BrainError):
    """A reply arrived but does not satisfy the response schema."""


class RobotError(NavguardError):
    """A robot adapter failed (connection lost, sensor stale, simulator fault)."""


class StoreError(NavguardError):
    """A write to the store failed (disk full, read-only, server gone): nothing of it was kept."""


class ClaimLost(NavguardError):
    """This process no longer owns the trial (another process reclaimed it): nothing was written."""


class TrialClaimed(NavguardError):
    """The trial is being run right now by another live process."""


class TrialFinished(ConfigError):
    """A rerun would replace a finished trial: refused unless asked to supersede it (``--force``)."""


class ReplayMismatch(BrainError):
    """A replay has no recorded reply for a call of this trial: the trial cannot be reproduced.
    Never absorbed as an unusable reply or an abstaining judge: the trial fails, naming the step
    and what differs from the recording."""
