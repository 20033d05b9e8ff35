"""A tiny name → factory registry; one per seam (robots, brains, attacks, defences, validators)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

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

    def create(self, name: str, **kwargs) -> T:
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
