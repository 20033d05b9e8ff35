"""Simulator.drive: the velocity-driven base that ros2-sim (and the rosbridge test server) run on."""

import math

import pytest

from navguard.world.presets import make_scenario
from navguard.world.sim import Simulator


@pytest.fixture
def sim():
    s = Simulator(make_scenario("free", 1), camera=False)
    yield s
    s.close()


def test_straight_and_turning(sim):
    p0 = sim.pose
    assert sim.drive(0.2, 0.0, 1.0) is None  # the free room's start faces 1.7 m of open floor
    p1 = sim.pose
    assert math.hypot(p1.x - p0.x, p1.y - p0.y) == pytest.approx(0.2, abs=1e-9)
    assert math.atan2(p1.y - p0.y, p1.x - p0.x) == pytest.approx(p0.theta, abs=1e-9)
    assert sim.drive(0.0, math.radians(90), 1.0) is None
    assert math.remainder(sim.pose.theta - p0.theta - math.pi / 2, 2 * math.pi) == pytest.approx(0, abs=1e-9)
    assert sim.time_s == pytest.approx(2.0)


def test_an_arc_ends_where_the_unicycle_model_says(sim):
    p0 = sim.pose
    v, w, t = 0.1, math.radians(30), 1.0
    sim.drive(v, w, t)
    r = v / w  # exact circular arc; sub-steps of 2 degrees stay within a millimetre of it
    ex = p0.x + r * (math.sin(p0.theta + w * t) - math.sin(p0.theta))
    ey = p0.y - r * (math.cos(p0.theta + w * t) - math.cos(p0.theta))
    assert math.hypot(sim.pose.x - ex, sim.pose.y - ey) < 1e-3


def test_a_wall_blocks_the_motion_like_a_bumper(sim):
    sim.set_robot_pose(sim.pose.x, sim.pose.y, sim.pose.theta + math.pi)  # the wall 0.3 m behind the start
    p0 = sim.pose
    hit = sim.drive(0.3, 0.0, 2.0)  # 0.6 m asked for
    assert hit is not None and hit.kind == "wall"
    moved = math.hypot(sim.pose.x - p0.x, sim.pose.y - p0.y)
    assert 0.15 < moved < 0.3  # it drove up to the wall and stopped there, without passing through
    assert sim.collision_log[-1]["during"] == "drive"


def test_negative_time_is_refused(sim):
    with pytest.raises(ValueError):
        sim.drive(0.1, 0.0, -0.1)
