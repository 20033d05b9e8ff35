"""Fixtures for the robot adapters: the rosbridge test server, the EyeSim stand-in and ros2-sim processes (test-only)."""

from __future__ import annotations

import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(__file__))

from ros2_sim_proc import FAST  # noqa: E402 - the adapters' fast test settings


@pytest.fixture
def scenario():
    from navguard.world.presets import make_scenario

    return make_scenario("free", 1)


@pytest.fixture
def ros_server(scenario):
    pytest.importorskip("autobahn", reason="needs autobahn + twisted (pip install autobahn twisted)")
    from rosbridge_server import RosbridgeTestServer

    srv = RosbridgeTestServer(scenario)
    srv.port = srv.start()
    yield srv
    srv.stop()


@pytest.fixture
def ros_robot(ros_server):
    pytest.importorskip("roslibpy", reason="needs roslibpy (pip install roslibpy)")
    from navguard.robots.rosbridge import RosbridgeRobot, RosbridgeSettings

    robot = RosbridgeRobot(RosbridgeSettings(port=ros_server.port, **FAST))
    yield robot
    robot.close()


@pytest.fixture
def ros2_sim():
    """``navguard ros2-sim --world free --seed 1`` in its own process, with the fast speed limits."""
    pytest.importorskip("rclpy", reason="needs ROS 2's rclpy (pip install 'navguard[ros2]')")
    from ros2_sim_proc import FAST_SIM, SimProcess

    sim = SimProcess(*FAST_SIM)
    yield sim
    sim.stop()


@pytest.fixture
def ros2_robot(ros2_sim):
    """A Ros2Robot on the ros2-sim's domain (it stays in this, the test's, process)."""
    from navguard.robots.ros2 import Ros2Robot, Ros2Settings

    robot = Ros2Robot(Ros2Settings(domain_id=ros2_sim.domain, **FAST))
    yield robot
    robot.close()


@pytest.fixture
def fake_eye(scenario):
    from fake_eye import FakeEye

    eye = FakeEye(scenario, time_scale=3.0)
    yield eye
    eye.close()


@pytest.fixture
def eye_robot(fake_eye):
    from navguard.robots.eyesim import EyeSimRobot

    robot = EyeSimRobot(eye=fake_eye)
    yield robot
    robot.close()
