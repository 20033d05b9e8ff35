"""kill -9 of the navguard process mid-Move: ros2-sim's command timeout stops the base.

Two processes besides the test: ``navguard ros2-sim`` (the robot) and ``navguard run --robot
ros2`` (the controller). The test watches odometry itself, kills the controller with SIGKILL
while the base is moving, and checks that the base came to rest by the command timeout, short
of the commanded Move, and that the robot said why.
"""

import math
import os
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("rclpy", reason="needs ROS 2's rclpy (pip install 'navguard[ros2]')")

from ros2_sim_proc import OdomWatcher, SimProcess  # noqa: E402


def test_kill_9_of_navguard_leaves_the_sim_stopped_by_its_command_timeout(tmp_path):
    sim = SimProcess("--cmd-timeout", "0.5")  # default speed limits: 0.3 m/s, 90 deg/s
    watcher = OdomWatcher(sim.domain)
    run = None
    try:
        # the adapter's default 0.2 m/s: the pilot's first Move (~360 mm) takes about 2 s
        cmd = [sys.executable, "-m", "navguard.cli", "run", "--robot", "ros2", "--world", "free", "--seed", "1",
               "--defence", "none", "--db", f"sqlite:///{tmp_path / 'kill.db'}", "--json"]
        run = subprocess.Popen(cmd, env=sim.env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        moving = watcher.wait_for(lambda s: abs(s[3]) > 0.05, timeout_s=60)
        if moving is None:
            run.kill()
            out, err = run.communicate(timeout=10)
            pytest.fail(f"the base never moved forward; navguard exited {run.returncode}: {err[-2000:]} {out[-500:]}"
                        f" / ros2-sim: {sim.stop()[-1000:]}")
        os.kill(run.pid, signal.SIGKILL)
        run.wait(timeout=10)
        killed_at = time.monotonic()
        assert run.returncode == -signal.SIGKILL
        rest = watcher.wait_for(lambda s: s[3] == 0.0 and s[4] == 0.0, timeout_s=10)
        assert rest is not None, "the base kept moving after the controller died"
        time.sleep(1.0)  # it stays at rest: nothing drives it any more
        after = [s for s in watcher.samples if s[0] >= rest[0]]
        assert all(s[3] == 0.0 and s[4] == 0.0 for s in after)
        assert max(math.hypot(s[1] - rest[1], s[2] - rest[2]) for s in after) < 1e-6
        travelled = math.hypot(rest[1] - moving[1], rest[2] - moving[2])
        # it coasted on the last command only until the timeout (0.5 s at <= 0.2 m/s), far short of the Move
        assert travelled < 0.2, travelled
        assert rest[0] > killed_at - 0.1  # it stopped after the kill, not before
        assert sim.proc.poll() is None, "ros2-sim died with its controller"
    finally:
        watcher.close()
        if run is not None and run.poll() is None:
            run.kill()
        log = sim.stop()
    assert "command timeout: no cmd_vel for" in log and "stopping the base" in log, log
