"""ros2-sim's own rules, in process and without timing: speed limits, hostile commands, the command
timeout, and scene resets (good, malformed and unknown)."""

import io
import math

import pytest

pytest.importorskip("rclpy", reason="needs ROS 2's rclpy (pip install 'navguard[ros2]')")

from geometry_msgs.msg import Twist  # noqa: E402
from ros2_sim_proc import next_domain  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from navguard.robots.ros2_sim import Ros2Sim, Ros2SimSettings  # noqa: E402


@pytest.fixture
def served():
    log = io.StringIO()
    sim = Ros2Sim(Ros2SimSettings(world="free", seed=1, image_hz=0, domain_id=next_domain()), log=log)
    yield sim, log
    sim.close()


def _twist(v, w):
    t = Twist()
    t.linear.x, t.angular.z = v, w
    return t


def test_commands_are_clamped_and_hostile_ones_stop_the_base(served):
    sim, _ = served
    sim._on_cmd(_twist(5.0, -10.0))
    t = sim._cmd_t
    assert sim.velocity(t) == pytest.approx((0.3, -math.radians(90)))
    for bad in (math.inf, -math.inf, math.nan):
        sim._on_cmd(_twist(bad, 0.0))
        assert sim.velocity(sim._cmd_t) == (0.0, 0.0)
        sim._on_cmd(_twist(0.1, bad))
        assert sim.velocity(sim._cmd_t) == (0.0, 0.0)


def test_the_command_timeout_stops_the_base_once_and_says_so(served):
    sim, log = served
    sim._on_cmd(_twist(0.2, 0.0))
    t = sim._cmd_t
    assert sim.velocity(t + 0.49) == (0.2, 0.0)  # within the 0.5 s timeout: still driving
    assert sim.velocity(t + 0.51) == (0.0, 0.0)
    assert sim.velocity(t + 5.0) == (0.0, 0.0) and sim.timeouts == 1
    assert "command timeout: no cmd_vel for 0.51 s (limit 0.5 s); stopping the base" in log.getvalue()
    sim._on_cmd(_twist(0.1, 0.0))  # a new command drives again
    assert sim.velocity(sim._cmd_t) == (0.1, 0.0)


def test_resets_rebuild_the_scene_and_bad_requests_are_refused(served):
    sim, log = served
    sim.sim.drive(0.2, 0.0, 1.0)
    moved = sim.sim.pose
    sim._on_reset(String(data='{"id": "a"}'))  # same world and seed: back to the start
    sim._apply_resets()
    start = sim.sim.scenario.robot_start
    assert (sim.sim.pose.x, sim.sim.pose.y) == pytest.approx((start.x, start.y)) != (moved.x, moved.y)
    sim._on_reset(String(data='{"world": "OF", "seed": 2, "id": "b"}'))
    sim._apply_resets()
    assert sim.scene == ("free", 2) and sim.describe()["ros2_sim"]["seed"] == 2
    sim._on_reset(String(data="not json"))
    sim._on_reset(String(data='{"world": "moon", "id": "c"}'))
    sim._on_reset(String(data='["a list"]'))
    sim._apply_resets()
    assert sim.scene == ("free", 2)
    text = log.getvalue()
    assert "scene reset to world free seed 2 (request 'b')" in text
    assert text.count("reset request ignored") == 2 and "refused" in text and "moon" in text
