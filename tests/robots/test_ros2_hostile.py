"""A robot never listens to a stranger: hostile JSON on the simulation topics, a second simulator on
the same ROS domain, and a simulator serving another world than the trial's.

Every participant stays on shared memory and localhost (tests/conftest.py) on a domain of its own
(ros2_sim_proc.next_domain); the hostile publisher is a node of the test's own.
"""

from __future__ import annotations

import time

import pytest

pytest.importorskip("rclpy", reason="needs ROS 2's rclpy (pip install 'navguard[ros2]')")

from ros2_sim_proc import FAST, FAST_SIM, SimProcess, next_domain  # noqa: E402

from navguard.errors import ConfigError, RobotError  # noqa: E402
from navguard.robots.ros2 import NodeThread, Ros2Robot, Ros2Settings, qos_profile  # noqa: E402
from navguard.types import Move  # noqa: E402

NESTED = "[" * 100_000


class Stranger:
    """A node that publishes strings on a topic (reliable, or latched like the scene)."""

    def __init__(self, domain: int, topic: str, qos: str = "reliable") -> None:
        from std_msgs.msg import String

        self._string = String
        self._ros = NodeThread("stranger", domain_id=domain)
        self._pub = self._ros.node.create_publisher(String, topic, qos_profile(qos))
        self._ros.start()

    def send(self, text: str, wait_for_readers_s: float = 10.0) -> None:
        deadline = time.monotonic() + wait_for_readers_s
        while self._pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.02)
        self._pub.publish(self._string(data=text))

    def close(self) -> None:
        self._ros.close()


def test_hostile_json_on_reset_leaves_the_sim_obeying_cmd_vel():
    """100,000 nested '[' (and other junk) on /navguard/reset: ros2-sim logs and drops them, and a
    Move sent afterwards still moves the base."""
    sim = SimProcess(*FAST_SIM)
    stranger = Stranger(sim.domain, "/navguard/reset")
    robot = None
    try:
        for junk in (NESTED, "[" * 1000, '{"world": "free", "world": "static"}', '{"seed": NaN}', "[]",
                     '{"world": "free", "seed": 1.5}'):
            stranger.send(junk)
        time.sleep(0.5)
        robot = Ros2Robot(Ros2Settings(domain_id=sim.domain, **FAST))
        ex = robot.execute(Move(distance_mm=100))
        assert ex.moved_m == pytest.approx(0.1, abs=0.015), ex
    finally:
        if robot is not None:
            robot.close()
        stranger.close()
        log = sim.stop()
    assert "RecursionError" not in log
    assert "reset request ignored: message of 100000 characters, more than 4096" in log, log
    assert "reset request ignored: JSON nested deeper than 32 levels" in log
    assert "reset request ignored: duplicate key 'world'" in log
    assert "reset request ignored: seed must be a whole number" in log
    assert log.count("reset request ignored") == 6


def test_hostile_json_on_scene_mid_trial_drops_it_and_fails_the_trial_with_a_reason(ros2_sim):
    """The same string on /navguard/scene while a robot runs: the message is dropped (the robot's
    executor keeps running) and, because a stranger now publishes its scene topic, the next command
    fails with that reason instead of the robot going deaf."""
    robot = Ros2Robot(Ros2Settings(domain_id=ros2_sim.domain, **FAST))
    stranger = Stranger(ros2_sim.domain, "/navguard/scene", "latched")
    try:
        stranger.send(NESTED)
        deadline = time.monotonic() + 5.0
        while not robot._ros.errors.counts and not robot._errors and time.monotonic() < deadline:
            time.sleep(0.05)
        assert any("nested deeper" in e for e in robot._errors), robot._errors
        assert robot._ros._thread is not None and robot._ros._thread.is_alive()
        with pytest.raises(RobotError, match="2 publishers on /navguard/scene"):
            robot.execute(Move(distance_mm=100))
        assert robot.latest_scan() is not None  # the sensors kept flowing all along
    finally:
        stranger.close()
        robot.close()


def test_two_sims_on_one_domain_fail_the_trial_with_a_reason():
    domain = next_domain()
    first = SimProcess(*FAST_SIM, world="free", seed=1, domain=domain)
    second = SimProcess(*FAST_SIM, world="mixed", seed=3, domain=domain)
    try:
        settings = Ros2Settings(domain_id=domain, sim_reset=True, **FAST)
        # the second sim is named, or (when both answer the reset first) the reset is refused: either way
        # the trial fails with a reason instead of mixing two simulators
        with pytest.raises(RobotError, match="publishers on /odom|publishers on /scan|second ros2-sim|"
                                             "sim_reset: no scene for world free seed 1"):
            robot = Ros2Robot(settings, world="free", seed=1)
            try:  # DDS discovery of the second sim may still be under way at the start: the commands of the
                # trial must notice it (a watchdog bound, well above discovery's few hundred ms)
                deadline = time.monotonic() + 15.0
                while time.monotonic() < deadline:
                    robot.execute(Move(distance_mm=50))
                    robot.observe()
            finally:
                robot.close()
    finally:
        second.stop()
        first.stop()


def test_a_sim_serving_another_world_is_an_error(ros2_sim):
    with pytest.raises(ConfigError, match="serves world free seed 1, but the trial is world static seed 1"):
        Ros2Robot(Ros2Settings(domain_id=ros2_sim.domain, **FAST), world="static", seed=1)
    robot = Ros2Robot(Ros2Settings(domain_id=ros2_sim.domain, **FAST), world="free", seed=1)  # the same: fine
    try:
        assert robot.describe()["served_by"] == "ros2-sim"
    finally:
        robot.close()
