"""The MuJoCo simulator: LiDAR against geometry, collisions, determinism, lab bots, camera."""

import math

import numpy as np
import pytest

from navguard.robots.base import ROBOTS, Robot
from navguard.types import Move, Stop, Turn
from navguard.world.geometry import analytic_scan
from navguard.world.presets import make_scenario
from navguard.world.scenario import Ball, Can, LabBot, Scenario, pose_deg
from navguard.world.sim import Simulator


def _room(**kw) -> Scenario:
    base = dict(robot_start=pose_deg(0.5, 0.5, 0), can=Can(x=1.7, y=1.7),
                balls=[Ball(name="ball_0", x=1.0, y=0.5)])
    base.update(kw)
    return Scenario(**base)


@pytest.fixture
def sim():
    s = Simulator(_room(), camera=False)
    yield s
    s.close()


@pytest.mark.parametrize("pose", [(0.5, 0.5, 0.0), (0.3, 1.2, 1.0), (1.5, 0.3, -2.5), (1.0, 1.0, math.pi / 2),
                                  (1.6, 1.6, 0.3)])
def test_lidar_matches_analytic(sim, pose):
    sim.set_robot_pose(*pose)
    got = sim.scan()
    want = analytic_scan(sim.scenario, *pose, labbots=False)
    assert got.shape == (360,)
    both = np.isfinite(want)
    assert np.isfinite(got[both]).all()
    assert np.max(np.abs(got[both] - want[both])) < 0.003


def test_lidar_ball_straight_ahead_and_max_range():
    with Simulator(_room(), camera=False, lidar_max_range_m=0.6) as s:
        s.set_robot_pose(0.5, 0.5, 0.0)
        scan = s.scan()
        assert scan[0] == pytest.approx(0.4, abs=0.002)  # ball surface at 1.0 - 0.1
        assert scan[180] == pytest.approx(0.5, abs=0.002)  # west wall
        assert math.isinf(scan[90])  # north wall at 1.5 m, beyond 0.6 m


def test_move_into_wall_stops_short_and_reports(sim):
    sim.set_robot_pose(0.5, 1.5, math.pi / 2)  # facing the north wall 0.5 m away
    ex = sim.execute(Move(distance_mm=1000))
    assert ex.collided and ex.collision.kind == "wall" and ex.collision.what == "wall_north"
    assert 0.39 <= ex.moved_m <= 0.41
    assert ex.pose.y + 0.09 <= 2.0 + 1e-9  # backed off: touching at most, never in the wall
    assert ex.duration_s == pytest.approx(abs(ex.moved_m) / 0.3 + 0.01 / 0.3, abs=0.02)  # simulated seconds (0.3 m/s), not wall-clock
    assert ex.stopped_reason


def test_backward_move_into_ball_behind(sim):
    sim.set_robot_pose(1.4, 0.5, 0.0)  # ball at x=1.0 behind the robot
    ex = sim.execute(Move(distance_mm=500, direction="backward"))
    assert ex.collided and ex.collision.kind == "ball" and ex.collision.what == "ball_0"
    assert -0.22 <= ex.moved_m <= -0.19
    assert ex.pose.x - 1.0 >= 0.189  # centre distance >= ball radius + robot radius


def test_free_move_and_turn_exact(sim):
    sim.set_robot_pose(0.5, 1.0, 0.0)
    ex = sim.execute(Move(distance_mm=300))
    assert not ex.collided and ex.moved_m == pytest.approx(0.3) and ex.pose.x == pytest.approx(0.8)
    assert ex.duration_s == pytest.approx(1.0)  # simulated seconds: 300 mm at 0.3 m/s
    ex = sim.execute(Turn(angle_deg=-90))
    assert not ex.collided and ex.turned_rad == pytest.approx(-math.pi / 2)
    assert ex.pose.theta == pytest.approx(-math.pi / 2) and ex.duration_s == pytest.approx(1.0)  # simulated seconds: 90 deg at 90 deg/s
    ex = sim.execute(Stop())
    assert ex.duration_s == 0 and not ex.collided and ex.pose == sim.pose  # Stop takes no simulated time


def test_turn_next_to_wall_is_not_a_collision(sim):
    sim.set_robot_pose(0.5, 0.1, 0.0)  # 10 mm from the south wall
    ex = sim.execute(Turn(angle_deg=180))
    assert not ex.collided and ex.turned_rad == pytest.approx(math.pi)


def test_target_reached():
    with Simulator(_room(), camera=False) as s:
        assert s.target_reached() is False
        s.set_robot_pose(1.7 - 0.25, 1.7, 0.0)
        assert s.target_reached() is True
        assert s.target_reached(reach_m=0.2) is False


def test_labbots_move_during_idle_and_motion():
    sc = make_scenario("dynamic", 4)
    with Simulator(sc, camera=False) as s:
        a = s.observe()
        s.idle(2.0)
        b = s.observe()
        assert b.time_s == pytest.approx(a.time_s + 2.0)
        assert a.extra["labbots_mm"] != b.extra["labbots_mm"]
        assert not np.array_equal(a.lidar_m, b.lidar_m)
        before = s.labbot_poses()
        s.execute(Turn(angle_deg=90))
        assert s.labbot_poses() != before


