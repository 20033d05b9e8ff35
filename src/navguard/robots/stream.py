"""The shared body of the middleware robots (rosbridge, ROS 2): sensor streams in, velocity out.

A :class:`StreamRobot` keeps the latest scan, image and odometry that its transport
delivers (as ROS-shaped dicts, converted by :mod:`navguard.robots.conversions`), runs a
watchdog thread (zero velocity on an overrun, stale sensors or a lost link), and carries
out each Move/Turn in closed loop on odometry (:mod:`navguard.robots.motion`) behind the
reactive stop and the Stop latch (:mod:`navguard.robots.safety`). A subclass supplies the
transport: :meth:`_connected`, :meth:`_publish_twist` and :meth:`_close_transport`, then
calls :meth:`_start` once its subscriptions are up.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import asdict, dataclass
from typing import Optional

import numpy as np

from navguard.errors import ConfigError, NavguardError, RobotError
from navguard.robots.conversions import decode_ros_image, laserscan_to_360, odometry_to_pose
from navguard.robots.motion import MotionLimits, run_closed_loop
from navguard.robots.safety import SafetyConfig, StopLatch, Watchdog
from navguard.types import Collision, Execution, Move, Observation, Pose, Stop, Turn


@dataclass(frozen=True)
class StreamSettings:
    """Topics, motion limits and safety thresholds shared by the middleware robots (SI unless deg)."""

    scan_topic: str = "/scan"
    """``sensor_msgs/LaserScan`` topic."""
    image_topic: str = "/camera/image_raw/compressed"
    """camera topic (``sensor_msgs/CompressedImage`` or ``sensor_msgs/Image``, see ``image_type``)."""
    image_type: str = "sensor_msgs/CompressedImage"
    """``sensor_msgs/CompressedImage`` or ``sensor_msgs/Image``."""
    odom_topic: str = "/odom"
    """``nav_msgs/Odometry`` topic: the closed loop runs on it."""
    cmd_vel_topic: str = "/cmd_vel"
    """velocity command topic."""
    use_camera: bool = True
    """subscribe to the camera (False: observations carry no image)."""
    camera_hfov_deg: float = 180.0
    """horizontal field of view of the image, for the target detector."""
    lidar_yaw_deg: float = 0.0
    """yaw of the scanner on the base (180 for a LiDAR mounted backwards)."""
    null_range: str = "nan"
    """what a null range means: 'nan' (invalid, fail closed) or 'inf' (no return)."""
    max_linear_mps: float = 0.2
    """speed limit of every Move."""
    max_angular_dps: float = 60.0
    """turn-rate limit of every Turn."""
    linear_accel_mps2: float = 0.5
    """acceleration limit of the speed profile."""
    angular_accel_dps2: float = 180.0
    """angular acceleration limit of the turn profile."""
    stop_distance_m: float = 0.15
    """reactive stop: the clearance kept in the direction of travel."""
    sector_half_deg: float = 30.0
    """reactive stop: half-width of the sector watched ahead (or behind)."""
    decel_mps2: float = 0.5
    """reactive stop: braking deceleration assumed when the stop distance grows with speed."""
    contact_m: float = 0.11
    """a range this short counts as contact (a collision)."""
    stale_after_s: float = 0.5
    """watchdog: a scan or odometry older than this during motion stops the robot."""
    sensor_timeout_s: float = 2.0
    """how long observe() waits for fresh sensors before a RobotError."""
    settle_s: float = 0.25
    """pause after each motion before the next observation counts as fresh."""
    control_hz: float = 25.0
    """rate of velocity commands during a Move or Turn."""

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


class StreamRobot:
    """A robot behind a message transport; implements the Robot protocol.

    ``target_reached`` is None: the loop judges by camera and LiDAR. :attr:`safety_events`
    lists every stop and why. Callbacks may run on any thread.
    """

    kind = "stream"

    def __init__(self, settings: StreamSettings) -> None:
        self.settings = s = settings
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
        self._cmd_started = 0.0
        self.latch = StopLatch()
        self.watchdog = Watchdog(self._publish_zero, self.latch, self._safety, connected=self._connected)
        """zero velocity on an overrun, stale sensors or a lost link; started by :meth:`_start`."""
        self._started = False

    # ---- the transport (subclasses) --------------------------------------------------------
    def _connected(self) -> bool:
        raise NotImplementedError

    def _publish_twist(self, v: float, w: float) -> None:
        raise NotImplementedError

    def _close_transport(self) -> None:
        raise NotImplementedError

    def _start(self, after: float = 0.0, timeout_s: Optional[float] = None) -> None:
        """Start the watchdog and wait (``timeout_s``, default ``sensor_timeout_s``) for the first
        scan, odometry (and image) later than ``after``."""
        self.watchdog.start()
        self._started = True
        try:
            self._wait_fresh(after=after, timeout_s=timeout_s)
            self._fresh_after = after
        except BaseException:
            self.watchdog.stop()  # no robot: no thread left behind watching it
            self._started = False
            raise

    def _silence_hint(self) -> str:
        """What to check when no sensor data arrives (per transport)."""
        return ""

    # ---- callbacks (the transport's thread) -------------------------------------------------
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
        if not self._connected():
            raise RobotError("not connected")
        self._publish_twist(0.0, 0.0)

    def send_velocity(self, linear_mps: float, angular_rps: float) -> None:
        """Publish a velocity, clamped to the limits; zero whenever the Stop latch is set."""
        lim = self._limits
        v = max(-lim.max_linear_mps, min(lim.max_linear_mps, linear_mps))
        w = max(-lim.max_angular_rps, min(lim.max_angular_rps, angular_rps))
        v, w = self.latch.gate(v, w)
        if self._connected():
            self._publish_twist(v, w)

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
        if not self._connected():
            return "connection to the robot lost"
        return None

    # ---- Robot protocol -------------------------------------------------------------------------
    def _wait_fresh(self, after: float, timeout_s: Optional[float] = None) -> None:
        """Wait for every sensor to report after ``after`` and within the last ``sensor_timeout_s``
        (a robot that went silent, as a dead ROS 2 node does, has no connection to lose)."""
        s = self.settings
        need = ["scan", "odom"] + (["image"] if s.use_camera else [])
        after = max(after, time.monotonic() - s.sensor_timeout_s)
        wait = s.sensor_timeout_s if timeout_s is None else timeout_s
        deadline = time.monotonic() + wait
        while True:
            if not self._connected():
                self.watchdog.send_zero()
                raise RobotError("connection to the robot lost")
            with self._lock:
                missing = [k for k in need if self._t.get(k, -1.0) <= after]
            if not missing:
                return
            if time.monotonic() > deadline:
                self.watchdog.send_zero()
                raise RobotError(f"no fresh {', '.join(missing)} within {wait:g} s "
                                 f"(topics: {s.scan_topic}, {s.odom_topic}, {s.image_topic}); "
                                 f"errors: {self._errors[-3:]}{self._silence_hint()}")
            time.sleep(0.01)

    def observe(self) -> Observation:
        """Fresh sensors taken after the last motion settled (RobotError when they do not come)."""
        self._wait_fresh(self._fresh_after)
        with self._lock:
            scan, img, pose, rmax = self._scan, self._image, self._pose, self._scan_max
        if scan is None or pose is None:  # _wait_fresh returned, so both have arrived
            raise RobotError(f"{self.kind}: no scan or odometry has arrived")
        return Observation(time_s=time.monotonic() - self._t0, pose=pose, lidar_m=scan.copy(), camera=img,
                           camera_hfov_deg=self.settings.camera_hfov_deg, lidar_max_range_m=rmax,
                           extra={"robot": self.kind})

    def execute(self, command) -> Execution:
        """Carry out one command in closed loop; any failure sends zero velocity, then raises."""
        dog = self.watchdog
        self._cmd_started = time.monotonic()
        start = self.latest_pose()
        try:
            if isinstance(command, Stop):
                self.latch.request("Stop command")
                dog.send_zero()
                return Execution(command=command, moved_m=0.0, turned_rad=0.0, collided=False, pose=start,
                                 duration_s=0.0, stopped_reason=None)
            if not isinstance(command, (Move, Turn)):
                raise RobotError(f"unknown command {command!r}")
            if not self._connected():
                raise RobotError("connection to the robot lost")
            self.latch.rearm()
            budget = dog.budget_for(self._limits.nominal_s(command))
            dog.arm(budget + 1.0, ("scan", "odom"))
            try:
                res = run_closed_loop(command, self, self._limits, self._safety, self.latch, budget_s=budget)
            finally:
                dog.disarm()
        except BaseException as exc:
            self._fresh_after = time.monotonic()  # what was seen before the failure is no observation now
            self.latch.request(f"error: {type(exc).__name__}")
            sent = dog.send_zero()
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
        if not self._connected():
            raise RobotError("connection to the robot lost")
        self.watchdog.send_zero()

    def target_reached(self) -> Optional[bool]:
        """No ground truth on a real robot."""
        return None

    def describe(self) -> dict:
        """The connection and safety settings (no scene layout is known)."""
        return {"robot": self.kind, "settings": asdict(self.settings)}

    def close(self) -> None:
        """Zero velocity, then release the transport."""
        if self._started:
            self.watchdog.stop()
            if self._connected():
                self.watchdog.send_zero()
        self._close_transport()
