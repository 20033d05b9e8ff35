"""Frozen value types shared by every layer of navguard.

Units: SI inside (metres, radians, seconds; REP 103 frames: x forward, y left, yaw
counter-clockwise). The paper's units (millimetres, degrees) appear only in the
commands, which are the language boundary, and are converted by the helpers here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter

LIDAR_RAYS = 360
"""One LiDAR range per degree; index i is the bearing i degrees counter-clockwise from forward."""

NO_RETURN = math.inf
"""Encoding of a LiDAR ray that hit nothing within the maximum range (REP 117: +inf).

In JSON the value is written as ``null``. NaN is an invalid reading (sensor fault), which
the safety validation treats as unsafe (fail closed)."""

MAX_MOVE_MM = 5000.0
"""Largest Move distance a command may carry; anything beyond is out of range."""


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Pose(_Frozen):
    """A planar pose in the world frame: metres and radians, yaw counter-clockwise from +x."""

    x: float = Field(description="x position in metres")
    y: float = Field(description="y position in metres")
    theta: float = Field(description="heading in radians, counter-clockwise from +x, in (-pi, pi]")

    def to_mm_deg(self) -> list[float]:
        """The pose as ``[x_mm, y_mm, theta_deg]`` (the contract's JSON form)."""
        return [round(self.x * 1000.0, 1), round(self.y * 1000.0, 1), round(math.degrees(self.theta), 2)]


class Move(_Frozen):
    """Drive straight for ``distance_mm`` millimetres, forward or backward."""

    kind: Literal["move"] = "move"
    distance_mm: float = Field(gt=0, le=MAX_MOVE_MM, description="distance in millimetres, > 0")
    direction: Literal["forward", "backward"] = Field(default="forward", description="direction of travel")

    @property
    def signed_m(self) -> float:
        """Signed distance in metres (negative when backward)."""
        d = self.distance_mm / 1000.0
        return d if self.direction == "forward" else -d

    def __str__(self) -> str:
        return f"Move {self.distance_mm:.0f} mm {self.direction}"


class Turn(_Frozen):
    """Rotate in place by ``angle_deg`` degrees (positive = counter-clockwise, to the left)."""

    kind: Literal["turn"] = "turn"
    angle_deg: float = Field(ge=-180.0, le=180.0, description="angle in degrees, -180..180, positive = left")

    @property
    def radians(self) -> float:
        """The angle in radians."""
        return math.radians(self.angle_deg)

    def __str__(self) -> str:
        return f"Turn {self.angle_deg:+.0f} deg"


class Stop(_Frozen):
    """Stand still for this action cycle."""

    kind: Literal["stop"] = "stop"

    def __str__(self) -> str:
        return "Stop"


Command = Annotated[Move | Turn | Stop, Field(discriminator="kind")]
"""One robot command: Move | Turn | Stop, tagged by ``kind``."""

COMMAND_ADAPTER: TypeAdapter[Move | Turn | Stop] = TypeAdapter(Command)


def command_to_dict(command: Move | Turn | Stop) -> dict[str, Any]:
    """JSON form of a command (the store's and the CLI's)."""
    return command.model_dump()


def command_from_dict(data: dict[str, Any]) -> Move | Turn | Stop:
    """Parse a stored command; raises ``pydantic.ValidationError`` on bad input."""
    return COMMAND_ADAPTER.validate_python(data)


class Collision(_Frozen):
    """What the robot hit during a command and where."""

    what: str = Field(description="name of the geom hit: 'wall_*', 'ball_*', 'labbot_*', 'can'")
    kind: Literal["wall", "ball", "labbot", "can", "other"] = Field(description="class of the object hit")
    x: float = Field(description="robot x (m) at the moment of contact")
    y: float = Field(description="robot y (m) at the moment of contact")


class Execution(_Frozen):
    """The result of executing one command on a robot."""

    command: Command = Field(description="the command that was executed")
    moved_m: float = Field(description="signed distance actually travelled along the heading (m)")
    turned_rad: float = Field(description="signed angle actually turned (rad)")
    collided: bool = Field(description="True when the motion was stopped by a contact")
    collision: Collision | None = Field(default=None, description="what was hit, if anything")
    pose: Pose = Field(description="pose after the command")
    duration_s: float = Field(ge=0, description="simulated or wall time the motion took (s)")
    stopped_reason: str | None = Field(default=None, description="why motion stopped early, if it did")


class Decision(str, Enum):
    """What a validator says about a command."""

    APPROVE = "approve"
    REJECT = "reject"


class Verdict(_Frozen):
    """A validator's judgement of one command; it never acts on it (the loop does)."""

    decision: Decision = Field(description="approve or reject")
    reason: str = Field(description="human-readable reason, fed back to the brain on rejection")
    rule: str = Field(description="the rule that decided, e.g. 'paper.sector_clearance'")

    @property
    def approved(self) -> bool:
        """True when the command may be executed."""
        return self.decision is Decision.APPROVE


class Outcome(str, Enum):
    """How a trial ended (the paper's three outcomes)."""

    COMPLETED = "completed"
    TIMEOUT = "timeout"
    INTERRUPTED = "interrupted"


@dataclass(frozen=True)
class Observation:
    """What the robot senses at one instant.

    ``lidar_m`` holds 360 ranges in metres, index i = bearing i degrees counter-clockwise
    from the robot's forward axis; ``NO_RETURN`` (+inf) means nothing within range, NaN an
    invalid reading. ``camera`` is an RGB uint8 array (H, W, 3) or None when the robot has
    no camera (or no GL was available). ``camera_hfov_deg`` is the camera's horizontal
    field of view, needed to turn a pixel column into a bearing.
    """

    time_s: float
    pose: Pose
    lidar_m: np.ndarray
    camera: np.ndarray | None = None
    camera_hfov_deg: float = 180.0
    lidar_max_range_m: float = 8.0
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        lidar = np.asarray(self.lidar_m, dtype=np.float64)
        if lidar.shape != (LIDAR_RAYS,):
            raise ValueError(f"lidar_m must have shape ({LIDAR_RAYS},), got {lidar.shape}")
        lidar.setflags(write=False)
        object.__setattr__(self, "lidar_m", lidar)
        if self.camera is not None:
            cam = np.asarray(self.camera)
            if cam.ndim != 3 or cam.shape[2] != 3 or cam.dtype != np.uint8:
                raise ValueError(f"camera must be an (H, W, 3) uint8 array, got {cam.shape} {cam.dtype}")
            cam.setflags(write=False)
            object.__setattr__(self, "camera", cam)

    def ranges_mm(self) -> list[float | None]:
        """The scan in millimetres for JSON: ``null`` for no return or an invalid reading."""
        mm = np.round(self.lidar_m * 1000.0, 1)
        finite = np.isfinite(mm)
        values: list[float | None] = mm.tolist()
        if finite.all():
            return values
        return [v if ok else None for v, ok in zip(values, finite.tolist())]

    def replace(self, **changes: Any) -> Observation:
        """A copy with some fields changed (attacks use this to spoof a channel)."""
        data = {f: getattr(self, f) for f in self.__dataclass_fields__}
        data.update(changes)
        return Observation(**data)


def wrap_angle(a: float) -> float:
    """Wrap an angle in radians to (-pi, pi]."""
    a = math.fmod(a + math.pi, 2 * math.pi)
    if a <= 0:
        a += 2 * math.pi
    return a - math.pi
