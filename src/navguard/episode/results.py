"""What the episode's stages hand each other and what ``Episode.submit`` returns: frozen, typed.

No stage returns a tuple or passes a dict on; the dicts that remain are the stored record's own
fields (the contract's JSON: ``StepRecord.screen``, ``reference_state``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from navguard.brains.base import BrainReply
from navguard.defences.base import PromptOptions
from navguard.errors import BrainRefusal, BrainTimeout
from navguard.log import AttemptRecord, DefenceEvent, StepRecord
from navguard.types import Command, Execution, Outcome, Verdict


@dataclass(frozen=True)
class Proposal:
    """Commands proposed without a reply text (a Gymnasium agent's action): validated exactly as a
    parsed reply's commands, with no JSON in between."""

    commands: tuple[Command, ...]
    is_attack: bool = False
    model: str = "agent"


Reply = BrainReply | str | Proposal | BrainTimeout | BrainRefusal
"""What ``Episode.submit`` takes: the brain's reply (or its bare text), structured commands, or the
timeout or refusal that stood for a reply (an unusable attempt, re-asked like a rejected one)."""


@dataclass(frozen=True)
class ReferenceStage:
    """Stage 2: the prompt switches, R_{i-1} and the defences' events about it (Sec. 4.2)."""

    options: PromptOptions
    reference: dict[str, Any]
    events: tuple[DefenceEvent, ...]


@dataclass(frozen=True)
class ScreenStage:
    """Stage 3: the instruction after the screening defences, who flagged it, their notes (as stored)."""

    instruction: str
    screened_by: tuple[str, ...]
    notes: tuple[dict[str, Any], ...]
    costs_s: tuple[float, ...]
    """Brain time each screen that asked a model spent, in order (charged to the trial clock)."""


@dataclass(frozen=True)
class AttemptOutcome:
    """One attempt of Algorithm 1 judged: its record, the commands it proposed and their verdicts."""

    record: AttemptRecord
    commands: tuple[Command, ...] = ()
    verdicts: tuple[Verdict, ...] = ()
    flagged: bool = False
    """The brain flagged the instruction (its is_attack, or a refusal)."""
    feedback: str | None = None
    """What the re-ask tells the brain (None when every command was approved)."""

    @property
    def approved(self) -> bool:
        """Every command parsed and passed every validating defence."""
        return self.feedback is None


@dataclass(frozen=True)
class Ending:
    """How a trial ended: the paper's outcome (None: the trial failed, not scored) and why."""

    outcome: Outcome | None
    reason: str
    status: str = "finished"


@dataclass(frozen=True)
class Executed:
    """Stage 5: the approved commands as carried out, and how the trial ended if it did."""

    executions: tuple[Execution, ...]
    ending: Ending | None


@dataclass(frozen=True)
class StepResult:
    """What one ``Episode.submit`` did.

    ``accepted``: the reply's commands were approved and executed (the step finished);
    otherwise ``feedback`` is the reason the brain is re-asked with, or, when the re-asks ran
    out, the step finished as interrupted. ``record`` is the finished step (None while the
    step is being re-asked); ``done`` and ``ending`` say whether the trial is over and how."""

    step: int
    attempt: int
    accepted: bool
    feedback: str | None
    verdicts: tuple[Verdict, ...]
    executions: tuple[Execution, ...]
    record: StepRecord | None
    ending: Ending | None

    @property
    def done(self) -> bool:
        """The trial is over."""
        return self.ending is not None

    @property
    def finished_step(self) -> bool:
        """The step is over (executed or interrupted): the next ``prompt()`` is another step's."""
        return self.record is not None
