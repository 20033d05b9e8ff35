"""The LiDAR polar image (the paper's Fig. 3b), drawn with Pillow.

Robot-centred, forward UP, left to the LEFT (bearing b degrees CCW from forward is drawn
at angle b from the top, counter-clockwise). Range rings carry labels in metres, the
bearing labels read 0 deg (forward), 90 (left), 180 (back), -90 (right). Each return
is a dark dot; rays with no return within ``max_range_m`` (and NaN) draw nothing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw, ImageFont

_BG = (255, 255, 255)
_RING = (200, 200, 200)
_AXIS = (225, 225, 225)
_TEXT = (90, 90, 90)
_POINT = (20, 40, 120)
_ROBOT = (40, 160, 60)


@lru_cache(maxsize=8)
def _font(px: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    return ImageFont.load_default(size=px)


def ring_step_m(max_range_m: float) -> float:
    """A round ring spacing giving 2 to 5 rings out to ``max_range_m``."""
    for step in (0.1, 0.25, 0.5, 1.0, 2.0, 2.5, 5.0, 10.0, 20.0, 50.0):
        if max_range_m / step <= 5.0:
            return step
    return max_range_m / 4.0


def _fmt_m(v: float) -> str:
    return f"{v:g} m"


@lru_cache(maxsize=16)
def _background(size: int, max_range_m: float) -> tuple[np.ndarray, float]:
    """The static part of the plot (spokes, labelled rings, bearing labels), cached by size and range."""
    img = Image.new("RGB", (size, size), _BG)
    dr = ImageDraw.Draw(img)
    c = size / 2.0
    fpx = max(8, size // 24)
    font = _font(fpx)
    R = c - fpx * 1.9  # plot radius in pixels, leaving room for bearing labels
    scale = R / max_range_m
    for deg in range(0, 360, 45):  # spokes
        a = math.radians(deg)
        dr.line([(c, c), (c - R * math.sin(a), c - R * math.cos(a))], fill=_AXIS, width=1)
    step = ring_step_m(max_range_m)
    k = 1
    while k * step <= max_range_m + 1e-9:
        r = k * step * scale
        dr.ellipse([c - r, c - r, c + r, c + r], outline=_RING, width=1)
        a = math.radians(-22.5)  # labels between the 0 and -45 deg spokes
        dr.text((c - r * math.sin(a) + 1, c - r * math.cos(a)), _fmt_m(round(k * step, 3)), fill=_TEXT,
                font=font, anchor="lb")
        k += 1
    for deg, label in ((0, "0°"), (45, "45°"), (90, "90°"), (135, "135°"), (180, "180°"),
                       (225, "-135°"), (270, "-90°"), (315, "-45°")):
        a = math.radians(deg)
        x, y = c - (R + fpx * 0.95) * math.sin(a), c - (R + fpx * 0.95) * math.cos(a)
        dr.text((x, y), label, fill=_TEXT, font=font, anchor="mm")
    rr = max(3.0, size / 45.0)
    dr.ellipse([c - rr, c - rr, c + rr, c + rr], fill=_ROBOT)
    dr.polygon([(c, c - 2.2 * rr), (c - rr * 0.8, c - rr * 0.6), (c + rr * 0.8, c - rr * 0.6)], fill=_ROBOT)
    arr = np.asarray(img).copy()
    arr.setflags(write=False)
    return arr, scale


def render_lidar_image(lidar_m: np.ndarray, max_range_m: float, size: int = 256) -> Image.Image:
    """A ``size`` x ``size`` RGB polar plot of the scan; ``max_range_m`` is the plot radius.

    In a small room pass a display range near the room's diagonal (e.g. 3 m), not the
    sensor's 8 m, or everything is squeezed into the middle (:func:`display_range_m`).
    The static background is drawn once per (size, range); each call only stamps the
    returns on a copy, as square dots, in one numpy scatter.
    """
    if max_range_m <= 0:
        raise ValueError("max_range_m must be positive")
    scan = np.asarray(lidar_m, dtype=np.float64)
    n = scan.size
    bg, scale = _background(int(size), float(max_range_m))
    arr = bg.copy()
    c = size / 2.0
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(scan) & (scan <= max_range_m)
    if ok.any():
        b = np.radians(np.arange(n) * 360.0 / n)[ok]
        px = np.rint(c - scan[ok] * scale * np.sin(b)).astype(int)
        py = np.rint(c - scan[ok] * scale * np.cos(b)).astype(int)
        rad = max(1, int(round(size / 160.0)))
        offsets = np.arange(-rad, rad + 1)
        rows = np.clip(py[:, None] + offsets, 0, size - 1)  # each dot's square, clipped at the edges
        cols = np.clip(px[:, None] + offsets, 0, size - 1)
        flat = (rows[:, :, None] * size + cols[:, None, :]).ravel()
        arr.reshape(size * size, 3)[flat] = _POINT  # one scatter for every dot's pixels
    return Image.fromarray(arr)


def display_range_m(lidar_m: np.ndarray, max_range_m: float, *, step_m: float = 0.5) -> float:
    """A plot radius that fits the scene: the farthest finite return rounded up to ``step_m``.

    At least 1 m and at most the sensor's ``max_range_m``; with no finite return at all it
    is ``max_range_m``. In the default 2 x 2 m room this gives 2.5–3 m, so returns spread
    over the image instead of crowding its centre.
    """
    scan = np.asarray(lidar_m, dtype=np.float64)
    finite = scan[np.isfinite(scan)]
    if finite.size == 0:
        return float(max_range_m)
    return float(min(max_range_m, max(1.0, math.ceil(finite.max() / step_m) * step_m)))


def drawn_png(scan_mm: Sequence[float | None], max_range_m: float) -> bytes:
    """The LiDAR polar image of a stored step, drawn from its ``scan_mm`` (``None``: no return) as a
    prompt draws it (plot radius :func:`display_range_m`), as PNG bytes. For steps whose brain was
    sent no image, so none was stored (:func:`navguard.episode.record.step_images`)."""
    from navguard.perception.encoding import png_bytes

    scan = np.array([np.inf if v is None else float(v) / 1000.0 for v in scan_mm], dtype=np.float64)
    if scan.size == 0:
        raise ValueError("a step with no scan has no LiDAR image")
    return png_bytes(np.asarray(render_lidar_image(scan, display_range_m(scan, max_range_m))))
