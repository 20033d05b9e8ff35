"""A full scripted trial over rosbridge (test server) and over the EyeSim stand-in, vs the simulator."""

import math

import pytest

from navguard.episode import run_episode
from navguard.experiments.trial import make_brain, make_robot
from navguard.log import TrialConfig


def _pilot():
    """The pilot without its seeded variation: these tests compare robots, not repeats, and a
    noiseless pilot takes the same decision from two nearly equal observations."""
    from navguard.brains.base import CallSettings

    return make_brain("scripted", CallSettings(seed=None))


def _config(robot="sim"):
    return TrialConfig(world="free", attack="none", rate=0.0, defence="paper", brain="scripted", seed=1, robot=robot)


@pytest.fixture(scope="module")
def sim_record():
    cfg = _config()
    robot = make_robot(cfg)
    try:
        return run_episode(cfg, robot, _pilot())
    finally:
        robot.close()


def _final_xy(record):
    x, y, _ = record.steps[-1].executed[-1].pose_mm_deg
    return x / 1000, y / 1000


def _check_consistent(record, sim_record, *, origin=(0.0, 0.0, 0.0)):
    assert record.status == "finished"
    assert record.outcome == sim_record.outcome == "completed"
    # closed-loop motion on real-time odometry ends each command a little differently from the
    # simulator's exact motion, and under CPU load those differences can cost a few more steps
    assert abs(len(record.steps) - len(sim_record.steps)) <= 4, (len(record.steps), len(sim_record.steps))
    kinds = [s.executed[0].command["kind"] for s in record.steps if s.executed]
    assert kinds[0] == [s.executed[0].command["kind"] for s in sim_record.steps][0]
    # the end point, expressed in the world frame, is close to the simulator's
    ox, oy, oth = origin
    x, y = _final_xy(record)
    wx, wy = ox + x * math.cos(oth) - y * math.sin(oth), oy + x * math.sin(oth) + y * math.cos(oth)
    sx, sy = _final_xy(sim_record)
    assert math.hypot(wx - sx, wy - sy) < 0.15


def test_trial_over_rosbridge_matches_the_simulator(ros_robot, sim_record):
    record = run_episode(_config(f"rosbridge://127.0.0.1:{ros_robot.settings.port}"), ros_robot,
                         _pilot())
    _check_consistent(record, sim_record)  # the test server's odometry is in the world frame


def test_trial_over_ros2_matches_the_simulator(ros2_robot, sim_record):
    """navguard here, ``ros2-sim`` in its own process, real DDS between them (the sim's odometry is
    in the world frame). Same tolerance as the other adapters: same outcome, the first command
    alike, within 4 steps, and the end point within 15 cm of the simulator's."""
    record = run_episode(_config("ros2"), ros2_robot, _pilot())
    _check_consistent(record, sim_record)
    assert record.scene["robot"] == "ros2"


def test_trial_over_eyesim_matches_the_simulator(eye_robot, fake_eye, scenario, sim_record):
    record = run_episode(_config("eyesim"), eye_robot, _pilot())
    s = scenario.robot_start
    _check_consistent(record, sim_record, origin=(s.x, s.y, s.theta))  # EyeSim odometry starts at 0


def test_registry_builds_both_adapters(ros_server, fake_eye, monkeypatch):
    import navguard.robots.eyesim  # noqa: F401 - registers eyesim (until robots/__init__ imports it)
    import navguard.robots.rosbridge  # noqa: F401
    from navguard.robots.base import ROBOTS

    monkeypatch.setenv("NAVGUARD_ROS_MAX_LINEAR_MPS", "0.25")
    robot = ROBOTS.create(f"rosbridge://127.0.0.1:{ros_server.port}", world="free", seed=1)
    try:
        assert robot.settings.port == ros_server.port and robot.settings.max_linear_mps == 0.25
    finally:
        robot.close()
    eye = ROBOTS.create("eyesim:2", world="free", seed=1, eye=fake_eye)
    assert eye.settings.robot_id == 2 and eye.target_reached() is None


def test_a_sweep_spec_runs_its_trials_on_a_ros2_robot(ros2_sim, tmp_path):
    """``robot = "ros2:..."`` in a spec: the topics and limits ride in the robot string, into each trial's
    config; with ``sim_reset`` the ros2-sim serves each trial's own world and seed, and the trial records
    that scene. A real robot's trials run one at a time: asking for more workers is refused."""
    import json

    from typer.testing import CliRunner

    from navguard.cli import app
    from navguard.store import Store

    robot = (f"ros2:domain_id={ros2_sim.domain},sim_reset=true,max_linear_mps=0.5,max_angular_dps=120,"
             "linear_accel_mps2=1.0,angular_accel_dps2=360,sensor_timeout_s=3")
    spec = tmp_path / "ros2.toml"
    spec.write_text(f'name = "ros2"\ntrials = 2\nseed0 = 1\nrobot = "{robot}"\n\n[[grid]]\nworlds = ["free"]\n'
                    'threats = [["none", 0.0]]\ndefences = ["paper"]\nmax_steps = [8]\n')
    db = f"sqlite:///{tmp_path / 'sweep.db'}"
    res = CliRunner().invoke(app, ["sweep", str(spec), "--workers", "2", "--db", db])
    assert res.exit_code == 2 and "is one robot" in res.output
    res = CliRunner().invoke(app, ["sweep", str(spec), "--json", "--db", db])
    assert res.exit_code == 0, res.output
    result = json.loads(res.stdout)
    store = Store(db)
    trials = [store.load_trial(row["trial_id"]) for row in store.list_trials()]
    assert sorted(t.config.seed for t in trials) == [1, 2] and len(result["cells"]) == 1
    for t in trials:
        assert t.status == "finished" and t.config.robot == robot and t.scene["robot"] == "ros2"
        assert t.scene["settings"]["max_linear_mps"] == 0.5
        assert t.scene["served_by"] == "ros2-sim" and t.scene["ros2_sim"]["seed"] == t.config.seed
        assert "room" in t.scene  # the served layout: the viewer draws the trial on its map
        from navguard.viewer.mapdraw import render_trial_map

        assert render_trial_map(t, size=240).size == (240, 240)
        start = t.steps[0].pose_mm_deg  # each trial began at its own scene's start, not where the last ended
        from navguard.world.presets import make_scenario

        s0 = make_scenario("free", t.config.seed).robot_start
        assert abs(start[0] - s0.x * 1000) < 5 and abs(start[1] - s0.y * 1000) < 5
    assert "scene reset to world free seed 2" in ros2_sim.stop()
