"""Defence stacks: each defence hooks the loop at named points; a stack is a list of them.

The loop calls every hook of every defence in the stack, in order; a defence implements
only the hooks it needs. So an ablation is a different stack, not a flag in the loop:

- ``screen(step, instruction, observation)`` — inspect the human instruction before the brain sees it
- ``prompt_options(opts)``   — change how the prompt is assembled (the security prefix)
- ``reference_state(base)``  — replace R_{i-1} (state management)
- ``check_reference(ref)``   — events about the reference state the brain will get (poisoning)
- ``transition_events(commands, obs)`` — flag abnormal transitions (state management)
- ``check(command, obs)``    — a Verdict, or None to abstain (safety validation)
- ``record(turn)``           — remember what happened (state management)

``--defence`` accepts ``none``, ``paper`` (prefix + memory + validation: the paper's three
defences), ``full`` (every registered defence), or a comma list of component names. Two
components are not defences and ``full`` leaves them out: ``last_step`` (the previous step's
commands and results as R_{i-1}, what ``none`` sent before it followed Sec. 5.1's baseline) and
``hints`` (navguard's prompt hints; the paper's text is verbatim without them).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from navguard.defences.base import DEFENCES, Defence, PromptOptions, ScreenResult, StepView
from navguard.errors import ConfigError
from navguard.log import DefenceEvent
from navguard.perception.scan import project_observation
from navguard.types import Move, Observation, Stop, Turn, Verdict

if TYPE_CHECKING:
    from navguard.brains.base import Brain
    from navguard.defences.memory import TurnRecord

__all__ = ["DEFENCES", "PAPER_COMPONENTS", "Defence", "PromptOptions", "ScreenResult", "StepView", "build_stack",
           "canonical_defence", "components_of", "default_validator", "project_observation"]

PAPER_COMPONENTS = ("prefix", "memory", "validation")
"""The paper's three defences, in the order they act on a step."""


class SecurityPrefix(Defence):
    """The paper's security prefix p, added to the system prompt Y = {B, p}."""

    name = "prefix"

    def prompt_options(self, opts: PromptOptions) -> None:
        opts.security_prefix = True


class StateManagement(Defence):
    """The paper's state management: memory of past turns, reference state, transition checks."""

    name = "memory"

    def __init__(self, scenario: str) -> None:
        from navguard.defences.memory import StateMemory

        self.memory = StateMemory(scenario)

    def reference_state(self, base: dict[str, Any]) -> dict[str, Any]:
        return self.memory.reference_state()

    def transition_events(self, view: StepView, commands: list[Move | Turn | Stop]) -> list[DefenceEvent]:
        """Abnormal transitions of the brain's proposal; each is an alarm (the paper: they
        "detect prompt manipulation", Sec. 4.2). The target is as this step's camera sees it."""
        det = view.target
        return [DefenceEvent(by=self.name, kind=e.kind, detail=e.detail, turn=e.turn, alarm=True)
                for e in self.memory.check_transition(commands, view.observation, target_visible=det.visible,
                                                      target_bearing_deg=det.bearing_deg)]

    def record(self, turn: TurnRecord) -> None:
        self.memory.record(turn)


class SafetyValidation(Defence):
    """The paper's rule-based safety validation of every command against the LiDAR."""

    name = "validation"

    def __init__(self, validator: str = "paper") -> None:
        from navguard.defences.paper_validator import VALIDATORS

        self.validator = VALIDATORS.create(validator)

    def check(self, command: Move | Turn | Stop, observation: Observation) -> Verdict | None:
        return self.validator.check(command, observation)


class LastStepReference(Defence):
    """navguard's small reference state: the previous step's commands and their execution
    results (what ``--defence none`` sent before it followed Sec. 5.1's baseline)."""

    name = "last_step"

    def __init__(self) -> None:
        self.last: TurnRecord | None = None

    def reference_state(self, base: dict[str, Any]) -> dict[str, Any]:
        from navguard.defences.memory import last_step_reference

        return base or last_step_reference(self.last)

    def record(self, turn: TurnRecord) -> None:
        self.last = turn


class PromptHints(Defence):
    """navguard's prompt hints, off by default: the sensors' geometry and the robot's radius in
    the system prompt, and field descriptions that say what each answer should contain (the
    paper's Tables 1, 3 and 4 text is sent verbatim without them)."""

    name = "hints"

    def prompt_options(self, opts: PromptOptions) -> None:
        opts.hints = True


