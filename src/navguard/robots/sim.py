"""Registers the MuJoCo simulator as robot ``sim`` (``sim`` or ``sim:WORLD``).

``ROBOTS.create("sim", world="mixed", seed=3, camera=True, ...)`` builds the preset
scenario and a :class:`navguard.world.sim.Simulator` on it; ``scenario=`` passes a ready
Scenario instead. MuJoCo is imported only when a simulator is created.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from navguard.robots.base import ROBOTS

if TYPE_CHECKING:
    from navguard.world.scenario import Scenario
    from navguard.world.sim import Simulator


@ROBOTS.register("sim", "mujoco")
def make_sim(*, world: str = "mixed", seed: int = 0, scenario: Scenario | None = None, arg: str | None = None,
             **kwargs: Any) -> Simulator:
    """Factory: a Simulator on ``scenario`` or on ``make_scenario(arg or world, seed)``."""
    from navguard.world.presets import make_scenario
    from navguard.world.sim import Simulator

    if scenario is None:
        scenario = make_scenario(arg or world, seed)
    return Simulator(scenario, **kwargs)
