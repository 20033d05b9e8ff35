"""The rosbridge adapter's safety, shown acting against the test server over a real websocket."""

import time

import pytest

from navguard.errors import RobotError
from navguard.types import Move, Stop, Turn


def _zeros_after(server, t, wait_s=1.0):
    """Zero Twists the server received after ``t`` (waits up to ``wait_s`` for the first)."""
    deadline = time.monotonic() + wait_s
    while True:
        zeros = [tw for tw in server.twists if tw[0] >= t and tw[1] == 0.0 and tw[2] == 0.0]
        if zeros or time.monotonic() > deadline:
            return zeros
        time.sleep(0.01)


def test_stale_scan_sends_zero_within_stale_timeout(ros_robot, ros_server):
    ros_server.publish_scans = False  # the LiDAR driver dies just as a long move starts
    t0 = time.monotonic()
    with pytest.raises(RobotError, match="scan stale"):
        ros_robot.execute(Move(distance_mm=1000))
    zeros = _zeros_after(ros_server, t0)
    assert zeros, "no zero Twist reached the robot"
    stale = ros_robot.settings.stale_after_s
    assert zeros[0][0] - t0 < stale + 0.3  # the watchdog acted within the stale timeout (+ one period)
    time.sleep(0.1)
    assert ros_server.velocity_now() == (0.0, 0.0)


def test_dropped_connection_raises_and_stops(ros_robot, ros_server):
    import threading

    threading.Timer(0.4, ros_server.drop).start()
    t0 = time.monotonic()
    with pytest.raises(RobotError, match="connection"):
        ros_robot.execute(Move(distance_mm=1500))
    assert time.monotonic() - t0 < 6.0  # watchdog bound: well before the 1.5 m Move could have finished (7.5 s)
    assert any("connection" in e for e in ros_robot.safety_events)
    # zero velocity was attempted first; over a dead link it cannot arrive, and that is recorded
    assert any("zero velocity NOT sent" in e for e in ros_robot.safety_events)
    with pytest.raises(RobotError):
        ros_robot.observe()


def test_obstacle_appearing_in_front_triggers_reactive_stop(ros_robot, ros_server):
    import threading

    threading.Timer(0.4, lambda: setattr(ros_server, "phantom_front_m", 0.12)).start()
    ex = ros_robot.execute(Move(distance_mm=800))
    assert ex.stopped_reason and ex.stopped_reason.startswith("reactive stop")
    assert 0.05 < ex.moved_m < 0.6 and not ex.collided
    assert ros_server.velocity_now() == (0.0, 0.0)
    ros_server.phantom_front_m = None


def test_stop_wins_and_backward_still_allowed(ros_robot, ros_server):
    t0 = time.monotonic()
    ex = ros_robot.execute(Stop())
    assert ex.moved_m == 0.0 and _zeros_after(ros_server, t0)
    assert ros_robot.send_velocity(0.3, 0.0) is None and ros_robot.latch.reason == "Stop command"
    time.sleep(0.1)
    assert ros_server.velocity_now() == (0.0, 0.0)  # latched: the 0.3 m/s never left as motion
    ros_server.phantom_front_m = 0.1  # something right in front: a forward move is refused at once
    ex = ros_robot.execute(Move(distance_mm=300))
    assert abs(ex.moved_m) < 0.02 and ex.stopped_reason.startswith("reactive stop") and ex.collided
    ex = ros_robot.execute(Turn(angle_deg=-30))  # turning in place is not blocked
    assert ex.turned_rad == pytest.approx(-0.5236, abs=0.06)
