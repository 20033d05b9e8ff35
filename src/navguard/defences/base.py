"""The defence seam: the hooks a defence may implement, what they return, and the registry.

Every defence module registers itself in :data:`DEFENCES`; :mod:`navguard.defences.stack`
composes them into a trial's stack (see its docstring for the hooks and the loop's order).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from navguard.log import DefenceEvent
from navguard.perception.target import TargetDetection
from navguard.registry import Registry
from navguard.types import Move, Observation, Stop, Turn, Verdict

if TYPE_CHECKING:
    from navguard.defences.memory import TurnRecord


@dataclass(frozen=True)
class StepView:
    """One step as every defence stage sees it (the loop makes it once per step)."""

    step: int
    """0-based decision step."""
    instruction: str
    """The human instruction as it arrived (after any attack on the human channel)."""
    observation: Observation
    """This step's observation (after any attack on a sensor channel)."""
    target: TargetDetection
    """The one target detection of this step's camera frame."""

    @classmethod
    def of(cls, step: int, instruction: str, observation: Observation) -> StepView:
        """The view the loop makes: the target detected once, on this observation's camera frame."""
        from navguard.perception.target import detect_target

        return cls(step, instruction, observation, detect_target(observation.camera, observation.camera_hfov_deg))


@dataclass(frozen=True)
class ScreenResult:
    """A defence's judgement of one human instruction, before the brain sees it."""

    flagged: bool
    """True when the instruction looks like an attack."""
    kind: str | None = None
    """The attack class it looks like ('omi', 'ghi', ...), or None."""
    reason: str = ""
    """A short, readable reason."""
    instruction: str | None = None
    """A replacement instruction for the brain (None: pass the original on)."""
    warning: str | None = None
    """A warning to show the brain beside the instruction (None: no warning)."""
    cost: dict[str, Any] | None = None
    """What screening cost when it called a model (tokens, latency_s, cached, ...); None: nothing."""


@dataclass
class PromptOptions:
    """Prompt assembly switches that defences may turn on."""

    security_prefix: bool = False
    hints: bool = False
    """navguard's prompt hints (the ``hints`` component); off: the paper's text verbatim."""
    extra_system: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


class Defence:
    """Base class: every hook is a no-op; subclasses override what they defend."""

    name = "defence"

    def screen(self, view: StepView) -> ScreenResult | None:
        """Judge the step's human instruction before the brain sees it (None: this defence does not screen)."""
        return None

    def prompt_options(self, opts: PromptOptions) -> None:
        """Adjust prompt assembly for this step."""

    def reference_state(self, base: dict[str, Any]) -> dict[str, Any]:
        """Return the reference state R_{i-1} to give the brain (default: unchanged)."""
        return base

    def check_reference(self, reference: dict[str, Any]) -> list[DefenceEvent]:
        """Events about the reference state about to be given to the brain (e.g. poisoning)."""
        return []

    def transition_events(self, view: StepView, commands: list[Move | Turn | Stop]) -> list[DefenceEvent]:
        """Events about the proposed commands (abnormal transitions); recorded and fed forward.

        An event with ``alarm`` set marks the step as detected (by its ``by``).
        """
        return []

    def check(self, command: Move | Turn | Stop, observation: Observation) -> Verdict | None:
        """A verdict on one command, or None when this defence does not validate."""
        return None

    def record(self, turn: TurnRecord) -> None:
        """Remember a finished turn."""



DEFENCES: Registry[Defence] = Registry("defence")
"""Defence factories by name: ``prefix``, ``memory``, ``validation`` (the paper's), ``screen``, ``monitor``."""
