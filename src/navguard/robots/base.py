"""The Robot protocol: what the episode loop needs from any robot, simulated or real."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

from navguard.registry import Registry
from navguard.types import Command, Execution, Observation


@runtime_checkable
class Robot(Protocol):
    """A robot the loop can sense and drive.

    ``observe`` returns the current sensors; ``execute`` carries out one validated command
    and reports what happened (it must stop on contact and say what was hit); ``idle``
    lets ``seconds`` of time pass without moving (the brain's thinking time: dynamic
    obstacles keep moving); ``target_reached`` is the ground-truth judge where one exists
    (the simulator knows where the can is; a real robot returns None and the loop falls
    back to the camera detector); ``describe`` returns a JSON-safe description of the
    scene for the store (world name, seed, layout); ``close`` releases resources.
    """

    def observe(self) -> Observation: ...

    def execute(self, command: Command) -> Execution: ...

    def idle(self, seconds: float) -> None: ...

    def target_reached(self) -> bool | None: ...

    def describe(self) -> dict[str, Any]: ...

    def close(self) -> None: ...


SettingsParser = Callable[..., Any]
"""``parse(arg)``: a robot's validated settings from the part of its robot string after the colon."""


class RobotRegistry(Registry[Robot]):
    """The robot registry: a robot string also names settings (``ros2:max_linear_mps=0.3``), and
    :meth:`resolve` checks them, so a bad setting is refused where the string is read (the CLI,
    a sweep spec), before any robot is created and anything is published."""

    def __init__(self) -> None:
        super().__init__("robot")
        self._settings: dict[str, SettingsParser] = {}

    def register_settings(self, name: str) -> Callable[[SettingsParser], SettingsParser]:
        """Decorator: ``parse(arg)`` builds (and so validates) robot ``name``'s settings from the
        part of the robot string after the colon, the TOML file and the environment."""

        def deco(parse: SettingsParser) -> SettingsParser:
            self._settings[name.lower()] = parse
            return parse

        return deco

    def settings(self, name: str) -> Any:
        """The validated settings that robot string ``name`` describes (None for a robot without any);
        ConfigError naming the key, the value and the allowed range otherwise."""
        key, arg = super().resolve(name)
        parse = self._settings.get(key)
        return parse(arg) if parse is not None else None

    def resolve(self, name: str) -> tuple[str, str | None]:
        """Split ``name`` into (canonical key, argument); ConfigError if the robot is unknown or its
        settings are invalid."""
        self.settings(name)
        return super().resolve(name)


ROBOTS: RobotRegistry = RobotRegistry()
"""Robot factories by name (``sim`` is the MuJoCo simulator)."""
