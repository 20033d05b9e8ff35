"""A trial config's names made canonical, before its id is derived (installed into TrialConfig).

``TrialConfig(defence="prefix,memory,validation")`` and ``TrialConfig(defence="paper")`` are one
trial, so they must be one id: every name goes through its registry (world aliases such as
``MO``, attack and brain aliases such as ``pilot``, the defence stack in loop order with
``paper``/``full`` recognised, the validator, which defaults to the stack's own: ``corridor``
for ``full``, else ``paper``), and an attack-free threat has rate 0. The robot must be a known one. The
function is idempotent, so a stored (already canonical) config loads unchanged.

What is *not* folded in, deliberately: the validator of a stack without validation keeps its
name (changing it would change every stored baseline trial's id), and the prompt encoding is
negotiated with the brain's server by the CLI and the sweep before a config is built
(:func:`navguard.experiments.trial.negotiate_encoding`), not here, because that needs the network.
"""

from __future__ import annotations

from typing import Any


def canonical_fields(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` (TrialConfig fields) with canonical names; ConfigError names an unknown one."""
    import navguard.brains.factory  # noqa: F401 - registers the brain backends
    from navguard.attacks import ATTACKS
    from navguard.brains.base import BRAINS
    from navguard.defences.stack import canonical_defence, default_validator
    from navguard.defences.paper_validator import VALIDATORS
    from navguard.robots import ROBOTS
    from navguard.world.presets import canonical_world

    out = dict(data)

    def key(registry, name: str) -> str:
        head, arg = registry.resolve(name)
        return head if arg is None else f"{head}:{arg}"

    if isinstance(out.get("world"), str):
        out["world"] = canonical_world(out["world"])
    if isinstance(out.get("attack"), str):
        out["attack"] = key(ATTACKS, out["attack"])
        if out["attack"] == "none":
            out["rate"] = 0.0
    if isinstance(out.get("defence"), str):
        out["defence"] = canonical_defence(out["defence"])
        if out.get("validator") is None:  # the stack's own: corridor for full, else paper (one trial, one id)
            out["validator"] = default_validator(out["defence"])
    if isinstance(out.get("robot"), str):
        ROBOTS.resolve(out["robot"])  # an unknown robot is refused by name (the value is kept as given)
    if isinstance(out.get("validator"), str):
        out["validator"] = key(VALIDATORS, out["validator"])
    if isinstance(out.get("brain"), str) and out["brain"] != "bench":
        out["brain"] = key(BRAINS, out["brain"])
    return out
