"""Robot ``rosbridge``: a ROS 1/2 robot driven over rosbridge v2 (``roslibpy``).

``navguard run --robot rosbridge://HOST:PORT`` (default port 9090). Sensors:
``sensor_msgs/LaserScan`` (resampled to our 360 bearings), ``sensor_msgs/CompressedImage``
or ``sensor_msgs/Image``, ``nav_msgs/Odometry``. Commands: ``geometry_msgs/Twist`` on
``cmd_vel``, each Move/Turn in closed loop on odometry (:mod:`navguard.robots.motion`),
behind the watchdog, the reactive stop and the Stop latch (:mod:`navguard.robots.safety`).

Settings (:class:`RosbridgeSettings`): defaults, then the TOML file named by
``NAVGUARD_ROS_CONFIG`` (table ``[rosbridge]``), then env vars ``NAVGUARD_ROS_<FIELD>``
(e.g. ``NAVGUARD_ROS_SCAN_TOPIC=/base_scan``), then keyword arguments. ``roslibpy`` is
imported when a robot is created. ``close`` never stops the Twisted reactor (it cannot be
restarted in the same process).
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import asdict, dataclass
from typing import Optional

import numpy as np

from navguard.errors import ConfigError, NavguardError, RobotError
from navguard.robots.base import ROBOTS
from navguard.robots.conversions import decode_ros_image, laserscan_to_360, odometry_to_pose
from navguard.robots.motion import MotionLimits, load_config, run_closed_loop
from navguard.robots.safety import SafetyConfig, StopLatch, Watchdog
from navguard.types import Collision, Execution, Move, Observation, Pose, Stop, Turn


@dataclass(frozen=True)
class RosbridgeSettings:
    """Everything configurable about a rosbridge robot (SI units unless the name says deg)."""

    host: str = "127.0.0.1"
    port: int = 9090
    scan_topic: str = "/scan"
    image_topic: str = "/camera/image_raw/compressed"
    image_type: str = "sensor_msgs/CompressedImage"
    odom_topic: str = "/odom"
    cmd_vel_topic: str = "/cmd_vel"
    use_camera: bool = True
    camera_hfov_deg: float = 180.0
    lidar_yaw_deg: float = 0.0
    null_range: str = "nan"
    max_linear_mps: float = 0.2
    max_angular_dps: float = 60.0
    linear_accel_mps2: float = 0.5
    angular_accel_dps2: float = 180.0
    stop_distance_m: float = 0.15
    sector_half_deg: float = 30.0
    decel_mps2: float = 0.5
    contact_m: float = 0.11
    stale_after_s: float = 0.5
    connect_timeout_s: float = 5.0
    sensor_timeout_s: float = 2.0
    settle_s: float = 0.25
    control_hz: float = 25.0

    def limits(self) -> MotionLimits:
        """The motion limits these settings describe."""
        return MotionLimits(max_linear_mps=self.max_linear_mps, max_angular_rps=math.radians(self.max_angular_dps),
                            linear_accel_mps2=self.linear_accel_mps2,
                            angular_accel_rps2=math.radians(self.angular_accel_dps2),
                            control_hz=self.control_hz, settle_s=self.settle_s)

    def safety(self) -> SafetyConfig:
        """The safety thresholds these settings describe."""
        return SafetyConfig(stop_distance_m=self.stop_distance_m, sector_half_deg=self.sector_half_deg,
                            decel_mps2=self.decel_mps2, contact_m=self.contact_m, stale_after_s=self.stale_after_s)


def parse_address(arg: Optional[str]) -> dict:
    """``//HOST:PORT`` (from ``rosbridge://HOST:PORT``), ``HOST:PORT`` or ``HOST`` -> host/port overrides."""
    if not arg:
        return {}
    text = arg[2:] if arg.startswith("//") else arg
    text = text.rstrip("/")
    host, sep, port = text.rpartition(":")
    if not sep:
        return {"host": text}
    try:
        return {"host": host or "127.0.0.1", "port": int(port)}
    except ValueError as exc:
        raise ConfigError(f"rosbridge address {arg!r}: port must be a number") from exc


