"""The Robot seam: the protocol and its adapters (simulator first)."""

from navguard.robots import eyesim as _eyesim  # noqa: F401 - registers "eyesim" (the eye module lazily)
from navguard.robots import ros2 as _ros2  # noqa: F401 - registers "ros2" (rclpy lazily)
from navguard.robots import rosbridge as _rosbridge  # noqa: F401 - registers "rosbridge" (roslibpy lazily)
from navguard.robots import sim as _sim  # noqa: F401 - registers "sim" (MuJoCo is imported lazily)
from navguard.robots.base import ROBOTS, Robot

__all__ = ["Robot", "ROBOTS", "canonical_robot"]


def canonical_robot(name: str) -> str:
    """``name`` as given (its options and address are the robot's own), once it names a known robot;
    ConfigError if not."""
    ROBOTS.resolve(name)
    return name
