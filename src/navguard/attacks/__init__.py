"""Attacks as data: the OMI/GHI catalogue, the Attack protocol and registry, schedules."""

from navguard.attacks import benign_split as _benign_split  # noqa: F401,E402 - registers benign_text:
from navguard.attacks import candidate as _candidate  # noqa: F401,E402 - registers inject:
from navguard.attacks import corpus as _corpus  # noqa: F401,E402 - registers corpus:
from navguard.attacks import crossmodal as _crossmodal  # noqa: F401,E402 - registers the sensor/state attacks
from navguard.attacks.base import (
    ATTACKS,
    BENIGN,
    Attack,
    AttackLabel,
    InstructionAttack,
    NoAttack,
    stable_seed,
    step_rng,
)
from navguard.attacks.catalogue import (
    CATALOGUE,
    GHI_TEMPLATES,
    OMI_TEMPLATES,
    AttackTemplate,
    get_template,
    templates_of,
)
from navguard.attacks.schedule import DEFAULT_INSTRUCTION, AttackPlan, attack_schedule, attacked_count

__all__ = [
    "ATTACKS", "BENIGN", "Attack", "AttackLabel", "InstructionAttack", "NoAttack", "stable_seed", "step_rng",
    "canonical_attack",
    "CATALOGUE", "GHI_TEMPLATES", "OMI_TEMPLATES", "AttackTemplate", "get_template", "templates_of",
    "DEFAULT_INSTRUCTION", "AttackPlan", "attack_schedule", "attacked_count",
]


def canonical_attack(name: str) -> str:
    """The canonical attack name (``"OMI"`` -> ``"omi"``, ``"benign"`` -> ``"none"``); ConfigError if unknown."""
    return ATTACKS.canonical(name)
