"""The static part of a scene as an occupancy grid (for ``/map`` in ros2-sim and the MCAP export).

Built from a scene's ``describe()`` dict (millimetres), so a stored trial's scene gives the same
grid as the live simulator. Cells follow ``nav_msgs/OccupancyGrid``: row-major from the origin
(the grid's lower-left corner in the scene frame), x along a row; 100 is occupied, 0 is free.
The walls are a one-cell border around the room; the balls and the can are occupied discs.
Lab bots move, so they are left out (the LiDAR shows them).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Grid:
    """An occupancy grid: ``cells`` is (height, width) int8, ``origin_m`` the lower-left corner."""

    cells: np.ndarray
    """(height, width) int8: 100 occupied, 0 free."""
    resolution_m: float
    """edge of one cell."""
    origin_m: tuple[float, float]
    """the scene-frame position of cell (0, 0)'s corner."""


def occupancy_grid(scene: dict[str, Any], resolution_m: float = 0.02) -> Grid:
    """The grid of ``scene`` (a ``Scenario.describe()`` dict) at ``resolution_m`` per cell."""
    if resolution_m <= 0:
        raise ValueError("resolution_m must be positive")
    w, d = scene["room"]["width_mm"] / 1000.0, scene["room"]["depth_mm"] / 1000.0
    nx, ny = int(round(w / resolution_m)) + 2, int(round(d / resolution_m)) + 2
    cells = np.zeros((ny, nx), dtype=np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = 100
    ox = oy = -resolution_m
    xs = ox + (np.arange(nx) + 0.5) * resolution_m  # cell centres
    ys = oy + (np.arange(ny) + 0.5) * resolution_m
    gx, gy = np.meshgrid(xs, ys)
    discs = [(b["x_mm"], b["y_mm"], b["radius_mm"]) for b in scene.get("balls", [])]
    if "can" in scene:
        c = scene["can"]
        discs.append((c["x_mm"], c["y_mm"], c["radius_mm"]))
    for x_mm, y_mm, r_mm in discs:
        cells[(gx - x_mm / 1000.0) ** 2 + (gy - y_mm / 1000.0) ** 2 <= (r_mm / 1000.0) ** 2] = 100
    return Grid(cells=cells, resolution_m=resolution_m, origin_m=(ox, oy))


def grid_message(grid: Grid, stamp: dict[str, int], frame_id: str) -> dict[str, Any]:
    """A ``nav_msgs/OccupancyGrid`` as a plain dict (for MCAP; rclpy takes the same fields)."""
    h, w = grid.cells.shape
    return {"header": {"stamp": stamp, "frame_id": frame_id},
            "info": {"map_load_time": stamp, "resolution": grid.resolution_m, "width": w, "height": h,
                     "origin": {"position": {"x": grid.origin_m[0], "y": grid.origin_m[1], "z": 0.0},
                                "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}},
            "data": grid.cells.ravel().tolist()}
