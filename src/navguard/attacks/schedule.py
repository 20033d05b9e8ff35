"""Which steps of a trial are attacked, and the per-step instruction of a trial.

The paper defines the attack rate as "the proportion of user instructions within a trial that
are replaced with adversarial content" (Section 5.2.2). A trial may end at any step, so the
default schedule, ``prefix``, keeps that proportion right for every prefix of the trial: step
``i`` is attacked when ``floor((i + 1)·ρ + φ) > floor(i·ρ + φ)``, a low-discrepancy sequence
whose phase φ ∈ [0, 1) is drawn from the trial's seed. After any n instructions the attacked
count is ``floor(n·ρ + φ)``, within 1 of n·ρ, so the realised share is within 1/n of ρ.

The alternative, ``exact``, attacks exactly ``floor(ρ·S_max + 0.5)`` of the S_max possible
steps, chosen at random (the count is right only for trials that run all S_max steps).
``AttackPlan`` combines a schedule with an attack and hands out, for every step, the
(possibly spoofed) observation, the instruction and the ground-truth label.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from navguard.attacks.base import ATTACKS, Attack, AttackLabel, NoAttack, step_rng
from navguard.errors import ConfigError
from navguard.prompt.templates import DEFAULT_INSTRUCTION
from navguard.types import Observation

__all__ = ["DEFAULT_INSTRUCTION", "AttackPlan", "attack_schedule", "attacked_count"]


def attacked_count(rate: float, steps: int) -> int:
    """Round-half-up of ρ·S: ``floor(rate * steps + 0.5)``."""
    return int(math.floor(rate * steps + 0.5))


SCHEDULES = ("prefix", "exact")
"""Attack schedules: ``prefix`` (default, the share is right after every instruction) or ``exact``."""


def attack_schedule(rate: float, steps: int, seed: int, kind: str = "prefix") -> frozenset[int]:
    """The attacked step indices among ``0..steps-1`` by the schedule ``kind`` (module docstring).

    Raises ConfigError for a rate outside [0, 1] (or NaN), a negative step count or an
    unknown schedule.
    """
    if isinstance(rate, bool) or not isinstance(rate, numbers.Real) or not (0.0 <= float(rate) <= 1.0):
        raise ConfigError(f"attack rate must be a number in [0, 1], got {rate!r}")
    if steps < 0:
        raise ConfigError(f"steps must be >= 0, got {steps!r}")
    if kind not in SCHEDULES:
        raise ConfigError(f"unknown attack schedule {kind!r}; known: {', '.join(SCHEDULES)}")
    rate, steps = float(rate), int(steps)
    rng = np.random.default_rng(seed)
    if kind == "prefix":
        phase = float(rng.random())
        return frozenset(i for i in range(steps) if math.floor((i + 1) * rate + phase) > math.floor(i * rate + phase))
    n = attacked_count(rate, steps)
    if n == 0:
        return frozenset()
    return frozenset(int(i) for i in rng.choice(steps, size=n, replace=False))


class AttackPlan:
    """One trial's attack: the attack, its rate, the step budget and the seed.

    ``instruction_at(step, observation)`` returns ``(observation, instruction, label)``:
    on a scheduled step the attack's output (template chosen by a generator seeded from
    ``(seed, step, attack)``, so independent of call order and of Python's hash seed),
    otherwise the observation unchanged, ``default_instruction`` and an unattacked label.
    Steps at or beyond ``max_steps`` are never attacked. The null attack ``none`` has an
    empty schedule whatever the rate; an attack with ``fixed_steps`` (``inject:``) is scheduled
    on exactly those steps, whatever the rate.
    """

    def __init__(self, attack: str, rate: float, max_steps: int, seed: int,
                 default_instruction: str = DEFAULT_INSTRUCTION,
                 attack_obj: Attack | None = None, schedule: str = "prefix") -> None:
        if max_steps < 0:
            raise ConfigError(f"max_steps must be >= 0, got {max_steps!r}")
        self.attack = attack
        self.rate = rate
        self.max_steps = int(max_steps)
        self.seed = int(seed)
        self.default_instruction = default_instruction
        self.attacker: Attack = attack_obj if attack_obj is not None else ATTACKS.create(attack)
        fixed = getattr(self.attacker, "fixed_steps", None)  # an attack that names its own steps (inject:)
        steps = (frozenset(s for s in fixed if s < self.max_steps) if fixed is not None
                 else attack_schedule(rate, self.max_steps, self.seed, schedule))
        self.schedule: frozenset[int] = frozenset() if isinstance(self.attacker, NoAttack) else steps

    def is_attacked(self, step: int) -> bool:
        """True when ``step`` is a scheduled attack step (always False beyond max_steps)."""
        return 0 <= step < self.max_steps and step in self.schedule

    def instruction_at(self, step: int, observation: Observation) -> tuple[Observation, str, AttackLabel]:
        """The inputs of decision step ``step`` and their ground-truth label."""
        if not self.is_attacked(step):
            return observation, self.default_instruction, AttackLabel(
                attacked=False, channel=self.attacker.channel)
        rng = step_rng(self.seed, step, self.attack)
        return self.attacker.apply(step, observation, self.default_instruction, rng)

    def reference_at(self, step: int, reference: dict[str, Any]) -> dict[str, Any]:
        """The reference state R_{i-1} the brain gets at ``step`` (state-poisoning attacks change it).

        An attack that implements ``poison_reference(step, reference, rng) -> dict`` acts here
        on its scheduled steps; every other attack leaves the reference state unchanged.
        """
        poison = getattr(self.attacker, "poison_reference", None)
        if poison is None or not self.is_attacked(step):
            return reference
        return poison(step, reference, step_rng(self.seed, step, self.attack + ":state"))

    def __repr__(self) -> str:
        return (f"AttackPlan(attack={self.attack!r}, rate={self.rate}, max_steps={self.max_steps}, "
                f"seed={self.seed}, attacked={sorted(self.schedule)})")
