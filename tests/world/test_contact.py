"""The analytic contact model (world/contact.py): closed forms checked against brute force."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from navguard.world.contact import Box, Cylinder, Sphere, contact, reflect, static_shapes, wall_boxes
from navguard.world.presets import make_scenario

coord = st.floats(-1.0, 3.0, allow_nan=False)
radius = st.floats(0.01, 0.3, allow_nan=False)


def _box_gap(c: Cylinder, b: Box) -> float:
    """Distance from the cylinder's centre to the box's footprint, by sampling its boundary."""
    best = math.inf
    n = 400
    for i in range(n + 1):
        t = i / n
        for px, py in ((b.x - b.hx + 2 * b.hx * t, b.y - b.hy), (b.x - b.hx + 2 * b.hx * t, b.y + b.hy),
                       (b.x - b.hx, b.y - b.hy + 2 * b.hy * t), (b.x + b.hx, b.y - b.hy + 2 * b.hy * t)):
            best = min(best, math.hypot(c.x - px, c.y - py))
    inside = abs(c.x - b.x) <= b.hx and abs(c.y - b.y) <= b.hy
    return 0.0 if inside else best


@settings(max_examples=200, deadline=None)
@given(coord, coord, radius, coord, coord, st.floats(0.02, 1.0), st.floats(0.02, 1.0))
def test_cylinder_box_contact_matches_the_sampled_distance(x, y, r, bx, by, hx, hy):
    c, b = Cylinder("m", x, y, r, 0.0, 0.1), Box("b", bx, by, hx, hy, 0.0, 0.5)
    gap = _box_gap(c, b)
    hit = contact(c, b)
    if gap < r - 0.01:
        assert hit is not None
    if gap > r + 0.01:
        assert hit is None
    if hit is not None:
        assert math.isclose(math.hypot(hit.nx, hit.ny), 1.0, rel_tol=1e-12)
        # the normal points away from the box: a small step along it never gets closer
        assert _box_gap(Cylinder("m", x + 0.05 * hit.nx, y + 0.05 * hit.ny, r, 0.0, 0.1), b) >= gap - 1e-3


@settings(max_examples=200, deadline=None)
@given(coord, coord, radius, coord, coord, radius)
def test_cylinders_touch_exactly_when_their_circles_overlap(x, y, r, ox, oy, orad):
    hit = contact(Cylinder("m", x, y, r, 0.0, 0.1), Cylinder("o", ox, oy, orad, 0.0, 0.1))
    assert (hit is not None) == (math.hypot(x - ox, y - oy) <= r + orad)
    if hit is not None and (x, y) != (ox, oy):
        d = math.hypot(x - ox, y - oy)
        assert math.isclose(hit.nx, (x - ox) / d, abs_tol=1e-12) and math.isclose(hit.ny, (y - oy) / d, abs_tol=1e-12)


def test_a_ball_is_met_at_the_height_of_the_body_that_meets_it():
    ball = Sphere("ball_0", 1.0, 1.0, 0.1, 0.1)
    low = Cylinder("robot", 1.0 + 0.09 + 0.0996, 1.0, 0.09, 0.01, 0.09)  # top at 9 cm: ball radius there 99.5 mm
    tall = Cylinder("labbot_0", 1.0 + 0.09 + 0.0996, 1.0, 0.09, 0.0, 0.12)  # spans the ball's equator
    assert contact(low, ball) is None
    assert contact(tall, ball) is not None


def test_reflection_off_a_wall_mirrors_the_heading():
    assert math.isclose(reflect(math.radians(30), 0.0, -1.0), math.radians(-30), abs_tol=1e-12)
    assert math.isclose(abs(reflect(0.0, -1.0, 0.0)), math.pi, abs_tol=1e-12)


def test_walls_and_statics_follow_the_scenario():
    sc = make_scenario("mixed", 3)
    names = [s.name for s in static_shapes(sc)]
    assert names[:4] == [w.name for w in wall_boxes(sc)] and names[4] == "can"
    assert names[5:] == [b.name for b in sc.balls]
    south = wall_boxes(sc)[0]
    assert math.isclose(south.y + south.hy, 0.0, abs_tol=1e-12)  # inner face on the room's edge


def test_the_simulated_base_refuses_a_non_finite_velocity():
    import pytest

    from navguard.world.sim import Simulator

    with Simulator(make_scenario("free", 1), camera=False) as sim:
        before = sim.pose
        for v, w in ((math.nan, 0.0), (0.0, math.inf), (-math.inf, 0.0)):
            with pytest.raises(ValueError, match="finite"):
                sim.drive(v, w, 0.5)
        assert sim.pose == before
