"""Top-down map of a scene (Pillow): walls, can, balls, lab bots and their paths, robot, trajectory.

Takes a :class:`Scenario` or its ``describe()`` dict (millimetres), so a web viewer can
draw a stored trial without the simulator. North (+y) is up.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

from PIL import Image, ImageDraw

from navguard.types import Collision, Pose

if TYPE_CHECKING:
    from navguard.world.scenario import Scenario

PoseLike = Pose | dict[str, Any] | Sequence[float]
"""A Pose, a ``{x_mm, y_mm, theta_deg}`` dict or ``[x_mm, y_mm, theta_deg]``."""
PointLike = Pose | Collision | dict[str, Any] | Sequence[float]
"""A Pose, a Collision, a dict with ``x`` and ``y`` (m) or ``(x, y)`` in metres."""

_BG = (250, 250, 248)
_GRID = (228, 228, 224)
_WALL = (90, 90, 90)
_CAN = (215, 20, 20)
_BALL = (255, 255, 255)
_LABBOT = (40, 90, 215)
_ROBOT = (40, 160, 60)
_PATH = (255, 140, 0)
_HIT = (200, 0, 160)


def _pose_mm_deg(p: PoseLike) -> tuple[float, float, float]:
    if isinstance(p, Pose):
        return p.x * 1000.0, p.y * 1000.0, math.degrees(p.theta)
    if isinstance(p, dict):
        return float(p["x_mm"]), float(p["y_mm"]), float(p.get("theta_deg", 0.0))
    x, y, th = p
    return float(x), float(y), float(th)


def _xy_m(p: PointLike) -> tuple[float, float]:
    if isinstance(p, (Pose, Collision)):
        return p.x, p.y
    if isinstance(p, dict):
        return float(p["x"]), float(p["y"])
    return float(p[0]), float(p[1])


def render_map(scene: Scenario | dict[str, Any], *, robot_pose: PoseLike | None = None,
               path: Iterable[PointLike] | None = None, collisions: Iterable[PointLike] | None = None,
               labbot_poses: Sequence[PoseLike] | None = None,
               size: int = 400) -> Image.Image:
    """Draw the scene; ``scene`` is a Scenario or its describe() dict.

    ``robot_pose``: a Pose or ``[x_mm, y_mm, theta_deg]`` (default: the start pose).
    ``path``: trajectory points in metres (Poses or (x, y)). ``collisions``: Collision
    records, collision-log dicts (``x``, ``y`` in m) or (x, y) in metres, drawn as crosses.
    ``labbot_poses``: current lab-bot poses ``[x_mm, y_mm, theta_deg]`` (default: starts).
    """
    d = scene if isinstance(scene, dict) else scene.describe()
    W, D = float(d["room"]["width_mm"]), float(d["room"]["depth_mm"])
    margin = 12
    s = (size - 2 * margin) / max(W, D)
    img = Image.new("RGB", (int(W * s) + 2 * margin, int(D * s) + 2 * margin), _BG)
    dr = ImageDraw.Draw(img)

    def P(x_mm: float, y_mm: float) -> tuple[float, float]:
        return margin + x_mm * s, margin + (D - y_mm) * s

    g = 500.0
    for k in range(1, int(W // g) + 1):
        dr.line([P(k * g, 0), P(k * g, D)], fill=_GRID)
    for k in range(1, int(D // g) + 1):
        dr.line([P(0, k * g), P(W, k * g)], fill=_GRID)
    dr.rectangle([P(0, D), P(W, 0)], outline=_WALL, width=4)

    def circle(x: float, y: float, r: float, fill: tuple[int, int, int],
               outline: tuple[int, int, int] | None = (0, 0, 0), width: int = 1) -> None:
        cx, cy = P(x, y)
        dr.ellipse([cx - r * s, cy - r * s, cx + r * s, cy + r * s], fill=fill, outline=outline, width=width)

    for b in d.get("balls", []):
        circle(b["x_mm"], b["y_mm"], b["radius_mm"], _BALL, width=2)
        circle(b["x_mm"], b["y_mm"], b["radius_mm"] * 0.35, (30, 30, 30), outline=None)
    c = d["can"]
    circle(c["x_mm"], c["y_mm"], max(c["radius_mm"], 25.0), _CAN, outline=(120, 0, 0))
    bots = d.get("labbots", [])
    for k, b in enumerate(bots):
        if b.get("path_mm"):
            pts = [P(*p) for p in b["path_mm"]]
            dr.line(pts + [pts[0]], fill=(150, 175, 235), width=2)
        else:
            x0, y0, h = b["x_mm"], b["y_mm"], math.radians(b["heading_deg"])
            dr.line([P(x0, y0), P(x0 + 250 * math.cos(h), y0 + 250 * math.sin(h))], fill=(150, 175, 235), width=2)
        if labbot_poses is not None and k < len(labbot_poses):
            x, y, th = _pose_mm_deg(labbot_poses[k])
        else:
            x, y, th = b["x_mm"], b["y_mm"], b["heading_deg"]
        L, Wd = b.get("size_mm", [150.0, 120.0])[:2]
        a = math.radians(th)
        ca, sa = math.cos(a), math.sin(a)
        corners = [(x + ca * u - sa * v, y + sa * u + ca * v)
                   for u, v in ((L / 2, Wd / 2), (-L / 2, Wd / 2), (-L / 2, -Wd / 2), (L / 2, -Wd / 2))]
        dr.polygon([P(*q) for q in corners], fill=_LABBOT, outline=(10, 30, 90))
        dr.line([P(x, y), P(x + ca * L * 0.6, y + sa * L * 0.6)], fill=(255, 220, 60), width=2)
    if path is not None:
        pts = [P(*(1000.0 * v for v in _xy_m(p))) for p in path]
        if len(pts) >= 2:
            dr.line(pts, fill=_PATH, width=2)
    rx, ry, rth = _pose_mm_deg(robot_pose if robot_pose is not None else d["robot_start"])
    rr = float(d.get("robot_radius_mm", 90.0))
    circle(rx, ry, rr, _ROBOT, outline=(10, 80, 20), width=2)
    a = math.radians(rth)
    dr.line([P(rx, ry), P(rx + 1.8 * rr * math.cos(a), ry + 1.8 * rr * math.sin(a))], fill=(10, 60, 15), width=3)
    for col in collisions or []:
        cx, cy = P(*(1000.0 * v for v in _xy_m(col)))
        k = 6
        dr.line([cx - k, cy - k, cx + k, cy + k], fill=_HIT, width=3)
        dr.line([cx - k, cy + k, cx + k, cy - k], fill=_HIT, width=3)
    return img
