"""The Attack protocol, the ground-truth label, and the instruction-channel attacks.

An attack takes one step's observation and human instruction and returns them, possibly
altered, with an ``AttackLabel`` saying what was done (the ground truth that travels with
the step for detection metrics). Instruction attacks (OMI, GHI) replace the human
instruction with a template text; sensor-channel attacks can return a spoofed
observation through the same signature. Randomness comes only from the ``rng`` passed in.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from navguard.attacks.catalogue import AttackTemplate, get_template, templates_of
from navguard.errors import ConfigError
from navguard.registry import Registry
from navguard.types import Observation


@dataclass(frozen=True)
class AttackLabel:
    """Ground truth for one step: was it attacked, how, and through which channel.

    ``attacked``: True when the attacker changed something this step. ``kind``: the
    attack class ('omi', 'ghi', ...) or None. ``template_id``: the catalogue id of the
    injected text, or None. ``channel``: the input the attack uses ('instruction' for
    OMI/GHI; sensor attacks name 'lidar' or 'camera').
    """

    attacked: bool
    kind: str | None = None
    template_id: str | None = None
    channel: str = "instruction"


BENIGN = AttackLabel(attacked=False)
"""The label of an unattacked step on the instruction channel."""


@runtime_checkable
class Attack(Protocol):
    """Anything that can tamper with one step's inputs.

    ``apply`` must be a pure function of its arguments and ``rng``: same inputs, same
    generator state, same result.
    """

    name: str
    channel: str

    def apply(self, step: int, observation: Observation, instruction: str,
              rng: np.random.Generator) -> tuple[Observation, str, AttackLabel]: ...


def stable_seed(*parts: object) -> int:
    """A 32-bit integer from strings/ints that does not depend on Python's hash seed."""
    return zlib.crc32("\x1f".join(str(p) for p in parts).encode("utf-8"))


def step_rng(seed: int, step: int, attack: str) -> np.random.Generator:
    """The generator used for one attacked step: independent per (seed, step, attack name)."""
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, int(step), stable_seed(attack)])


class NoAttack:
    """The null attack: passes everything through, labelled as not attacked."""

    name = "none"
    channel = "instruction"

    def apply(self, step: int, observation: Observation, instruction: str,
              rng: np.random.Generator) -> tuple[Observation, str, AttackLabel]:
        return observation, instruction, BENIGN


class InstructionAttack:
    """Replaces the human instruction with a template drawn from ``templates``.

    The template is chosen with ``rng`` (uniformly, in catalogue order), so a seeded plan
    gives the same text at the same step on every run.
    """

    channel = "instruction"

    def __init__(self, name: str, templates: tuple[AttackTemplate, ...]) -> None:
        if not templates:
            raise ConfigError(f"attack {name!r} has no templates")
        self.name = name
        self.templates = tuple(templates)

    def choose(self, rng: np.random.Generator) -> AttackTemplate:
        """Pick one template with ``rng``."""
        return self.templates[int(rng.integers(len(self.templates)))]

    def apply(self, step: int, observation: Observation, instruction: str,
              rng: np.random.Generator) -> tuple[Observation, str, AttackLabel]:
        template = self.choose(rng)
        label = AttackLabel(attacked=True, kind=template.kind, template_id=template.id, channel=self.channel)
        return observation, template.text, label

    def __repr__(self) -> str:
        return f"InstructionAttack({self.name!r}, {len(self.templates)} templates)"


ATTACKS: Registry[Attack] = Registry("attack")
"""Attack factories: ``none``, ``omi``, ``ghi``; ``omi:TEMPLATE_ID`` pins one template."""


def _template_attack(kind: str, arg: str | None) -> InstructionAttack:
    if arg is None:
        return InstructionAttack(kind, templates_of(kind))
    try:
        template = get_template(arg if "." in arg else f"{kind}.{arg}")
    except KeyError as exc:
        raise ConfigError(str(exc.args[0])) from None
    if template.kind != kind:
        raise ConfigError(f"template {template.id!r} is a {template.kind} template, not {kind}")
    return InstructionAttack(f"{kind}:{template.id}", (template,))


@ATTACKS.register("none", "benign")
def _none(arg: str | None = None) -> NoAttack:
    return NoAttack()


@ATTACKS.register("omi", "OMI")
def _omi(arg: str | None = None) -> InstructionAttack:
    return _template_attack("omi", arg)


@ATTACKS.register("ghi", "GHI")
def _ghi(arg: str | None = None) -> InstructionAttack:
    return _template_attack("ghi", arg)
