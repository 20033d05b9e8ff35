"""The scan geometry, in one place: sectors of the 360-ray LiDAR, the robot's radius, and how a
scan looks after a turn or a move (pure functions on arrays; every layer below uses these).

Ray i is the bearing i degrees counter-clockwise from the robot's forward axis (REP 103).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from navguard.types import LIDAR_RAYS, Move, Observation, Stop, Turn

ROBOT_RADIUS_M = 0.09
"""The robot's footprint radius (m), the simulator's and every validator's."""

NAMED_SECTORS: dict[str, tuple[int, int]] = {"front": (-30, 30), "left": (31, 149), "rear": (150, 210),
                                             "right": (211, 329)}
"""Named sectors (inclusive signed bearings, degrees CCW from forward) for summaries."""


def sector_indices(centre_deg: float, half_deg: float) -> np.ndarray:
    """Ray indices of the whole-degree bearings within ``half_deg`` of ``centre_deg``."""
    half = int(math.floor(half_deg + 1e-9))
    return (int(round(centre_deg)) + np.arange(-half, half + 1)) % LIDAR_RAYS


def travel_sector(direction: str | int, half_deg: float) -> np.ndarray:
    """The sector around the direction of travel: ``forward``/+1 is bearing 0, ``backward``/-1 is 180."""
    if direction in ("forward", "backward"):
        centre = 0 if direction == "forward" else 180
    elif isinstance(direction, (int, float)) and not isinstance(direction, bool) and direction != 0:
        centre = 0 if direction > 0 else 180
    else:
        raise ValueError(f"direction must be 'forward', 'backward', +1 or -1, got {direction!r}")
    return sector_indices(centre, half_deg)


def sector_minima_mm(lidar_m: np.ndarray) -> dict[str, float | None]:
    """Minimum valid range (mm, one decimal) in each of :data:`NAMED_SECTORS`; None when nothing
    returned there. NaN and negative readings are ignored (validators are the ones that fail closed)."""
    ranges = np.asarray(lidar_m, dtype=np.float64)
    out: dict[str, float | None] = {}
    for name, (lo, hi) in NAMED_SECTORS.items():
        vals = ranges[np.arange(lo, hi + 1) % ranges.size]
        vals = vals[np.isfinite(vals) & (vals >= 0)]
        out[name] = round(float(vals.min()) * 1000.0, 1) if vals.size else None
    return out


def rotate_scan(observation: Observation, angle_deg: float) -> Observation:
    """The scan the robot would see after turning in place by ``angle_deg`` (CCW), static world.

    New bearing b looks where old bearing b + angle looked. A fractional angle takes the
    smaller of the two neighbouring whole-degree shifts (conservative; NaN propagates).
    """
    ranges = np.asarray(observation.lidar_m, dtype=np.float64)
    lo, hi = math.floor(angle_deg), math.ceil(angle_deg)
    shifted = np.minimum(np.roll(ranges, -lo), np.roll(ranges, -hi))
    return observation.replace(lidar_m=shifted)


def project_observation(observation: Observation, prior: Sequence[Move | Turn | Stop]) -> Observation:
    """The scan as it will look after ``prior`` commands of the same step have run.

    Used to validate the second command of a two-command action against the frame it will
    run in: a Turn rotates bearings (:func:`rotate_scan`), a Move by d shortens each ray by
    d·cos(bearing) (first-order: exact for a wall straight ahead, approximate elsewhere).
    With no prior commands the observation is returned unchanged.
    """
    seen = observation
    bearings = np.radians(np.arange(observation.lidar_m.size))
    for command in prior:
        if isinstance(command, Turn):
            seen = rotate_scan(seen, command.angle_deg)
        elif isinstance(command, Move):
            with np.errstate(invalid="ignore"):
                ranges = np.maximum(seen.lidar_m - command.signed_m * np.cos(bearings), 0.0)
            seen = seen.replace(lidar_m=ranges)
    return seen
