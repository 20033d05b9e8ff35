"""Proofs of no contact, cheaper than the contact test itself (pure Python floats).

The simulator tests a lab bot against every shape at every sub-step (about 1 cm of travel) and
the robot likewise. Nearly always nothing is near. :class:`FreeSpace` proves that cheaply, and
the exact test of :mod:`navguard.world.contact` runs only where it cannot: it never changes
what is decided, only how often the full test is asked.

The proof for the static shapes (walls, can, balls) is a clearance: the distance from a circle
of radius ``r`` at an anchor point to the nearest static footprint (the floor-plane shadow of a
shape, ignoring height, which can only make it smaller). Distance to a convex footprint is
1-Lipschitz, so a mover that stays within ``clearance - SLACK_M`` of its anchor touches none of
them; once it leaves that disc a new anchor is taken where it is. Moving cylinders (the robot,
the lab-bot hulls) are tested directly, centre distance against the sum of radii. Every bound
keeps :data:`SLACK_M` in hand, many orders of magnitude above the rounding of the exact test.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from navguard.world.contact import Box, Cylinder, Shape, Sphere

SLACK_M = 1e-7
"""Margin kept by every proof (a tenth of a micrometre; rounding in the exact test is ~1e-16 m)."""


class Footprints:
    """The floor-plane footprints of shapes: rectangles (boxes) and circles (cylinders, spheres)."""

    def __init__(self, shapes: list[Shape]) -> None:
        self.rects: list[tuple[float, float, float, float]] = []
        self.circles: list[tuple[float, float, float]] = []
        self._grown: dict[float, list[tuple[float, float, float, float]]] = {}
        for s in shapes:
            if isinstance(s, Box):
                self.rects.append((s.x, s.y, s.hx, s.hy))
            elif isinstance(s, (Cylinder, Sphere)):
                self.circles.append((s.x, s.y, s.r))
            else:  # pragma: no cover - Shape has these three members
                raise TypeError(f"no footprint for {type(s).__name__}")

    def clearance(self, x: float, y: float, r: float) -> float:
        """A lower bound of the floor-plane gap between a circle (x, y, r) and every footprint
        (negative when one reaches the circle); +inf without footprints."""
        gap, hypot = math.inf, math.hypot
        for sx, sy, hx, hy in self.rects:  # min() and max() written out: the same floats, fewer calls
            dx, dy = abs(x - sx) - hx, abs(y - sy) - hy
            d = hypot(0.0 if dx < 0.0 else dx, 0.0 if dy < 0.0 else dy)
            if d < gap:
                gap = d
        for cx, cy, cr in self.circles:
            d = hypot(x - cx, y - cy) - cr
            if d < gap:
                gap = d
        return gap - r


    def travel(self, x: float, y: float, r: float, ux: float, uy: float) -> float:
        """A lower bound of how far a circle (x, y, r) can go along the unit direction (ux, uy)
        and keep more than :data:`SLACK_M` from every footprint (0 when it has not that now).

        A rectangle is grown to the box r + SLACK_M beyond each side (it holds every point
        closer than that), a circle by r + SLACK_M; the answer is the first entry into any."""
        grow, t = r + SLACK_M, math.inf
        boxes = self._grown.get(grow)
        if boxes is None:  # the grown boxes of one radius, kept (movers keep their radius)
            boxes = self._grown[grow] = [(sx - hx - grow, sx + hx + grow, sy - hy - grow, sy + hy + grow)
                                         for sx, sy, hx, hy in self.rects]
        for x0, x1, y0, y1 in boxes:
            d = _ray_box(x, y, ux, uy, x0, x1, y0, y1)
            if d < t:
                t = d
        for cx, cy, cr in self.circles:
            d = _ray_disc(x, y, ux, uy, cx, cy, cr + grow)
            if d < t:
                t = d
        return max(t - SLACK_M, 0.0)


def _ray_box(x: float, y: float, ux: float, uy: float, x0: float, x1: float, y0: float, y1: float) -> float:
    """Where the ray from (x, y) along (ux, uy) enters the box [x0, x1] x [y0, y1] (0 inside, inf never)."""
    lo, hi = _slab(x, ux, x0, x1, 0.0, math.inf)  # the slab test on x, then on y
    if lo > hi:
        return math.inf
    lo, hi = _slab(y, uy, y0, y1, lo, hi)
    return math.inf if lo > hi else lo


def _slab(p: float, u: float, a: float, b: float, lo: float, hi: float) -> tuple[float, float]:
    """The ray parameters [lo, hi] narrowed to those where p + t u lies in [a, b] (lo > hi: none);
    min() and max() written out, with the same floats."""
    if u == 0.0:
        return (math.inf, 0.0) if p < a or p > b else (lo, hi)
    t1, t2 = (a - p) / u, (b - p) / u
    near, far = (t2, t1) if t2 < t1 else (t1, t2)
    return (near if near > lo else lo), (far if far < hi else hi)


def _ray_disc(x: float, y: float, ux: float, uy: float, cx: float, cy: float, rad: float) -> float:
    """Where the ray from (x, y) along the unit (ux, uy) enters the disc (cx, cy, rad) (0 inside, inf never)."""
    fx, fy = x - cx, y - cy
    c = fx * fx + fy * fy - rad * rad
    if c <= 0.0:
        return 0.0
    b = fx * ux + fy * uy
    disc = b * b - c
    if disc < 0.0 or b >= 0.0:  # misses, or heads away from it
        return math.inf
    return max(-b - math.sqrt(disc), 0.0)


def footprint_clearance(x: float, y: float, r: float, shapes: list[Shape]) -> float:
    """:meth:`Footprints.clearance` of ``shapes``."""
    return Footprints(shapes).clearance(x, y, r)


class FreeSpace:
    """Per mover (by name), an anchor and its clearance from the static shapes."""

    def __init__(self, static: list[Shape]) -> None:
        self.static = Footprints(static)
        self._anchor: dict[str, tuple[float, float, float]] = {}

    def clear_of_static(self, name: str, x: float, y: float, r: float) -> bool:
        """True when a circle (x, y, r) surely touches no static shape (False: ask the exact test)."""
        anchor = self._anchor.get(name)
        if anchor is not None:
            ax, ay, clear = anchor
            if math.hypot(x - ax, y - ay) < clear - SLACK_M:
                return True
        clear = self.static.clearance(x, y, r)
        self._anchor[name] = (x, y, clear)
        return clear > SLACK_M

    def gap(self, name: str, x: float, y: float, r: float) -> float:
        """A lower bound of the clearance of the circle (x, y, r) from the static shapes: the
        anchor's clearance less the distance from it, while that keeps half of it; else the
        clearance itself, here, which becomes the new anchor."""
        anchor = self._anchor.get(name)
        if anchor is not None:
            ax, ay, clear = anchor
            bound = clear - math.hypot(x - ax, y - ay)
            if bound > 0.5 * clear:
                return bound
        clear = self.static.clearance(x, y, r)
        self._anchor[name] = (x, y, clear)
        return clear

    def forget(self) -> None:
        """Drop every anchor (the static shapes changed, or a reset)."""
        self._anchor.clear()


def circles_apart(x: float, y: float, r: float, others: list[tuple[float, float, float]]) -> bool:
    """True when the circle (x, y, r) surely touches none of ``others`` ((x, y, radius) each)."""
    for ox, oy, orad in others:
        if math.hypot(x - ox, y - oy) <= r + orad + SLACK_M:
            return False
    return True


class Mover(NamedTuple):
    """A circle that moves at most ``step`` metres a sub-step; with a unit direction (ux, uy), it
    moves on that straight line (by ``step`` a sub-step) for ``straight`` sub-steps at least."""

    name: str
    x: float
    y: float
    r: float
    step: float
    ux: float | None = None
    uy: float | None = None
    straight: int = 0


def free_run(movers: list[Mover], still: list[tuple[float, float, float]], static: FreeSpace, limit: int) -> int:
    """How many sub-steps (at most ``limit``) every mover surely makes without touching anything.

    ``movers`` move a sub-step at a time (a lab bot's hull), ``still`` circles (x, y, r) stay put
    meanwhile (the robot while it thinks), ``static`` holds the room's shapes (and the movers'
    anchors). A mover touches no static shape while its disc of reach stays clear of them, or
    while it runs straight short of the first footprint on its line; nor another circle while
    its disc of reach stays clear of the still circles and of every other mover's disc."""
    run, hypot = limit, math.hypot
    steps = [max(m.step, 0.0) for m in movers]
    for i, (name, x, y, r, _, ux, uy, straight) in enumerate(movers):
        step = steps[i]
        if step > 0.0:
            room = _steps_within(static.gap(name, x, y, r), step)
            if ux is not None and uy is not None and room < min(run, straight):
                room = max(room, min(straight, _steps_within(static.static.travel(x, y, r, ux, uy), step)))
            run = min(run, room)
            for ox, oy, orad in still:
                run = min(run, _steps_within(hypot(x - ox, y - oy) - r - orad, step))
        for j in range(i + 1, len(movers)):
            reach = step + steps[j]
            if reach > 0.0:
                o = movers[j]
                gap = hypot(x - o.x, y - o.y) - r - o.r
                left = gap - _TWO_SLACK  # _steps_within(gap, reach), its usual case written out
                k = (0 if left <= 0.0 else int(left / reach) if left < math.inf and reach < math.inf
                     else _steps_within(gap, reach))
                if k < run:
                    run = k
        if run <= 0:
            return 0
    return max(run, 0)


_TWO_SLACK = 2.0 * SLACK_M


def _steps_within(gap: float, step: float) -> int:
    """The number k of sub-steps of ``step`` metres with k * step < gap - SLACK_M (0 when none)."""
    room = gap - 2.0 * SLACK_M
    if room <= 0.0 or not math.isfinite(step):
        return 0
    if step <= 0.0 or not math.isfinite(room):
        return 2**31
    return int(room / step)
