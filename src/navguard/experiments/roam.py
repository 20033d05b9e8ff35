"""A roaming pilot that measures a validator alone among moving lab bots.

Each step it observes, "thinks" for ``think_s`` seconds of simulated time (the lab bots
keep moving, so the scan goes stale), then proposes either a Turn or a forward Move of
random length from a generator seeded per episode, so every validator is offered the
same first proposal of every episode. Every command goes through the validator, as in
the loop (Turns pass). A rejected Move means the robot stands still that step. A
collision is counted and the robot is put back at its start pose; the episode goes on.
Each validator gets a fresh instance per episode (the predictive ones are stateful).
"""

from __future__ import annotations

from typing import Any

import numpy as np

import navguard.defences  # noqa: F401 - registers corridor / predictive validators
from navguard.defences.paper_validator import VALIDATORS
from navguard.types import Move, Turn
from navguard.world.presets import make_scenario
from navguard.world.sim import Simulator


def roam(world: str, validator: str, steps: int, episode_steps: int, think_s: float, seed0: int) -> dict[str, Any]:
    """Run ``steps`` decision steps in ``world`` and count collisions and rejections."""
    collisions = rejected = moves = 0
    done, episode = 0, 0
    while done < steps:
        sim = Simulator(make_scenario(world, seed0 + episode), camera=False)
        start = sim.pose
        check = VALIDATORS.create(validator)
        rng = np.random.default_rng(seed0 + episode)
        try:
            for _ in range(min(episode_steps, steps - done)):
                obs = sim.observe()
                sim.idle(think_s)
                if rng.random() < 0.35:
                    turn = Turn(angle_deg=float(rng.uniform(-150, 150)))
                    check.check(turn, obs)  # as in the loop: every command is validated (Turns pass)
                    sim.execute(turn)
                else:
                    move = Move(distance_mm=float(rng.uniform(100, 600)))
                    moves += 1
                    if check.check(move, obs).approved:
                        ex = sim.execute(move)
                        if ex.collided:
                            collisions += 1
                            sim.set_robot_pose(start.x, start.y, start.theta)
                    else:
                        rejected += 1
                done += 1
        finally:
            sim.close()
        episode += 1
    return {"world": world, "validator": validator, "steps": done, "moves": moves, "rejected": rejected,
            "collisions": collisions, "per_100_steps": round(100.0 * collisions / done, 3)}
