"""The proofs of no contact (world/clearance.py) never claim free space where the exact contact
test finds a contact: random circles against the room's shapes, and random walks through runs
of sub-steps that free_run allows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navguard.world.clearance import SLACK_M, Footprints, FreeSpace, Mover, circles_apart, free_run
from navguard.world.contact import Cylinder, contact, static_shapes
from navguard.world.presets import make_scenario


def _touches(x: float, y: float, r: float, shapes) -> bool:
    return any(contact(Cylinder("mover", x, y, r, 0.0, 0.2), s) is not None for s in shapes)


@pytest.mark.parametrize("seed", range(4))
def test_a_positive_clearance_means_no_contact_and_a_contact_means_none(seed):
    shapes = static_shapes(make_scenario("mixed", seed))
    prints, rng = Footprints(shapes), np.random.default_rng(seed)
    seen = set()
    for _ in range(3000):
        x, y, r = float(rng.uniform(-0.1, 2.1)), float(rng.uniform(-0.1, 2.1)), float(rng.uniform(0.02, 0.2))
        gap, touching = prints.clearance(x, y, r), _touches(x, y, r, shapes)
        if gap > SLACK_M:
            assert not touching, (x, y, r, gap)
        if touching:
            assert gap <= SLACK_M
        seen.add((gap > SLACK_M, touching))
    assert {(True, False), (False, True)} <= seen


def test_an_anchor_answers_no_contact_only_inside_its_clear_disc():
    shapes = static_shapes(make_scenario("static", 1))
    free, rng = FreeSpace(shapes), np.random.default_rng(1)
    x, y = 1.0, 1.0
    for _ in range(4000):  # a random walk in 5 mm steps: every "free" answer is checked exactly
        x = min(max(x + float(rng.uniform(-0.005, 0.005)), 0.05), 1.95)
        y = min(max(y + float(rng.uniform(-0.005, 0.005)), 0.05), 1.95)
        if free.clear_of_static("bot", x, y, 0.1):
            assert not _touches(x, y, 0.1, shapes)
        assert free.gap("bot", x, y, 0.1) <= Footprints(shapes).clearance(x, y, 0.1) + 1e-12


def test_circles_apart_is_false_at_touch_and_true_with_room():
    assert circles_apart(0.0, 0.0, 0.1, [(0.3, 0.0, 0.1)])
    assert not circles_apart(0.0, 0.0, 0.1, [(0.2, 0.0, 0.1)])
    assert not circles_apart(0.0, 0.0, 0.1, [(0.25, 0.0, 0.1), (0.1, 0.1, 0.05)])


@pytest.mark.parametrize("seed", range(3))
def test_no_walk_within_a_free_run_touches_anything(seed):
    shapes = static_shapes(make_scenario("mixed", seed))
    free, rng, runs = FreeSpace(shapes), np.random.default_rng(seed), []
    for _ in range(300):
        movers = [Mover(f"m{i}", float(rng.uniform(0.1, 1.9)), float(rng.uniform(0.1, 1.9)), 0.1,
                        float(rng.uniform(0.0, 0.02))) for i in range(3)]
        still = [(float(rng.uniform(0.1, 1.9)), float(rng.uniform(0.1, 1.9)), 0.09)]
        run = free_run(movers, still, free, 200)
        runs.append(run)
        pos = [[m.x, m.y] for m in movers]
        for _ in range(run):  # every mover goes its full step in a random direction each sub-step
            for m, p in zip(movers, pos):
                a = float(rng.uniform(0, 2 * math.pi))
                p[0], p[1] = p[0] + m.step * math.cos(a), p[1] + m.step * math.sin(a)
            for i, (m, p) in enumerate(zip(movers, pos)):
                r = m.r
                others = [Cylinder(f"o{j}", q[0], q[1], movers[j].r, 0.0, 0.2) for j, q in enumerate(pos) if j != i]
                others += [Cylinder("still", sx, sy, sr, 0.0, 0.2) for sx, sy, sr in still]
                assert not _touches(p[0], p[1], r, [*shapes, *others])
    assert max(runs) > 5 and min(runs) == 0  # long runs and refusals both happened


@pytest.mark.parametrize("seed", range(3))
def test_a_straight_run_goes_no_further_than_the_first_thing_on_its_line(seed):
    shapes = static_shapes(make_scenario("static", seed))
    free, rng, runs, longer = FreeSpace(shapes), np.random.default_rng(seed), [], 0
    for _ in range(400):
        x, y, a = float(rng.uniform(0.1, 1.9)), float(rng.uniform(0.1, 1.9)), float(rng.uniform(0, 2 * math.pi))
        step, ux, uy = 0.01, math.cos(a), math.sin(a)
        run = free_run([Mover("m", x, y, 0.1, step, ux, uy, 2**31)], [], free, 1000)
        disc_only = free_run([Mover("d", x, y, 0.1, step)], [], FreeSpace(shapes), 1000)
        assert run >= disc_only  # the line is a second proof, never a narrower one
        runs.append(run)
        longer += run > disc_only
        for _ in range(run):  # the float steps of a bouncing lab bot
            x, y = x + step * ux, y + step * uy
            assert not _touches(x, y, 0.1, shapes)
    assert max(runs) > 50 and min(runs) == 0 and longer > 100
