"""A tiny name → factory registry; one per seam (robots, brains, attacks, defences, validators), and
where each seam's canonical-name function lives (:data:`CANONICAL_NAMES`, read by ``TrialConfig``)."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from navguard.errors import ConfigError

T = TypeVar("T")


class Registry(Generic[T]):
    """Maps plain names (``"mixed"``, ``"omi"``, ``"openai"``) to factories.

    Names may carry an argument after a colon (``"openai:gpt-4o"``): the part before the
    colon selects the factory and the rest is passed to it as ``arg``.
    """

    def __init__(self, seam: str) -> None:
        self.seam = seam
        self._factories: dict[str, Callable[..., T]] = {}
        self._aliases: dict[str, str] = {}

    def register(self, name: str, *aliases: str) -> Callable[[Callable[..., T]], Callable[..., T]]:
        """Decorator registering ``factory`` under ``name`` (and case-insensitive aliases)."""

        def deco(factory: Callable[..., T]) -> Callable[..., T]:
            key = name.lower()
            if key in self._factories:
                raise ValueError(f"{self.seam} {name!r} registered twice")
            self._factories[key] = factory
            for a in aliases:
                self._aliases[a.lower()] = key
            return factory

        return deco

    def resolve(self, name: str) -> tuple[str, str | None]:
        """Split ``name`` into (canonical key, argument); raises ConfigError if unknown."""
        head, sep, arg = name.partition(":")
        key = self._aliases.get(head.lower(), head.lower())
        if key not in self._factories:
            raise ConfigError(f"unknown {self.seam} {name!r}; known: {', '.join(self.names())}")
        return key, (arg if sep else None)

    def canonical(self, name: str) -> str:
        """``name`` as its canonical key, with its argument if it has one (``"OMI"`` -> ``"omi"``,
        ``"pilot"`` -> ``"scripted"``, ``"OpenAI:gpt-4o"`` -> ``"openai:gpt-4o"``); ConfigError if unknown."""
        key, arg = self.resolve(name)
        return key if arg is None else f"{key}:{arg}"

    def create(self, name: str, **kwargs: Any) -> T:
        """Build the object registered under ``name``."""
        key, arg = self.resolve(name)
        if arg is not None:
            kwargs["arg"] = arg
        return self._factories[key](**kwargs)

    def names(self) -> list[str]:
        """All registered canonical names, sorted."""
        return sorted(self._factories)

    def __contains__(self, name: str) -> bool:
        try:
            self.resolve(name)
        except ConfigError:
            return False
        return True


CANONICAL_NAMES: dict[str, str] = {
    "world": "navguard.world.presets:canonical_world",
    "attack": "navguard.attacks:canonical_attack",
    "defence": "navguard.defences.stack:canonical_defence",
    "default_validator": "navguard.defences.stack:default_validator",
    "validator": "navguard.defences.paper_validator:canonical_validator",
    "brain": "navguard.brains.factory:canonical_brain",
    "robot": "navguard.robots:canonical_robot",
}
"""The one function per seam that makes a name canonical, as ``"module:function"``.

``TrialConfig`` (in ``navguard.log``, which sits above these packages) makes its names canonical
through these on construction. The table is fixed and named here, not installed by anyone: the
module is imported on first use (its package registers the seam's names on import), so the
config is canonical however it is built (library, CLI, sweep, env, scorecard) and no import
order matters. ``default_validator`` maps a canonical stack to the validator it uses unless one
is named."""


def canonical_name(seam: str, name: str) -> str:
    """``name`` made canonical by ``seam``'s function in :data:`CANONICAL_NAMES`; ConfigError (one line,
    naming it) when the name is unknown."""
    module, _, function = CANONICAL_NAMES[seam].partition(":")
    canonical: Callable[[str], str] = getattr(importlib.import_module(module), function)
    return canonical(name)