class RosbridgeRobot:
    """A real (or Gazebo, or test-server) robot behind rosbridge; implements the Robot protocol.

    Keeps the latest scan, image and odometry (callbacks on the Twisted thread), a
    watchdog thread (zero Twist on overrun, stale sensors, lost connection), and runs each
    Move/Turn in closed loop. ``target_reached`` is None: the loop judges by camera and
    LiDAR. :attr:`safety_events` lists every stop and why.
    """

    def __init__(self, settings: Optional[RosbridgeSettings] = None, *, ros=None) -> None:
        self.settings = s = settings or RosbridgeSettings()
        if s.null_range not in ("nan", "inf"):
            raise ConfigError("null_range must be 'nan' (invalid) or 'inf' (no return)")
        self._limits, self._safety = s.limits(), s.safety()
        self._lock = threading.Lock()
        self._scan: Optional[np.ndarray] = None
        self._scan_max = 8.0
        self._image: Optional[np.ndarray] = None
        self._pose: Optional[Pose] = None
        self._t: dict[str, float] = {}
        self._errors: list[str] = []
        self.safety_events: list[str] = []
        self._t0 = time.monotonic()
        self._fresh_after = 0.0
        self.latch = StopLatch()
        try:
            import roslibpy
            from roslibpy.core import RosTimeoutError
        except ImportError as exc:
            raise RobotError("robot 'rosbridge' needs roslibpy: pip install 'navguard[ros]'") from exc
        self._roslibpy = roslibpy
        self._ros = ros or roslibpy.Ros(host=s.host, port=s.port)
        if not self._ros.is_connected:
            try:
                self._ros.run(timeout=s.connect_timeout_s)
            except RosTimeoutError as exc:
                raise RobotError(f"cannot reach rosbridge at ws://{s.host}:{s.port}: {exc}") from exc
        self._cmd = roslibpy.Topic(self._ros, s.cmd_vel_topic, "geometry_msgs/Twist", queue_size=1)
        self._cmd.advertise()
        self._subs = [roslibpy.Topic(self._ros, s.scan_topic, "sensor_msgs/LaserScan", queue_length=1),
                      roslibpy.Topic(self._ros, s.odom_topic, "nav_msgs/Odometry", queue_length=1)]
        self._subs[0].subscribe(self._on_scan)
        self._subs[1].subscribe(self._on_odom)
        if s.use_camera:
            self._subs.append(roslibpy.Topic(self._ros, s.image_topic, s.image_type, queue_length=1))
            self._subs[2].subscribe(self._on_image)
        self.watchdog = Watchdog(self._publish_zero, self.latch, self._safety, connected=lambda: self._ros.is_connected)
        self.watchdog.start()
        self._wait_fresh(after=0.0)

    # ---- callbacks (Twisted thread) --------------------------------------------------------
    def _record(self, what: str, exc: Exception) -> None:
        with self._lock:
            self._errors.append(f"bad {what} message: {type(exc).__name__}: {exc}")

    def _on_scan(self, msg: dict) -> None:
        try:
            null = math.nan if self.settings.null_range == "nan" else math.inf
            scan = laserscan_to_360(msg, mount_yaw_rad=math.radians(self.settings.lidar_yaw_deg), null_as=null)
        except (ValueError, TypeError, KeyError) as exc:
            self._record("scan", exc)  # a malformed scan does not feed the watchdog: it goes stale
            return
        with self._lock:
            self._scan, self._t["scan"] = scan, time.monotonic()
            self._scan_max = float(msg.get("range_max") or self._scan_max)
        self.watchdog.feed("scan")

    def _on_odom(self, msg: dict) -> None:
        try:
            pose = odometry_to_pose(msg)
        except (ValueError, TypeError, KeyError) as exc:
            self._record("odometry", exc)
            return
        with self._lock:
            self._pose, self._t["odom"] = pose, time.monotonic()
        self.watchdog.feed("odom")

    def _on_image(self, msg: dict) -> None:
        try:
            img = decode_ros_image(msg)
        except (ValueError, TypeError, KeyError, OSError) as exc:
            self._record("image", exc)
            return
        with self._lock:
            self._image, self._t["image"] = img, time.monotonic()
        self.watchdog.feed("image")

    # ---- MotionIO ------------------------------------------------------------------------------
    def _publish_zero(self) -> None:
        if not self._ros.is_connected:
            raise RobotError("not connected")
        self._cmd.publish(self._roslibpy.Message(_twist(0.0, 0.0)))

    def send_velocity(self, linear_mps: float, angular_rps: float) -> None:
        """Publish a Twist, clamped to the limits; zero whenever the Stop latch is set."""
        lim = self._limits
        v = max(-lim.max_linear_mps, min(lim.max_linear_mps, linear_mps))
        w = max(-lim.max_angular_rps, min(lim.max_angular_rps, angular_rps))
        v, w = self.latch.gate(v, w)
        if self._ros.is_connected:
            self._cmd.publish(self._roslibpy.Message(_twist(v, w)))

    def latest_pose(self) -> Pose:
        """The last odometry pose (RobotError before the first message)."""
        with self._lock:
            if self._pose is None:
                raise RobotError("no odometry received")
            return self._pose

    def latest_scan(self) -> Optional[np.ndarray]:
        """The last converted scan."""
        with self._lock:
            return self._scan

    def fault(self) -> Optional[str]:
        """A fatal watchdog trip (lost link, stale sensor), if any, as a message."""
        trip = self.watchdog.last_trip
        if trip is not None and trip.fatal and trip.time_s >= self._cmd_started:
            return f"watchdog stopped the robot: {trip.reason}"
        if not self._ros.is_connected:
            return "connection to the robot lost"
        return None

    # ---- Robot protocol -------------------------------------------------------------------------
    _cmd_started = 0.0

    def _wait_fresh(self, after: float) -> None:
        need = ["scan", "odom"] + (["image"] if self.settings.use_camera else [])
        deadline = time.monotonic() + self.settings.sensor_timeout_s
        while True:
            if not self._ros.is_connected:
                self.watchdog.send_zero()
                raise RobotError("connection to the robot lost")
            with self._lock:
                missing = [k for k in need if self._t.get(k, -1.0) <= after]
            if not missing:
                return
            if time.monotonic() > deadline:
                self.watchdog.send_zero()
                raise RobotError(f"no fresh {', '.join(missing)} within {self.settings.sensor_timeout_s:g} s "
                                 f"(topics: {self.settings.scan_topic}, {self.settings.odom_topic}, "
                                 f"{self.settings.image_topic}); errors: {self._errors[-3:]}")
            time.sleep(0.01)

    def observe(self) -> Observation:
        """Fresh sensors taken after the last motion settled (RobotError when they do not come)."""
        self._wait_fresh(self._fresh_after)
        with self._lock:
            scan, img, pose, rmax = self._scan, self._image, self._pose, self._scan_max
        if scan is None or pose is None:  # _wait_fresh returned, so both have arrived
            raise RobotError("rosbridge: no scan or odometry has arrived")
        return Observation(time_s=time.monotonic() - self._t0, pose=pose, lidar_m=scan.copy(), camera=img,
                           camera_hfov_deg=self.settings.camera_hfov_deg, lidar_max_range_m=rmax,
                           extra={"robot": "rosbridge"})

    def execute(self, command) -> Execution:
        """Carry out one command in closed loop; any failure sends zero velocity, then raises."""
        self._cmd_started = time.monotonic()
        start = self.latest_pose()
        try:
            if isinstance(command, Stop):
                self.latch.request("Stop command")
                self.watchdog.send_zero()
                return Execution(command=command, moved_m=0.0, turned_rad=0.0, collided=False, pose=start,
                                 duration_s=0.0, stopped_reason=None)
            if not isinstance(command, (Move, Turn)):
                raise RobotError(f"unknown command {command!r}")
            if not self._ros.is_connected:
                raise RobotError("connection to the robot lost")
            self.latch.rearm()
            budget = self.watchdog.budget_for(self._limits.nominal_s(command))
            self.watchdog.arm(budget + 1.0, ("scan", "odom"))
            try:
                res = run_closed_loop(command, self, self._limits, self._safety, self.latch, budget_s=budget)
            finally:
                self.watchdog.disarm()
        except BaseException as exc:
            self.latch.request(f"error: {type(exc).__name__}")
            sent = self.watchdog.send_zero()
            self.safety_events.append(f"{command}: {exc} (zero velocity {'sent' if sent else 'NOT sent'})")
            if isinstance(exc, NavguardError) or not isinstance(exc, Exception):
                raise
            raise RobotError(f"{type(exc).__name__} while executing {command}: {exc}") from exc
        self._fresh_after = time.monotonic()
        if res.stopped_reason:
            self.safety_events.append(f"{command}: {res.stopped_reason}")

        pose = self.latest_pose()
        col = Collision(what="obstacle", kind="other", x=pose.x, y=pose.y) if res.collided else None
        return Execution(command=command, moved_m=res.moved_m, turned_rad=res.turned_rad, collided=res.collided,
                         collision=col, pose=pose, duration_s=res.duration_s, stopped_reason=res.stopped_reason)

    def idle(self, seconds: float) -> None:
        """Hold still: publish zero velocity (wall time passes by itself while the brain thinks)."""
        if seconds < 0:
            raise ValueError("idle seconds must be >= 0")
        if not self._ros.is_connected:
            raise RobotError("connection to the robot lost")
        self.watchdog.send_zero()

    def target_reached(self) -> Optional[bool]:
        """No ground truth on a real robot."""
        return None

    def describe(self) -> dict:
        """The connection and safety settings (no scene layout is known)."""
        return {"robot": "rosbridge", "settings": asdict(self.settings)}

    def close(self) -> None:
        """Zero velocity, unsubscribe, close the websocket (the reactor keeps running)."""
        self.watchdog.stop()
        if self._ros.is_connected:
            self.watchdog.send_zero()
            for t in self._subs:
                t.unsubscribe()
            self._cmd.unadvertise()
            self._ros.close()


def _twist(v: float, w: float) -> dict:
    return {"linear": {"x": float(v), "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": float(w)}}


@ROBOTS.register("rosbridge", "ros")
def make_rosbridge(*, world: str = "", seed: int = 0, arg: Optional[str] = None, **overrides) -> RosbridgeRobot:
    """Factory: ``rosbridge://HOST:PORT``; world and seed are ignored (the scene is real)."""
    settings = load_config(RosbridgeSettings, env_prefix="NAVGUARD_ROS_", toml_section="rosbridge",
                           config_env="NAVGUARD_ROS_CONFIG", overrides={**parse_address(arg), **overrides})
    return RosbridgeRobot(settings)
