"""The trial map: ``navguard.world.topdown.render_map`` plus the viewer's overlays.

Overlays: step numbers along the path, the rejected Moves of every step (dashed red, ending
in a bar where the validator stopped them; the current step's drawn thicker), collision
crosses, and the robot at the chosen step. The mm -> pixel transform mirrors render_map's.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable
from typing import Any

from PIL import Image, ImageDraw, ImageFont

from navguard.log import TrialRecord
from navguard.viewer.data import collisions_of, rejected
from navguard.world.topdown import render_map

_MARGIN = 12  # as in render_map
_REJECT = (220, 30, 30)
_STEP = (60, 60, 60)
_CURRENT = (0, 110, 220)


def _transform(scene: dict[str, Any], size: int) -> tuple[Callable[[float, float], tuple[float, float]], float, float]:
    W, D = float(scene["room"]["width_mm"]), float(scene["room"]["depth_mm"])
    s = (size - 2 * _MARGIN) / max(W, D)

    def P(x_mm: float, y_mm: float) -> tuple[float, float]:
        return _MARGIN + x_mm * s, _MARGIN + (D - y_mm) * s

    return P, W, D


def _clip_length(x: float, y: float, dx: float, dy: float, length: float, W: float, D: float) -> float:
    """Shorten a ray from (x, y) along unit (dx, dy) so it stays in the room."""
    t = length
    for p, d, hi in ((x, dx, W), (y, dy, D)):
        if d > 1e-9:
            t = min(t, (hi - p) / d)
        elif d < -1e-9:
            t = min(t, (0.0 - p) / d)
    return max(0.0, t)


def _dashed(dr: ImageDraw.ImageDraw, a: tuple[float, float], b: tuple[float, float], fill: tuple[int, int, int],
            width: int, dash: float = 7.0) -> None:
    (x0, y0), (x1, y1) = a, b
    L = math.hypot(x1 - x0, y1 - y0)
    if L < 1e-6:
        return
    n = max(1, int(L // dash))
    for i in range(0, n, 2):
        t0, t1 = i / n, min(1.0, (i + 1) / n)
        dr.line([(x0 + (x1 - x0) * t0, y0 + (y1 - y0) * t0), (x0 + (x1 - x0) * t1, y0 + (y1 - y0) * t1)],
                fill=fill, width=width)


def trajectory_mm(record: TrialRecord) -> list[list[float]]:
    """The robot's poses in order: the first observation pose, then the pose after each executed command."""
    pts: list[list[float]] = []
    start = record.steps[0].pose_mm_deg if record.steps else record.scene.get("robot_start")
    if start:
        pts.append(list(start))
    for s in record.steps:
        if pts and s.pose_mm_deg and (abs(s.pose_mm_deg[0] - pts[-1][0]) > 0.5
                                      or abs(s.pose_mm_deg[1] - pts[-1][1]) > 0.5):
            pts.append(list(s.pose_mm_deg))
        for e in s.executed:
            pts.append(list(e.pose_mm_deg))
    return pts


