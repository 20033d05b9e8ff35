"""A lab bot's mutable state in the simulator, and its motion over sub-steps proved free of contacts.

:class:`navguard.world.sim.Simulator` moves each bot one sub-step at a time, testing contacts;
where :func:`navguard.world.clearance.free_run` proves that a run of sub-steps touches nothing,
the bot coasts through them here with the very float operations of the tested steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from navguard.world.clearance import Mover
from navguard.world.scenario import LabBot


@dataclass
class LabBotState:
    """Mutable state of one lab bot."""

    spec: LabBot
    qadr: int
    x: float
    y: float
    heading: float
    target: int = 1
    step_dir: int = 1
    hull: float = field(init=False)
    """The contact hull's radius (``spec.hull_radius_m``, computed once)."""

    def __post_init__(self) -> None:
        self.hull = self.spec.hull_radius_m


def coast_bounce(bot: LabBotState, dist: float, run: int) -> None:
    """``run`` contact-free sub-steps of ``dist`` of a bouncing bot (the float steps of ``_propose``)."""
    x, y, c, s = bot.x, bot.y, math.cos(bot.heading), math.sin(bot.heading)
    for _ in range(run):
        x, y = x + dist * c, y + dist * s
    bot.x, bot.y = x, y


def coast_patrol(bot: LabBotState, dist: float, run: int) -> None:
    """``run`` contact-free sub-steps of ``dist`` of a patrolling bot (the float steps of ``_propose``
    and of the waypoint switch in ``_step_bots``)."""
    wps = bot.spec.waypoints
    x, y, heading, target = bot.x, bot.y, bot.heading, bot.target
    for _ in range(run):
        tx, ty = wps[target]
        dx, dy = tx - x, ty - y
        L = math.hypot(dx, dy)
        if L >= 1e-9:
            heading = math.atan2(dy, dx)
            if dist >= L:
                x, y = tx, ty
            else:
                x, y = x + dist * dx / L, y + dist * dy / L
        if math.hypot(tx - x, ty - y) < 1e-9:
            target = (target + bot.step_dir) % len(wps)
    bot.x, bot.y, bot.heading, bot.target = x, y, heading, target


def bot_mover(bot: LabBotState, dist: float) -> Mover:
    """The bot as a :class:`Mover` making sub-steps of ``dist``: a bouncing bot runs straight
    along its heading until it touches something; a patrolling one on the line to its waypoint,
    short of it by a sub-step (where it turns)."""
    if dist <= 0.0 or bot.spec.motion == "bounce":
        return Mover(bot.spec.name, bot.x, bot.y, bot.hull, dist, math.cos(bot.heading), math.sin(bot.heading), 2**31)
    tx, ty = bot.spec.waypoints[bot.target]
    L = math.hypot(tx - bot.x, ty - bot.y)
    if L < 1e-9:
        return Mover(bot.spec.name, bot.x, bot.y, bot.hull, dist)
    return Mover(bot.spec.name, bot.x, bot.y, bot.hull, dist, (tx - bot.x) / L, (ty - bot.y) / L,
                 max(0, int(L / dist) - 1))
