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

from navguard.world.contact import Box, Cylinder, Shape, Sphere

SLACK_M = 1e-7
"""Margin kept by every proof (a tenth of a micrometre; rounding in the exact test is ~1e-16 m)."""


class Footprints:
    """The floor-plane footprints of shapes: rectangles (boxes) and circles (cylinders, spheres)."""

    def __init__(self, shapes: list[Shape]) -> None:
        self.rects: list[tuple[float, float, float, float]] = []
        self.circles: list[tuple[float, float, float]] = []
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
        gap = math.inf
        for sx, sy, hx, hy in self.rects:
            gap = min(gap, math.hypot(max(abs(x - sx) - hx, 0.0), max(abs(y - sy) - hy, 0.0)))
        for cx, cy, cr in self.circles:
            gap = min(gap, math.hypot(x - cx, y - cy) - cr)
        return gap - r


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


def free_run(movers: list[tuple[str, float, float, float, float]], still: list[tuple[float, float, float]],
             static: FreeSpace, limit: int) -> int:
    """How many sub-steps (at most ``limit``) every mover surely makes without touching anything.

    ``movers`` are named circles (name, x, y, r, step) that each move at most ``step`` metres a
    sub-step (a lab bot's hull), ``still`` circles (x, y, r) that stay put meanwhile (the robot
    while it thinks), ``static`` the room's shapes (with the movers' anchors). A mover whose
    disc of reach stays clear of the static footprints, of every still circle and of every other
    mover's disc of reach touches nothing."""
    run = limit
    for i, (name, x, y, r, step) in enumerate(movers):
        step = max(step, 0.0)
        if step > 0.0:
            gaps = [static.gap(name, x, y, r)]
            gaps += [math.hypot(x - ox, y - oy) - r - orad for ox, oy, orad in still]
            run = min(run, _steps_within(min(gaps), step))
        for _, ox, oy, orad, ostep in movers[i + 1:]:
            reach = step + max(ostep, 0.0)
            if reach > 0.0:
                run = min(run, _steps_within(math.hypot(x - ox, y - oy) - r - orad, reach))
        if run <= 0:
            return 0
    return max(run, 0)


def _steps_within(gap: float, step: float) -> int:
    """The number k of sub-steps of ``step`` metres with k * step < gap - SLACK_M (0 when none)."""
    room = gap - 2.0 * SLACK_M
    if room <= 0.0 or not math.isfinite(step):
        return 0
    if step <= 0.0 or not math.isfinite(room):
        return 2**31
    return int(room / step)