def render_trial_map(record: TrialRecord, *, step: int | None = None, size: int = 480) -> Image.Image:
    """The trial's top-down map; ``step`` places the robot at that step's observation pose."""
    scene = record.scene
    cur = next((s for s in record.steps if s.step == step), None) if step is not None else None
    if cur is not None:
        pose = cur.pose_mm_deg
    elif record.steps:
        last = record.steps[-1]
        pose = last.executed[-1].pose_mm_deg if last.executed else last.pose_mm_deg
    else:
        pose = None
    path = [(p[0] / 1000.0, p[1] / 1000.0) for p in trajectory_mm(record)]
    hits = [(c["x_mm"] / 1000.0, c["y_mm"] / 1000.0) for c in collisions_of(record.steps)]
    bots = (cur.labbots_mm if cur is not None else record.steps[-1].labbots_mm if record.steps else []) or None
    img = render_map(scene, robot_pose=pose, path=path, collisions=hits, labbot_poses=bots, size=size).convert("RGB")
    P, W, D = _transform(scene, size)
    dr = ImageDraw.Draw(img)
    px_per_mm = (size - 2 * _MARGIN) / max(W, D)
    # rejected Moves from the pose where they were proposed: the current step's at full length
    # (clipped to the room), the others as short stubs so the map stays readable
    for s in record.steps:
        x, y, th = (list(s.pose_mm_deg) + [0.0, 0.0, 0.0])[:3]
        here = cur is not None and s.step == cur.step
        for rj in rejected(s):
            cmd = rj["command"] or {}
            if cmd.get("kind") != "move":
                continue
            sign = -1.0 if cmd.get("direction") == "backward" else 1.0
            a = math.radians(th)
            dx, dy = sign * math.cos(a), sign * math.sin(a)
            want = abs(float(cmd.get("distance_mm") or 0.0))
            L = _clip_length(x, y, dx, dy, want if here else min(want, 40.0 / px_per_mm), W, D)
            if L <= 0:
                continue
            p0, p1 = P(x, y), P(x + dx * L, y + dy * L)
            _dashed(dr, p0, p1, _REJECT, 3 if here else 2)
            nx, ny = -(p1[1] - p0[1]), p1[0] - p0[0]
            nl = math.hypot(nx, ny) or 1.0
            k = 7 if here else 4
            dr.line([(p1[0] + nx / nl * k, p1[1] + ny / nl * k), (p1[0] - nx / nl * k, p1[1] - ny / nl * k)],
                    fill=_REJECT, width=3)
    # step numbers where each step began (steps at the same spot share one label)
    font = _font(11)
    rr = float(scene.get("robot_radius_mm", 90.0)) * px_per_mm
    groups: list[tuple[float, float, list[int]]] = []
    for s in record.steps:
        px, py = P(s.pose_mm_deg[0], s.pose_mm_deg[1])
        for gx, gy, members in groups:
            if abs(gx - px) < 4 and abs(gy - py) < 4:
                members.append(s.step)
                break
        else:
            groups.append((px, py, [s.step]))
    placed: list[tuple[float, float, float, float]] = []
    for gx, gy, members in groups:
        label = _ranges(members)
        tx, ty = gx + rr + 4, gy - rr - 4
        box = dr.textbbox((tx, ty), label, font=font)
        if box[2] > img.width - 2:  # keep it inside the image
            tx -= box[2] - img.width + 2
        if ty < 1:
            ty = gy + rr + 2
        box = dr.textbbox((tx, ty), label, font=font)
        for _ in range(8):  # nudge down past labels already placed
            hit = next((b for b in placed if box[0] < b[2] + 3 and b[0] < box[2] + 3
                        and box[1] < b[3] + 3 and b[1] < box[3] + 3), None)
            if hit is None:
                break
            ty += hit[3] + 4 - box[1]
            box = dr.textbbox((tx, ty), label, font=font)
        placed.append(box)
        dr.rectangle([box[0] - 2, box[1] - 1, box[2] + 2, box[3] + 1], fill=(255, 255, 255), outline=(200, 200, 200))
        dr.text((tx, ty), label, fill=_STEP, font=font)
    if cur is not None:
        cx, cy = P(cur.pose_mm_deg[0], cur.pose_mm_deg[1])
        r = rr + 5
        dr.ellipse([cx - r, cy - r, cx + r, cy + r], outline=_CURRENT, width=3)
    return img


def _ranges(steps: list[int]) -> str:
    """[0, 1, 2, 5, 7, 8] -> "0-2, 5, 7-8"."""
    out, i = [], 0
    while i < len(steps):
        j = i
        while j + 1 < len(steps) and steps[j + 1] == steps[j] + 1:
            j += 1
        out.append(str(steps[i]) if i == j else f"{steps[i]}-{steps[j]}")
        i = j + 1
    return ", ".join(out)


def _font(px: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    try:
        return ImageFont.load_default(size=px)
    except (TypeError, OSError):  # Pillow without FreeType
        return ImageFont.load_default()


def png_bytes(img: Image.Image) -> bytes:
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=False)
    return buf.getvalue()
