"""One conformance suite over every Robot implementation.

sim (MuJoCo, in process), rosbridge (against the test server over a real websocket),
eyesim (RoBIOS stand-in) and ros2 (rclpy, against ``navguard ros2-sim`` in another process,
over real DDS on shared memory). Stated tolerances: Move within 15 mm, Turn within 3 degrees
(real adapters run in closed loop on odometry; the simulator is exact to its sub-step).
"""

import math

import numpy as np
import pytest

from navguard.errors import RobotError
from navguard.robots.base import Robot
from navguard.types import LIDAR_RAYS, Move, Observation, Turn

MOVE_TOL_M = 0.015
TURN_TOL_RAD = math.radians(3.0)
KINDS = ["sim", "rosbridge", "eyesim", "ros2"]
ADAPTER_FIXTURE = {"rosbridge": "ros_robot", "eyesim": "eye_robot", "ros2": "ros2_robot"}


@pytest.fixture(params=KINDS)
def kind(request):
    return request.param


@pytest.fixture
def robot(kind, request, scenario):
    if kind == "sim":
        from navguard.world.sim import Simulator

        r = Simulator(scenario, camera=True)
        yield r
        r.close()
    else:
        yield request.getfixturevalue(ADAPTER_FIXTURE[kind])


def test_is_a_robot_and_observes_in_our_units(robot):
    assert isinstance(robot, Robot)
    obs = robot.observe()
    assert isinstance(obs, Observation)
    assert obs.lidar_m.shape == (LIDAR_RAYS,) and obs.lidar_m.dtype == np.float64
    finite = obs.lidar_m[np.isfinite(obs.lidar_m)]
    assert finite.size > 300 and (finite > 0).all() and (finite <= obs.lidar_max_range_m).all()
    assert obs.camera is not None and obs.camera.shape == (240, 320, 3) and obs.camera.dtype == np.uint8
    assert -math.pi < obs.pose.theta <= math.pi
    # the free room (2 m x 2 m) seen from its start: the front wall is 0.3 m away, the sides 1.7 m
    assert obs.lidar_m[0] == pytest.approx(1.7, abs=0.02)
    assert obs.lidar_m[180] == pytest.approx(0.3, abs=0.02)
    assert robot.describe()["robot"] in KINDS


@pytest.mark.parametrize("mm,direction", [(300, "forward"), (120, "backward")])
def test_move_accuracy(robot, mm, direction):
    if direction == "backward":
        robot.execute(Turn(angle_deg=180))  # the start has a wall 0.3 m behind: put open space there
    ex = robot.execute(Move(distance_mm=mm, direction=direction))
    want = mm / 1000 * (1 if direction == "forward" else -1)
    assert ex.moved_m == pytest.approx(want, abs=MOVE_TOL_M)
    assert ex.turned_rad == 0.0 and not ex.collided and ex.duration_s > 0  # simulated or odometry time, not a speed check


@pytest.mark.parametrize("deg", [45, -90, 170])
def test_turn_accuracy(robot, deg):
    before = robot.observe().pose.theta
    ex = robot.execute(Turn(angle_deg=deg))
    assert ex.turned_rad == pytest.approx(math.radians(deg), abs=TURN_TOL_RAD)
    after = robot.observe().pose.theta
    assert math.remainder(after - before - math.radians(deg), 2 * math.pi) == pytest.approx(0, abs=TURN_TOL_RAD)


def test_driving_at_a_wall_is_stopped_and_reported(robot, kind):
    robot.execute(Turn(angle_deg=180))  # face the wall 0.3 m behind the start
    ex = robot.execute(Move(distance_mm=1000))
    assert ex.moved_m < 0.3
    if kind == "sim":  # the simulator stops at the contact
        assert ex.collided and ex.collision.kind == "wall"
    else:  # real adapters stop reactively before touching it
        assert ex.stopped_reason.startswith("reactive stop") and ex.moved_m < 0.2
        assert robot.observe().lidar_m[0] > 0.1


def test_dropped_connection_raises_robot_error(kind, request):
    if kind == "sim":
        pytest.skip("the in-process simulator has no connection to lose")
    if kind == "rosbridge":
        robot, server = request.getfixturevalue("ros_robot"), request.getfixturevalue("ros_server")
        server.drop()
    elif kind == "ros2":  # DDS has no connection to drop: the robot's process dies, its topics go silent
        robot = request.getfixturevalue("ros2_robot")
        request.getfixturevalue("ros2_sim").kill()
    else:
        robot, eye = request.getfixturevalue("eye_robot"), request.getfixturevalue("fake_eye")
        eye.disconnected = True
    with pytest.raises(RobotError):
        robot.execute(Move(distance_mm=200))
    with pytest.raises(RobotError):
        robot.observe()
    if kind == "eyesim":
        eye.disconnected = False  # let the fixture close it
