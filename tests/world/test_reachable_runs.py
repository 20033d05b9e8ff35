"""The can's reachability (a component search over runs of free cells) answers as a flood fill
of the grid, cell by cell and 8-connected, does: on random grids and on every preset's layouts.
The preset layouts are the ones drawn before (a digest recorded from the flood fill's code, which
also ran every feasibility check on every draw)."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from navguard.world.geometry import _connected_to_goal, feasibility_problems, reachable
from navguard.world.presets import WORLD_NAMES, make_scenario


def flood(free: np.ndarray, goal: np.ndarray, sx: int, sy: int) -> bool:
    """Reference: grow the start cell one 8-connected ring at a time through free cells."""
    reached = np.zeros_like(free)
    reached[sx, sy] = True
    while True:
        if (reached & goal).any():
            return True
        grown = reached.copy()
        grown[1:, :] |= reached[:-1, :]
        grown[:-1, :] |= reached[1:, :]
        g2 = grown.copy()
        g2[:, 1:] |= grown[:, :-1]
        g2[:, :-1] |= grown[:, 1:]
        g2 &= free
        if (g2 == reached).all():
            return False
        reached = g2


@pytest.mark.parametrize("density", [0.3, 0.45, 0.55, 0.7])
def test_runs_agree_with_a_flood_fill_on_random_grids(density):
    rng = np.random.default_rng(int(density * 100))
    answers = set()
    for _ in range(150):
        free = rng.random((int(rng.integers(1, 25)), int(rng.integers(1, 25)))) < density
        goal = rng.random(free.shape) < 0.03
        cells = np.argwhere(free)
        if not len(cells):
            continue
        sx, sy = (int(v) for v in cells[int(rng.integers(len(cells)))])
        want = flood(free, goal, sx, sy)
        assert _connected_to_goal(free, goal, sx, sy) == want
        answers.add(want)
    assert answers == {True, False}  # both answers were exercised


def test_a_diagonal_step_connects_and_a_wall_separates():
    free = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]], bool)
    goal = np.zeros_like(free)
    goal[2, 2] = True
    assert _connected_to_goal(free, goal, 0, 0)
    free[1, 1] = False
    free[0, 1] = True
    assert not _connected_to_goal(free, goal, 0, 0)


@pytest.mark.parametrize("world", [w for w in WORLD_NAMES if w != "scenario2"])
def test_preset_layouts_stay_reachable(world):
    for seed in range(5):
        assert reachable(make_scenario(world, seed))


def test_preset_layouts_are_the_ones_drawn_before():
    h = hashlib.sha256()
    for world in WORLD_NAMES:
        for seed in range(30):
            h.update(make_scenario(world, seed).model_dump_json().encode())
    assert h.hexdigest() == "6c3110fd242734ffa2d106db5edcbc216ef92c59cc5a0a0163f66b1abb5c4d97"


def test_first_only_finds_a_problem_exactly_when_the_full_check_does():
    from navguard.world.presets import _draw
    from navguard.world.scenario import Room

    rng, verdicts = np.random.default_rng(0), set()
    for _ in range(200):
        sc = _draw(rng, "mixed", 0, Room(width_m=2.0, depth_m=2.0), 2, 2, 0.1)
        if sc is None:
            continue
        full, first = feasibility_problems(sc), feasibility_problems(sc, first_only=True)
        assert bool(full) == bool(first) and set(first) <= set(full)
        verdicts.add(bool(full))
    assert verdicts == {True, False}