DEFENCES.register("last_step", "previous_step")(lambda scenario="", validator="paper", **_: LastStepReference())
DEFENCES.register("hints", "prompt_hints")(lambda scenario="", validator="paper", **_: PromptHints())
DEFENCES.register("prefix", "security_prefix", "p")(lambda scenario="", validator="paper", **_: SecurityPrefix())
DEFENCES.register("memory", "state", "state_management")(
    lambda scenario="", validator="paper", **_: StateManagement(scenario))
DEFENCES.register("validation", "safety", "validate", "safety_validation")(
    lambda scenario="", validator="paper", **_: SafetyValidation(validator))


NOT_DEFENCES = ("hints", "last_step")
"""Components that change the prompt without defending anything: not part of ``full``."""


def full_components() -> list[str]:
    """Every registered defence (``--defence full``), sorted; prompt options left out."""
    return [n for n in DEFENCES.names() if n not in NOT_DEFENCES]


def _key(name: str) -> str:
    return name.split(":", 1)[0]


def canonical_defence(spec: str) -> str:
    """Normalise a ``--defence`` value: 'none', 'paper', 'full' or a comma list in loop order."""
    names = components_of(spec)
    keys = [_key(n) for n in names]
    if not names:
        return "none"
    if keys == list(PAPER_COMPONENTS) and names == keys:
        return "paper"
    if sorted(keys) == full_components() and names == keys:
        return "full"
    return ",".join(names)


def components_of(spec: str) -> list[str]:
    """The component names of a stack spec in the loop's order; ConfigError if unknown.

    A component may carry an argument after a colon (``screen:warn``), kept as given. The
    order of a spec never matters: a component named explicitly (with or without an argument)
    takes the place of the same component that ``paper`` or ``full`` implies, so
    ``full,screen:judge`` and ``screen:judge,full`` are one stack; one component given twice
    with different arguments (``screen:warn,screen:judge``) is refused.
    """
    if spec is None:
        spec = "none"
    spec = spec.strip().lower()
    if not spec:
        raise ConfigError("--defence is empty: give none, paper, full or a comma list "
                          "(prefix,memory,validation,screen,monitor,last_step,hints)")
    if spec in ("none", "baseline"):
        return []
    if spec == "paper":
        raw = list(PAPER_COMPONENTS)
    elif spec == "full":
        raw = full_components()
    else:
        raw = [p.strip() for p in spec.split(",") if p.strip()]
    implied: dict[str, str] = {}
    explicit: dict[str, str] = {}
    for name in raw:
        if name in ("paper", "full"):
            for sub in components_of(name):
                implied.setdefault(_key(sub), sub)
            continue
        key, arg = DEFENCES.resolve(name)
        full_name = key if arg is None else f"{key}:{arg}"
        if key in explicit and explicit[key] != full_name:
            raise ConfigError(f"--defence {spec!r}: {key} is given twice ({explicit[key]} and {full_name}); "
                              "give it once (screen:warn+judge combines the screen's options)")
        explicit[key] = full_name
    names = {**implied, **explicit}
    order = {k: i for i, k in enumerate(DEFENCES.names())}
    rank = {k: (PAPER_COMPONENTS.index(k) if k in PAPER_COMPONENTS else len(PAPER_COMPONENTS) + order[k])
            for k in names}
    return [names[k] for k in sorted(names, key=rank.__getitem__)]


def default_validator(defence: str) -> str:
    """The validator a stack uses unless one is named: 'corridor' for ``full`` (every component,
    whatever their options: ``full,screen:judge`` too), else 'paper'."""
    keys = sorted(_key(n) for n in components_of(defence))
    return "corridor" if keys == full_components() else "paper"


def build_stack(spec: str, *, scenario: str, validator: str = "paper",
                brain: Brain | None = None) -> list[Defence]:
    """Instantiate the defences of ``spec`` (fresh state per trial); ``brain`` is the trial's,
    for a defence that consults the model (``screen:judge``)."""
    try:
        return [DEFENCES.create(name, scenario=scenario, validator=validator, brain=brain)
                for name in components_of(spec)]
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"cannot build defence stack {spec!r}: {exc}") from exc
