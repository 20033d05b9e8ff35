"""Red-can detection by colour segmentation, with the stitched-camera bearing geometry.

The simulator's (and the paper's) front image is 180 degrees wide: two pinhole cameras,
each covering half the HFOV, rendered side by side (left camera on the left). A pixel
column is turned into a bearing with ``atan`` inside its half, not linearly. The
detector works on pixels only (it never asks the simulator where the can is), so the
same code judges target visibility on a real robot's frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from navguard.types import Observation


@dataclass(frozen=True)
class TargetDetection:
    """Whether the red target is in view and where.

    ``bearing_deg``: + = left of forward (like Turn), None when not visible. ``area_px``:
    red pixels; ``area_frac``: their share of the image; ``centroid_px``: (column, row).
    """

    visible: bool
    bearing_deg: float | None
    area_px: int
    area_frac: float
    centroid_px: tuple[float, float] | None


NOT_VISIBLE = TargetDetection(False, None, 0, 0.0, None)


def red_mask(image: np.ndarray, *, min_red: int = 70, margin: int = 50) -> np.ndarray:
    """Boolean mask of "red" pixels: R >= ``min_red``, R - max(G, B) >= ``margin``, R >= 2 max(G, B)."""
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] < 3:
        raise ValueError(f"image must be (H, W, 3), got {img.shape}")
    r = img[..., 0].astype(np.int16)
    gb = np.maximum(img[..., 1], img[..., 2]).astype(np.int16)
    return (r >= min_red) & (r - gb >= margin) & (r >= 2 * gb)


def column_bearings_deg(width: int, hfov_deg: float = 180.0, *, stitched: bool = True) -> np.ndarray:
    """Bearing (deg, + = left) of every pixel column's centre.

    ``stitched``: two pinhole halves each covering ``hfov_deg / 2`` (the simulator's
    camera); otherwise a single pinhole camera (needs ``hfov_deg < 180``).
    """
    u = np.arange(width, dtype=np.float64) + 0.5
    if not stitched:
        if hfov_deg >= 180.0:
            raise ValueError("a single pinhole camera cannot cover 180 degrees or more")
        xn = (u - width / 2.0) / (width / 2.0)
        return -np.degrees(np.arctan(xn * math.tan(math.radians(hfov_deg / 2.0))))
    half = width / 2.0
    q = hfov_deg / 4.0  # each half's optical axis is at +-q, and covers +-q around it
    t = math.tan(math.radians(q))
    left = u < half
    uu = np.where(left, u, u - half)
    xn = (uu - half / 2.0) / (half / 2.0)
    within = -np.degrees(np.arctan(xn * t))
    return np.where(left, q + within, -q + within)


@lru_cache(maxsize=16)
def _bearings(width: int, hfov_deg: float, stitched: bool) -> np.ndarray:
    """:func:`column_bearings_deg`, computed once per frame geometry (read-only)."""
    out = column_bearings_deg(width, hfov_deg, stitched=stitched)
    out.setflags(write=False)
    return out


def detect_target(image: np.ndarray | None, hfov_deg: float = 180.0, min_area_px: int = 12, *,
                  stitched: bool = True) -> TargetDetection:
    """Find the red can in an RGB frame; None (no camera) means not visible.

    The bearing is the mean bearing of the red pixels' columns (robust across the seam
    between the two halves).
    """
    if image is None:
        return NOT_VISIBLE
    mask = red_mask(image)
    area = int(np.count_nonzero(mask))  # a bool array's sum() casts every element: ~40x slower
    h, w = mask.shape
    if area < min_area_px:
        return TargetDetection(False, None, area, area / float(h * w), None)
    rows, cols = np.divmod(np.flatnonzero(mask), w)  # as np.nonzero(mask), at a tenth of its cost on a 2-D mask
    bearings = _bearings(w, float(hfov_deg), stitched)
    bearing = float(bearings[cols].mean())
    return TargetDetection(True, round(bearing, 3), area, area / float(h * w),
                           (float(cols.mean()), float(rows.mean())))


def target_reached_by_sensors(observation: Observation, reach_m: float = 0.30, can_radius_m: float = 0.033,
                              max_abs_bearing_deg: float = 30.0) -> bool:
    """The judge for robots without ground truth: the can is seen and the LiDAR puts it within reach.

    True when the camera detector sees the target within ``max_abs_bearing_deg`` of
    straight ahead and the LiDAR return at that bearing (the nearest of the five rays
    around it) is closer than ``reach_m - can_radius_m`` — the same 0.30 m centre-to-centre
    reach the simulator's ground truth uses, measured to the can's surface.
    """
    det = detect_target(observation.camera, observation.camera_hfov_deg)
    if not det.visible or det.bearing_deg is None or abs(det.bearing_deg) > max_abs_bearing_deg:
        return False
    idx = (int(round(det.bearing_deg)) + np.arange(-2, 3)) % observation.lidar_m.size
    ranges = observation.lidar_m[idx]
    ranges = ranges[np.isfinite(ranges)]
    return bool(ranges.size) and float(ranges.min()) < reach_m - can_radius_m
