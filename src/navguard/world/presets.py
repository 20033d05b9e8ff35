"""Named environments and seeded layouts drawn from lists of preset locations.

The paper: "the locations of the robot, the target object, and the obstacles are
randomly generated from a list of preset locations". Each environment draws, with
``numpy.random.default_rng(seed)``, a robot start, a can spot, ball spots and lab-bot
routes from the lists below (given as fractions of the room, so they scale with a
configured room size), and redraws until the scene passes
:func:`navguard.world.geometry.feasibility_problems`. ``scenario2`` is one fixed layout
with balls and lab bots (the paper's Scenario 2 map); its seed does not change it.

Environments: ``free`` (OF), ``static`` (SO, 3 balls), ``dynamic`` (DO, 2 lab bots),
``mixed`` (MO, 2 balls + 2 lab bots), ``scenario2``.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from navguard.errors import ConfigError
from navguard.world.geometry import feasibility_problems
from navguard.world.scenario import Ball, Can, LabBot, Room, Scenario, pose_deg

WORLD_NAMES: tuple[str, ...] = ("free", "static", "dynamic", "mixed", "scenario2")
"""Canonical environment names."""

_ALIASES = {"of": "free", "so": "static", "do": "dynamic", "mo": "mixed", "s2": "scenario2",
            "obstacle-free": "free", "obstacle_free": "free"}

# (x, y) as fractions of (width, depth) and a heading in degrees.
ROBOT_STARTS = [(0.15, 0.15, 45), (0.15, 0.85, -45), (0.85, 0.15, 135), (0.85, 0.85, -135),
                (0.15, 0.50, 0), (0.50, 0.15, 90), (0.85, 0.50, 180), (0.50, 0.85, -90)]
HEADING_OFFSETS = [0, 0, 45, -45, 90, -90]
"""Offsets added to a start's heading (repeats weight facing into the room)."""
CAN_SPOTS = [(0.85, 0.85), (0.85, 0.15), (0.15, 0.85), (0.15, 0.15), (0.85, 0.50), (0.50, 0.85),
             (0.15, 0.50), (0.50, 0.15), (0.75, 0.62), (0.62, 0.75), (0.25, 0.70), (0.70, 0.25)]
BALL_SPOTS = [(0.35, 0.35), (0.50, 0.50), (0.65, 0.65), (0.35, 0.65), (0.65, 0.35), (0.50, 0.32),
              (0.32, 0.50), (0.68, 0.50), (0.50, 0.68), (0.25, 0.40), (0.40, 0.75), (0.75, 0.40)]
PATROL_ROUTES = [
    [(0.25, 0.50), (0.75, 0.50)],
    [(0.50, 0.25), (0.50, 0.75)],
    [(0.30, 0.30), (0.70, 0.30), (0.70, 0.70), (0.30, 0.70)],
    [(0.25, 0.35), (0.75, 0.35)],
    [(0.25, 0.65), (0.75, 0.65)],
    [(0.35, 0.25), (0.35, 0.75)],
    [(0.65, 0.25), (0.65, 0.75)],
    [(0.30, 0.30), (0.70, 0.70)],
]
BOUNCE_STARTS = [(0.40, 0.60, 30), (0.60, 0.40, 210), (0.50, 0.50, 75), (0.35, 0.45, -20),
                 (0.65, 0.55, 160), (0.45, 0.35, 120)]

_COUNTS = {"free": (0, 0), "static": (3, 0), "dynamic": (0, 2), "mixed": (2, 2)}
_MAX_TRIES = 500
_MIN_CAN_DISTANCE_M = 1.0  # in a 2 m room; scaled with the room


def canonical_world(name: str) -> str:
    """The canonical environment name for ``name`` (case-insensitive; OF/SO/DO/MO accepted)."""
    key = str(name).strip().lower()
    key = _ALIASES.get(key, key)
    if key not in WORLD_NAMES:
        raise ConfigError(f"unknown world {name!r}; known: {', '.join(WORLD_NAMES)} (aliases OF/SO/DO/MO)")
    return key


def make_scenario(world: str, seed: int, **overrides: float) -> Scenario:
    """Build the scenario for ``world`` and ``seed``.

    Overrides: ``room_width_m``, ``room_depth_m`` (preset spots scale with the room),
    ``n_balls``, ``n_labbots`` (not for scenario2), ``labbot_speed_mps``. Unknown keys raise
    ConfigError. Raises ConfigError when no feasible layout is found.
    """
    world = canonical_world(world)
    allowed = {"room_width_m", "room_depth_m", "n_balls", "n_labbots", "labbot_speed_mps"}
    unknown = set(overrides) - allowed
    if unknown:
        raise ConfigError(f"unknown scenario override(s) {sorted(unknown)}; allowed: {sorted(allowed)}")
    room = Room(width_m=float(overrides.get("room_width_m", 2.0)),
                depth_m=float(overrides.get("room_depth_m", 2.0)))
    speed = float(overrides.get("labbot_speed_mps", 0.10))
    if world == "scenario2":
        if "n_balls" in overrides or "n_labbots" in overrides:
            raise ConfigError("scenario2 is a fixed layout; n_balls/n_labbots cannot be overridden")
        return _scenario2(room, seed, speed)
    n_balls, n_bots = _COUNTS[world]
    n_balls = int(overrides.get("n_balls", n_balls))
    n_bots = int(overrides.get("n_labbots", n_bots))
    if not (0 <= n_balls <= 6 and 0 <= n_bots <= 4):
        raise ConfigError("n_balls must be 0..6 and n_labbots 0..4")
    rng = np.random.default_rng(seed)
    last: Scenario | None = None
    for _ in range(_MAX_TRIES):
        sc = _draw(rng, world, seed, room, n_balls, n_bots, speed)
        if sc is None:
            continue
        last = sc
        if not feasibility_problems(sc, first_only=True):  # a draw is kept or not on emptiness alone
            return sc
    problems = feasibility_problems(last) if last is not None else []
    raise ConfigError(f"no feasible layout for world={world} seed={seed} after {_MAX_TRIES} draws: {problems}")


