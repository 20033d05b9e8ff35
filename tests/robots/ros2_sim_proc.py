"""Test helper (never shipped): ``navguard ros2-sim`` in its own process, on a domain of its own.

Each :class:`SimProcess` takes a fresh ROS domain id (from this test run's PID, then counting
up), so no two servers of a run, nor of two runs side by side, hear each other; DDS stays on
shared memory and localhost (set in ``tests/conftest.py`` and passed on here). The server is
stopped by its PID.
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import time

_DOMAINS = itertools.count((os.getpid() * 7) % 100)

FAST = dict(max_linear_mps=0.5, max_angular_dps=120.0, linear_accel_mps2=1.0, angular_accel_dps2=360.0,
            sensor_timeout_s=3.0)
"""The adapters' fast test settings (rosbridge, ros2)."""
FAST_SIM = ["--max-linear", "0.5", "--max-angular", "120"]
"""ros2-sim's speed limits that match :data:`FAST`."""


def next_domain() -> int:
    """A ROS domain id of this run's own (1..200)."""
    return 1 + (next(_DOMAINS) % 200)


class SimProcess:
    """``python -m navguard.cli ros2-sim ...``; :meth:`stop` sends SIGTERM, then SIGKILL."""

    def __init__(self, *args: str, world: str = "free", seed: int = 1, domain: int | None = None) -> None:
        self.domain = next_domain() if domain is None else domain
        env = {**os.environ, "ROS_DOMAIN_ID": str(self.domain), "FASTDDS_BUILTIN_TRANSPORTS": "SHM",
               "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
        cmd = [sys.executable, "-m", "navguard.cli", "ros2-sim", "--world", world, "--seed", str(seed), *args]
        self.proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.log = ""
        deadline = time.monotonic() + 60.0
        while "serving world" not in self.log:  # the server says so once it publishes
            line = self.proc.stderr.readline()  # type: ignore[union-attr]
            if not line:
                raise RuntimeError(f"ros2-sim exited with {self.proc.wait()}: {self.log}")
            self.log += line
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"ros2-sim did not start: {self.log}")

    def env(self) -> dict:
        """Environment for another process on this server's domain."""
        return {**os.environ, "ROS_DOMAIN_ID": str(self.domain)}

    def kill(self) -> None:
        """SIGKILL: the robot vanishes from the graph."""
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=10)

    def stop(self) -> str:
        """Stop the server by its PID; returns everything it logged."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        out, err = self.proc.communicate()
        self.log += err or ""
        return self.log


class OdomWatcher:
    """A node of the test's own (own rclpy context) that records every Odometry on ``domain``."""

    def __init__(self, domain: int, topic: str = "/odom") -> None:
        from nav_msgs.msg import Odometry

        from navguard.robots.ros2 import NodeThread, qos_profile

        self.samples: list[tuple[float, float, float, float, float]] = []
        """(wall time, x, y, linear speed, angular speed) of every message."""
        self._ros = NodeThread("odom_watcher", domain_id=domain)
        self._ros.node.create_subscription(Odometry, topic, self._on, qos_profile("sensor_data"))
        self._ros.start()

    def _on(self, m) -> None:
        p, t = m.pose.pose.position, m.twist.twist
        self.samples.append((time.monotonic(), p.x, p.y, t.linear.x, t.angular.z))

    def wait_for(self, pred, timeout_s: float) -> tuple | None:
        """The first sample from now on for which ``pred(sample)`` holds, or None."""
        start, deadline = len(self.samples), time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for s in self.samples[start:]:
                if pred(s):
                    return s
            time.sleep(0.01)
        return None

    def close(self) -> None:
        """Shut the watcher's node down."""
        self._ros.close()