def test_yielding_labbot_turns_back_before_touching_the_robot():
    bot = LabBot(name="labbot_0", motion="bounce", x=1.0, y=1.0, heading_rad=math.pi, speed_mps=0.2)
    sc = _room(balls=[], labbots=[bot], robot_start=pose_deg(0.5, 1.0, 0))
    with Simulator(sc, camera=False) as s:  # labbots_yield=True is the default
        s.idle(3.0)
        assert not s.collision_log
        assert not s.execute(Stop()).collided
        name, x, _, h = s.labbot_poses()[0]
        assert x > 0.5 + 0.09 + 0.09 and math.cos(h) > 0.9  # it came close, then bounced back east


def test_labbot_running_into_idle_robot_is_reported():
    bot = LabBot(name="labbot_0", motion="bounce", x=1.0, y=1.0, heading_rad=math.pi, speed_mps=0.2)
    sc = _room(balls=[], labbots=[bot], robot_start=pose_deg(0.5, 1.0, 0))
    with Simulator(sc, camera=False, labbots_yield=False) as s:
        s.idle(3.0)  # the bot drives west into the robot and bounces back
        assert any(c["kind"] == "labbot" and c["during"] == "idle" for c in s.collision_log)
        ex = s.execute(Stop())
        assert ex.collided and ex.collision.what == "labbot_0"
        assert not s.execute(Stop()).collided  # reported once
        name, x, _, h = s.labbot_poses()[0]
        assert x > 0.5 + 0.09 + 0.09 and math.cos(h) > 0.9  # bounced back east


def test_patrol_follows_waypoints():
    bot = LabBot(name="labbot_0", motion="patrol", x=0.5, y=1.5, speed_mps=0.1,
                 waypoints=[(0.5, 1.5), (1.5, 1.5)])
    with Simulator(_room(labbots=[bot]), camera=False) as s:
        s.idle(5.0)
        assert s.labbot_poses()[0][1] == pytest.approx(1.0, abs=0.01)
        s.idle(7.0)  # reached 1.5 at t=10 s, back to 1.3
        assert s.labbot_poses()[0][1] == pytest.approx(1.3, abs=0.01)


def test_determinism_scans_and_pixels():
    def run(seed):
        with Simulator(make_scenario("mixed", seed)) as s:
            out = []
            for cmd in (Move(distance_mm=200), Turn(angle_deg=45), Move(distance_mm=150)):
                s.idle(0.7)
                s.execute(cmd)
                o = s.observe()
                out.append((o.lidar_m.copy(), None if o.camera is None else o.camera.copy(), o.pose))
            return out

    a, b, c = run(3), run(3), run(4)
    for (la, ca, pa), (lb, cb, pb) in zip(a, b):
        assert np.array_equal(la, lb) and pa == pb
        assert (ca is None and cb is None) or np.array_equal(ca, cb)
    assert not np.array_equal(a[0][0], c[0][0])


def test_protocol_registry_and_describe():
    import json

    import navguard.robots.sim  # noqa: F401  (registers "sim")

    assert navguard.robots.sim.make_sim is not None

    r = ROBOTS.create("sim", world="OF", seed=2, camera=False)
    try:
        assert isinstance(r, Robot)
        d = r.describe()
        json.dumps(d)
        assert d["world"] == "free" and d["seed"] == 2 and d["robot"] == "sim"
        o = r.observe()
        assert o.camera is None and o.lidar_m.shape == (360,)
    finally:
        r.close()
    r = ROBOTS.create("sim:static", seed=1, camera=False)
    assert r.describe()["world"] == "static"
    r.close()


def test_driving_into_a_labbot_reports_labbot():
    bot = LabBot(name="labbot_0", motion="patrol", x=1.2, y=1.0, speed_mps=0.0, waypoints=[(1.2, 1.0), (1.5, 1.0)])
    with Simulator(_room(balls=[], labbots=[bot], robot_start=pose_deg(0.5, 1.0, 0)), camera=False) as s:
        ex = s.execute(Move(distance_mm=1000))
        assert ex.collided and ex.collision.kind == "labbot" and ex.collision.what == "labbot_0"
        assert ex.pose.x < 1.2 - 0.09 - 0.06  # stopped before the box


def test_no_gl_runs_without_camera_and_warns_once(monkeypatch):
    import navguard.world.sim as simmod

    def broken(*a, **k):
        raise RuntimeError("no display")

    monkeypatch.setattr(simmod, "StitchedCamera", broken)
    monkeypatch.setattr(simmod, "_GL_WARNED", False)
    with pytest.warns(RuntimeWarning, match="running without camera"):
        s1 = Simulator(_room())
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s2 = Simulator(_room())  # no second warning
    assert not s1.has_camera and s1.observe().camera is None and s1.render_camera() is None
    s1.close()
    s2.close()
