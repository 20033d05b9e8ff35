"""Analytic contacts between the robot, the lab bots and the room (pure Python floats).

Every shape that can touch another is an upright solid whose footprint is a circle or an
axis-aligned rectangle: the robot and the lab-bot hulls are vertical cylinders, the can a
cylinder, the walls boxes, the balls spheres. So whether two of them touch, and the direction
of the contact normal, has a closed form. The simulator decides every contact here, not with
MuJoCo's convex collider (an iterative GJK/EPA whose normals are approximate) and not with
numpy (whose small dot products go to the BLAS kernel the CPU selects): only IEEE-754 ``+ - * /``,
``math.sqrt`` and CPython's own ``math.hypot`` are used, so the same poses give the same
answer, bit for bit, on every x86-64 CPU (see ``docs/reproducibility.md``).

A contact means overlap or touch (a penetration depth of zero or more): a robot whose surface
reaches a wall's has hit it, so a backed-off robot always keeps a gap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from navguard.world.scenario import LABBOT_SIZE_M, Scenario

WALL_THICKNESS_M = 0.05
"""Thickness of the four walls (outside the room's ``[0, W] x [0, D]`` floor)."""
ROBOT_HEIGHT_M = 0.09
"""Height of the robot's body."""
ROBOT_Z_M = (0.01, ROBOT_HEIGHT_M)
"""Bottom and top of the robot's contact cylinder (it clears the floor by 10 mm)."""


@dataclass(frozen=True)
class Cylinder:
    """An upright cylinder: centre (x, y), radius, bottom and top z (metres)."""

    name: str
    x: float
    y: float
    r: float
    z0: float
    z1: float


@dataclass(frozen=True)
class Box:
    """An axis-aligned box: centre (x, y), half extents hx, hy, bottom and top z (metres)."""

    name: str
    x: float
    y: float
    hx: float
    hy: float
    z0: float
    z1: float


@dataclass(frozen=True)
class Sphere:
    """A sphere: centre (x, y, z) and radius (metres)."""

    name: str
    x: float
    y: float
    z: float
    r: float


Shape = Cylinder | Box | Sphere


@dataclass(frozen=True)
class Contact:
    """A contact of a moving cylinder with ``other``; ``nx, ny`` is the unit normal in the
    floor plane, pointing from ``other`` towards the moving cylinder."""

    other: str
    nx: float
    ny: float


def wall_boxes(scenario: Scenario) -> list[Box]:
    """The four walls (south, north, west, east) as boxes, exactly as the MJCF builds them."""
    W, D, H, T = scenario.room.width_m, scenario.room.depth_m, scenario.room.wall_height_m, WALL_THICKNESS_M
    return [Box("wall_south", W / 2, -T / 2, W / 2 + T, T / 2, 0.0, H),
            Box("wall_north", W / 2, D + T / 2, W / 2 + T, T / 2, 0.0, H),
            Box("wall_west", -T / 2, D / 2, T / 2, D / 2 + T, 0.0, H),
            Box("wall_east", W + T / 2, D / 2, T / 2, D / 2 + T, 0.0, H)]


def static_shapes(scenario: Scenario) -> list[Shape]:
    """Everything that never moves and can be touched, in a fixed order: walls, can, balls."""
    c = scenario.can
    out: list[Shape] = list(wall_boxes(scenario))
    out.append(Cylinder("can", c.x, c.y, c.radius_m, 0.0, c.height_m))
    out += [Sphere(b.name, b.x, b.y, b.radius_m, b.radius_m) for b in scenario.balls]
    return out


def labbot_height_m() -> float:
    """Height of a lab bot's contact hull (its box height)."""
    return LABBOT_SIZE_M[2]


def _unit(dx: float, dy: float) -> tuple[float, float]:
    d = math.hypot(dx, dy)
    return (1.0, 0.0) if d == 0.0 else (dx / d, dy / d)


def contact(mover: Cylinder, other: Shape) -> Contact | None:
    """The contact of the upright cylinder ``mover`` with ``other``, or None when they do not overlap."""
    if isinstance(other, Sphere):
        dx, dy = mover.x - other.x, mover.y - other.y
        dz = max(0.0, mover.z0 - other.z, other.z - mover.z1)
        dh = math.hypot(dx, dy)
        s = max(0.0, dh - mover.r)
        if s * s + dz * dz > other.r * other.r:
            return None
        nx, ny = _unit(dx, dy)
        return Contact(other.name, nx, ny)
    if mover.z1 < other.z0 or other.z1 < mover.z0:
        return None
    if isinstance(other, Cylinder):
        dx, dy = mover.x - other.x, mover.y - other.y
        if math.hypot(dx, dy) > mover.r + other.r:
            return None
        nx, ny = _unit(dx, dy)
        return Contact(other.name, nx, ny)
    qx = min(max(mover.x, other.x - other.hx), other.x + other.hx)
    qy = min(max(mover.y, other.y - other.hy), other.y + other.hy)
    dx, dy = mover.x - qx, mover.y - qy
    d = math.hypot(dx, dy)
    if d > mover.r:
        return None
    if d > 0.0:
        return Contact(other.name, dx / d, dy / d)
    # the centre is inside the box: push out along the axis of least penetration
    px, py = other.hx - abs(mover.x - other.x), other.hy - abs(mover.y - other.y)
    if px <= py:
        return Contact(other.name, 1.0 if mover.x >= other.x else -1.0, 0.0)
    return Contact(other.name, 0.0, 1.0 if mover.y >= other.y else -1.0)


def contacts(mover: Cylinder, others: list[Shape]) -> list[Contact]:
    """Every contact of ``mover`` with ``others``, in their order (a shape never touches itself)."""
    out = []
    for o in others:
        if o.name == mover.name:
            continue
        c = contact(mover, o)
        if c is not None:
            out.append(c)
    return out


def reflect(heading: float, nx: float, ny: float) -> float:
    """The heading after an elastic bounce off a surface with unit normal (nx, ny)."""
    vx, vy = math.cos(heading), math.sin(heading)
    k = 2.0 * (vx * nx + vy * ny)
    rx, ry = vx - k * nx, vy - k * ny
    return math.atan2(ry, rx) if math.hypot(rx, ry) > 1e-9 else heading + math.pi
