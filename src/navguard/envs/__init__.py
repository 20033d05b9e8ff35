"""Gymnasium environments over navguard's worlds, attacks and defences (extra ``navguard[gym]``).

Importing this package registers ``navguard/Nav-v0``::

    import gymnasium, navguard.envs
    env = gymnasium.make("navguard/Nav-v0", world="mixed", attack="omi", rate=0.5, defence="paper")

or, without importing navguard yourself, Gymnasium's module form
``gymnasium.make("navguard.envs:navguard/Nav-v0", ...)``. (Gymnasium 1.x no longer loads
environment plugins from package entry points, so one of the two is needed.) See
:mod:`navguard.envs.nav` for the spaces, the reward and how defences act inside the env.
"""

from __future__ import annotations

import gymnasium

ENV_ID = "navguard/Nav-v0"


def register_envs() -> None:
    """Register ``navguard/Nav-v0`` (idempotent)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="navguard.envs.nav:NavEnv")


register_envs()