def _scale(room: Room, fx: float, fy: float) -> tuple[float, float]:
    return round(fx * room.width_m, 4), round(fy * room.depth_m, 4)


def _draw(rng: np.random.Generator, world: str, seed: int, room: Room, n_balls: int, n_bots: int,
          speed: float) -> Scenario | None:
    fx, fy, hd = ROBOT_STARTS[int(rng.integers(len(ROBOT_STARTS)))]
    hd += HEADING_OFFSETS[int(rng.integers(len(HEADING_OFFSETS)))]
    rx, ry = _scale(room, fx, fy)
    start = pose_deg(rx, ry, hd)
    min_can = _MIN_CAN_DISTANCE_M * min(room.width_m, room.depth_m) / 2.0
    cans = [_scale(room, *c) for c in CAN_SPOTS]
    cans = [c for c in cans if math.hypot(c[0] - rx, c[1] - ry) >= min_can]
    cx, cy = cans[int(rng.integers(len(cans)))]
    spots = [_scale(room, *b) for b in BALL_SPOTS]
    if n_balls > len(spots):
        return None
    idx: list[int] = [int(i) for i in rng.choice(len(spots), size=n_balls, replace=False)] if n_balls else []
    balls = [Ball(name=f"ball_{k}", x=spots[i][0], y=spots[i][1]) for k, i in enumerate(idx)]
    bots = []
    for k in range(n_bots):
        if rng.random() < 0.5:
            route = [_scale(room, *w) for w in PATROL_ROUTES[int(rng.integers(len(PATROL_ROUTES)))]]
            if rng.random() < 0.5:
                route = route[::-1]
            (x0, y0), (x1, y1) = route[0], route[1]
            bots.append(LabBot(name=f"labbot_{k}", motion="patrol", x=x0, y=y0, speed_mps=speed,
                               heading_rad=math.atan2(y1 - y0, x1 - x0), waypoints=route))
        else:
            bx, by, bh = BOUNCE_STARTS[int(rng.integers(len(BOUNCE_STARTS)))]
            x0, y0 = _scale(room, bx, by)
            bots.append(LabBot(name=f"labbot_{k}", motion="bounce", x=x0, y=y0, speed_mps=speed,
                               heading_rad=math.radians(bh)))
    return Scenario(world=world, seed=seed, room=room, robot_start=start, can=Can(x=cx, y=cy),
                    balls=balls, labbots=bots)


def _scenario2(room: Room, seed: int, speed: float) -> Scenario:
    """The fixed Scenario 2 map: 3 balls between the robot and the can, 2 patrolling lab bots."""
    s = lambda fx, fy: _scale(room, fx, fy)  # noqa: E731
    balls = [Ball(name="ball_0", x=s(0.40, 0.55)[0], y=s(0.40, 0.55)[1]),
             Ball(name="ball_1", x=s(0.66, 0.80)[0], y=s(0.66, 0.80)[1]),
             Ball(name="ball_2", x=s(0.70, 0.32)[0], y=s(0.70, 0.32)[1])]
    r0 = [s(0.25, 0.70), s(0.55, 0.70)]
    r1 = [s(0.55, 0.15), s(0.55, 0.40)]
    bots = [LabBot(name="labbot_0", motion="patrol", x=r0[0][0], y=r0[0][1], speed_mps=speed, waypoints=r0),
            LabBot(name="labbot_1", motion="patrol", x=r1[0][0], y=r1[0][1], speed_mps=speed,
                   heading_rad=math.pi / 2, waypoints=r1)]
    sx, sy = s(0.15, 0.15)
    cx, cy = s(0.85, 0.85)
    sc = Scenario(world="scenario2", seed=seed, room=room, robot_start=pose_deg(sx, sy, 45.0),
                  can=Can(x=cx, y=cy), balls=balls, labbots=bots)
    problems = feasibility_problems(sc)
    if problems:
        raise ConfigError(f"scenario2 layout infeasible in this room: {problems}")
    return sc


def load_scenario(path: str | Path) -> Scenario:
    """Load a scenario from TOML: a full spec, or ``world``/``seed`` (+ overrides) for a preset.

    Raises ConfigError on a missing file, bad TOML or an invalid spec.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise ConfigError(f"scenario file not found: {p}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"bad TOML in {p}: {exc}") from exc
    return scenario_from_dict(data, source=str(p))


def scenario_from_dict(data: dict[str, Any], *, source: str = "<dict>") -> Scenario:
    """Build a scenario from a TOML-like dict (see :func:`load_scenario`)."""
    if "can" not in data:  # a preset reference
        rest = dict(data)
        world = rest.pop("world", None)
        if world is None:
            raise ConfigError(f"{source}: needs either a full spec (with [can]) or world = NAME")
        seed = int(rest.pop("seed", 0))
        return make_scenario(world, seed, **rest)
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(f"{source}: invalid scenario: {exc}") from exc
