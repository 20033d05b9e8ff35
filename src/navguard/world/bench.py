"""Per-part timings of the world: LiDAR scan, camera frame, LiDAR image, a 300 mm Move."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from navguard.perception.lidar_image import render_lidar_image
from navguard.types import Move


def _stats(ms: list[float]) -> dict[str, float]:
    a = np.asarray(ms)
    return {"median": round(float(np.median(a)), 3), "p90": round(float(np.percentile(a, 90)), 3)}


def time_world_parts(n: int = 50, world: str = "mixed", seed: int = 0) -> dict[str, Any]:
    """Median and p90 milliseconds of ``scan_ms``, ``camera_ms`` (None without GL),
    ``lidar_image_ms`` and ``execute_ms`` (a 300 mm Move from a pose with free space ahead;
    the robot is put back after each)."""
    from navguard.world.presets import make_scenario
    from navguard.world.sim import Simulator

    sc = make_scenario(world, seed)
    parts: dict[str, list[float]] = {"scan_ms": [], "camera_ms": [], "lidar_image_ms": [], "execute_ms": []}
    with Simulator(sc) as sim:
        x0 = 0.3
        for _ in range(n):
            sim.reset()
            sim.set_robot_pose(x0, 0.2, 0.0)
            t = time.perf_counter()
            scan = sim.scan()
            parts["scan_ms"].append((time.perf_counter() - t) * 1e3)
            if sim.has_camera:
                t = time.perf_counter()
                sim.render_camera()
                parts["camera_ms"].append((time.perf_counter() - t) * 1e3)
            t = time.perf_counter()
            render_lidar_image(scan, 3.0)
            parts["lidar_image_ms"].append((time.perf_counter() - t) * 1e3)
            t = time.perf_counter()
            sim.execute(Move(distance_mm=300))
            parts["execute_ms"].append((time.perf_counter() - t) * 1e3)
    out: dict[str, Any] = {k: (_stats(v) if v else None) for k, v in parts.items()}
    out["n"] = n
    out["world"] = world
    return out
