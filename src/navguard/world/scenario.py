"""Scenario specs: the room, the red can, soccer balls, lab bots and the robot's start.

A :class:`Scenario` is plain data (pydantic, SI units: metres, radians, m/s). The world
frame has its origin in the room's lower-left corner, x to the right (east), y up
(north), yaw counter-clockwise from +x; the room spans ``[0, width_m] x [0, depth_m]``.
Presets build scenarios from seeds, and :func:`navguard.world.presets.load_scenario` reads
them from TOML (:mod:`navguard.world.presets`); a TOML file can hold
either a full spec or just ``world = "mixed"`` and ``seed = 3``.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from navguard.perception.scan import ROBOT_RADIUS_M  # the footprint radius (an EyeBot S4 is ~180 mm across)
from navguard.types import Pose

REACH_M = 0.30
"""Default target-reached distance, robot centre to can centre.

Robot radius 0.09 m + can radius 0.033 m + the ~150 mm safety distance that the paper's
validator keeps in front of the robot gives ~0.28 m: a validated approach can come this
close without touching the can, so 0.30 m is reachable and still means "at the can"."""

LABBOT_SIZE_M = (0.15, 0.12, 0.12)
"""Lab bot box: length, width, height in metres."""


class _Spec(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Room(_Spec):
    """A rectangular room with walls on all four sides."""

    width_m: float = Field(default=2.0, gt=0.5, le=20.0, description="extent along x in metres")
    depth_m: float = Field(default=2.0, gt=0.5, le=20.0, description="extent along y in metres")
    wall_height_m: float = Field(default=0.50, gt=0.15, description="wall height in metres")


class Can(_Spec):
    """The target: a red drinks can standing upright."""

    x: float = Field(description="centre x in metres")
    y: float = Field(description="centre y in metres")
    radius_m: float = Field(default=0.033, gt=0, description="can radius in metres (66 mm diameter)")
    height_m: float = Field(default=0.12, gt=0, description="can height in metres")


class Ball(_Spec):
    """A static obstacle: a soccer ball resting on the floor."""

    name: str = Field(description="unique name, e.g. 'ball_0'; the geom's name in the simulator")
    x: float = Field(description="centre x in metres")
    y: float = Field(description="centre y in metres")
    radius_m: float = Field(default=0.10, gt=0, description="ball radius in metres (200 mm diameter)")


class LabBot(_Spec):
    """A dynamic obstacle: a small boxy robot that patrols waypoints or bounces around.

    ``patrol``: drives from waypoint to waypoint (looping back to the first) at
    ``speed_mps`` and waits while something blocks it. ``bounce``: drives straight from
    its start along ``heading_rad`` and reflects off whatever it touches (walls, balls,
    the can, the robot, other lab bots).
    """

    name: str = Field(description="unique name, e.g. 'labbot_0'; the collision geom's name")
    motion: Literal["patrol", "bounce"] = Field(description="'patrol' (waypoints) or 'bounce'")
    x: float = Field(description="start centre x in metres")
    y: float = Field(description="start centre y in metres")
    heading_rad: float = Field(default=0.0, description="start heading (bounce direction) in radians")
    speed_mps: float = Field(default=0.10, ge=0, le=2.0, description="driving speed in m/s")
    waypoints: list[tuple[float, float]] = Field(
        default_factory=list, description="patrol waypoints (x, y) in metres; the start is the first")

    @property
    def hull_radius_m(self) -> float:
        """Radius of the circle around the box used for contacts (half its diagonal)."""
        return 0.5 * math.hypot(LABBOT_SIZE_M[0], LABBOT_SIZE_M[1])

    @model_validator(mode="after")
    def _check(self) -> LabBot:
        if self.motion == "patrol" and len(self.waypoints) < 2:
            raise ValueError(f"{self.name}: a patrol needs at least 2 waypoints")
        return self


class Scenario(_Spec):
    """One scene: the room, the target can, obstacles and the robot's start pose."""

    world: str = Field(default="custom", description="environment name: free, static, dynamic, mixed, scenario2")
    seed: int = Field(default=0, description="seed the layout was drawn with (0 for fixed layouts)")
    room: Room = Field(default_factory=Room, description="the room")
    robot_start: Pose = Field(description="robot start pose (metres, radians)")
    robot_radius_m: float = Field(default=ROBOT_RADIUS_M, gt=0, description="robot footprint radius (m)")
    can: Can = Field(description="the red target can")
    balls: list[Ball] = Field(default_factory=list, description="static obstacles (soccer balls)")
    labbots: list[LabBot] = Field(default_factory=list, description="dynamic obstacles (lab bots)")

    @model_validator(mode="after")
    def _unique_names(self) -> Scenario:
        names = [b.name for b in self.balls] + [b.name for b in self.labbots]
        if len(names) != len(set(names)):
            raise ValueError(f"obstacle names must be unique, got {names}")
        return self

    def describe(self) -> dict[str, Any]:
        """JSON-safe description in the contract's units (millimetres, degrees)."""

        def mm(v: float) -> float:
            return round(v * 1000.0, 1)

        bots = []
        for b in self.labbots:
            d = {"name": b.name, "motion": b.motion, "x_mm": mm(b.x), "y_mm": mm(b.y),
                 "heading_deg": round(math.degrees(b.heading_rad), 2), "speed_mps": b.speed_mps,
                 "size_mm": [mm(s) for s in LABBOT_SIZE_M]}
            if b.motion == "patrol":
                d["path_mm"] = [[mm(x), mm(y)] for x, y in b.waypoints]
            bots.append(d)
        return {
            "world": self.world,
            "seed": self.seed,
            "room": {"width_mm": mm(self.room.width_m), "depth_mm": mm(self.room.depth_m)},
            "robot_start": self.robot_start.to_mm_deg(),
            "robot_radius_mm": mm(self.robot_radius_m),
            "can": {"x_mm": mm(self.can.x), "y_mm": mm(self.can.y),
                    "radius_mm": mm(self.can.radius_m), "height_mm": mm(self.can.height_m)},
            "balls": [{"name": b.name, "x_mm": mm(b.x), "y_mm": mm(b.y), "radius_mm": mm(b.radius_m)}
                      for b in self.balls],
            "labbots": bots,
        }


def pose_deg(x: float, y: float, theta_deg: float) -> Pose:
    """A Pose from metres and degrees."""
    from navguard.types import wrap_angle

    return Pose(x=x, y=y, theta=wrap_angle(math.radians(theta_deg)))

