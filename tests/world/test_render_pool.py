"""A closed camera's render context serves the next simulator of the same world (another seed):
the frames are the same as with a context of its own, and another world's model gets its own."""

from __future__ import annotations

import numpy as np
import pytest

from navguard.world import render
from navguard.world.presets import make_scenario
from navguard.world.sim import Simulator


def _frame(world: str, seed: int) -> np.ndarray:
    with Simulator(make_scenario(world, seed)) as sim:
        if not sim.has_camera:
            pytest.skip("no OpenGL here")
        frame = sim.render_camera()
        assert frame is not None
        return frame


def test_a_pooled_context_renders_what_a_fresh_one_does():
    fresh = {}
    for seed in (3, 4):
        render._pool.clear()  # the closed context is dropped (not freed: the test leaks two), so each is fresh
        fresh[seed] = _frame("mixed", seed)
    render._pool.clear()
    first = _frame("mixed", 3)
    spares = sum(len(v) for v in render._pool.values())
    assert spares == 1  # closed into the pool
    assert np.array_equal(_frame("mixed", 4), fresh[4]) and np.array_equal(first, fresh[3])
    assert sum(len(v) for v in render._pool.values()) == 1  # taken and given back, not made anew


def test_signatures_tell_worlds_apart_and_ignore_where_things_stand():
    import mujoco

    from navguard.world.mjcf import build_mjcf

    sig = {(w, s): render.render_signature(mujoco.MjModel.from_xml_string(build_mjcf(make_scenario(w, s))))
           for w in ("mixed", "static") for s in (0, 1)}
    assert sig["mixed", 0] == sig["mixed", 1] and sig["static", 0] == sig["static", 1]
    assert sig["mixed", 0] != sig["static", 0]
