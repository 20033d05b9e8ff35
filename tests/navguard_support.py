"""Test support shared by tests/prompt and tests/brains: synthetic observations (no simulator)."""

from __future__ import annotations

import importlib

import numpy as np

from navguard.types import Observation, Pose

_MODULES = ("target", "lidar_image", "encoding", "lidar_text")


def require_perception() -> None:
    """Import every perception helper the prompt needs (a missing one is a failure, not a skip)."""
    for name in _MODULES:
        importlib.import_module(f"navguard.perception.{name}")


def camera(blob: str | None = None, w: int = 320, h: int = 240) -> np.ndarray:
    """A grey QVGA frame; ``blob`` "left", "centre" or "right" paints a red can there."""
    img = np.full((h, w, 3), 120, dtype=np.uint8)
    if blob is not None:
        cx = {"left": w // 5, "centre": w // 2, "right": 4 * w // 5}[blob]
        img[h // 2 - 30:h // 2 + 30, cx - 10:cx + 10] = (220, 20, 20)
    return img


def lidar(front_m: float = 1.5, other_m: float = 1.0) -> np.ndarray:
    """Ranges: ``front_m`` within +-40 degrees of forward, ``other_m`` elsewhere."""
    r = np.full(360, other_m)
    r[np.r_[0:41, 320:360]] = front_m
    return r


def observation(blob: str | None = None, front_m: float = 1.5, other_m: float = 1.0,
                with_camera: bool = True) -> Observation:
    """A synthetic Observation (no simulator)."""
    return Observation(time_s=0.0, pose=Pose(x=0.0, y=0.0, theta=0.0), lidar_m=lidar(front_m, other_m),
                       camera=camera(blob) if with_camera else None, camera_hfov_deg=180.0, lidar_max_range_m=8.0)



# ---- static-world geometry for the validators' property tests ------------------------------

import math  # noqa: E402
from functools import cache  # noqa: E402

from hypothesis import strategies as st  # noqa: E402

from navguard.world import geometry  # noqa: E402
from navguard.world.presets import make_scenario  # noqa: E402

POSES = st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 1.0), st.floats(-math.pi, math.pi))
"""A pose as fractions of the room's width and depth, and a heading in radians."""
DISTANCES = st.one_of(st.just("max"), st.floats(1.0, 5000.0))
"""A Move distance in mm, or "max": the longest the validator under test allows."""


@cache
def scenario(world: str, seed: int):
    """A preset scenario (cached: hypothesis asks for the same ones many times)."""
    return make_scenario(world, seed)


@cache
def simulator(world: str, seed: int):
    """A camera-less simulator on a preset scenario (cached; the tests move its robot)."""
    from navguard.world.sim import Simulator

    return Simulator(scenario(world, seed), camera=False)


def in_contact(sc, x: float, y: float) -> bool:
    """Does the robot's disc at (x, y) touch a wall, a ball or the can?"""
    r = sc.robot_radius_m
    return geometry.wall_clearance(sc, x, y) < r or any(
        math.hypot(x - cx, y - cy) < r + cr for cx, cy, cr, _ in geometry.static_circles(sc))


def swept_collision(sc, x: float, y: float, theta: float, signed_m: float) -> bool:
    """Does the robot's disc, moved straight by ``signed_m``, touch a wall, ball or the can?"""
    r = sc.robot_radius_m
    ex, ey = x + signed_m * math.cos(theta), y + signed_m * math.sin(theta)
    if min(geometry.wall_clearance(sc, x, y), geometry.wall_clearance(sc, ex, ey)) < r:
        return True
    return any(geometry.segment_point_distance(x, y, ex, ey, cx, cy) < r + cr
               for cx, cy, cr, _ in geometry.static_circles(sc))
