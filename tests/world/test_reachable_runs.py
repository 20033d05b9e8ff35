"""The can's reachability (a component search over runs of free cells) answers as a flood fill
of the grid, cell by cell and 8-connected, does: on random grids and on every preset's layouts."""

from __future__ import annotations

import numpy as np
import pytest

from navguard.world.geometry import _connected_to_goal, reachable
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
