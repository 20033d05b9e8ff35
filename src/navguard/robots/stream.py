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
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import numpy as np

from navguard.errors import NavguardError, RobotError
from navguard.robots.conversions import decode_ros_image, laserscan_to_360, odometry_to_pose
from navguard.robots.limits import (
    IMAGE_TYPES,
    Deadline,
    bounded,
    check_fields,
    choice,
    guard_velocity,
    positive,
    require,
    ros_name,
    show,
)
from navguard.robots.motion import MotionLimits, run_closed_loop
from navguard.robots.safety import SafetyConfig, StopLatch, Watchdog
from navguard.types import Collision, Command, Execution, Move, Observation, Pose, Stop, Turn


@dataclass(frozen=True)
class StreamSettings:
    """Topics, motion limits and safety thresholds shared by the middleware robots (SI unless deg).

    Valid by construction: every value is checked against its declared range when the settings
    are made (:func:`navguard.robots.limits.check_fields`), wherever it came from.
    """

    LABEL: ClassVar[str] = "robot"

    scan_topic: str = ros_name("/scan")
    """``sensor_msgs/LaserScan`` topic."""
    image_topic: str = ros_name("/camera/image_raw/compressed")
    """camera topic (``sensor_msgs/CompressedImage`` or ``sensor_msgs/Image``, see ``image_type``)."""
    image_type: str = choice("sensor_msgs/CompressedImage", *IMAGE_TYPES)
    """``sensor_msgs/CompressedImage`` or ``sensor_msgs/Image``."""
    odom_topic: str = ros_name("/odom")
    """``nav_msgs/Odometry`` topic: the closed loop runs on it."""
    cmd_vel_topic: str = ros_name("/cmd_vel")
    """velocity command topic."""
    use_camera: bool = True
    """subscribe to the camera (False: observations carry no image)."""
    camera_hfov_deg: float = positive(180.0, 360.0, "deg")
    """horizontal field of view of the image, for the target detector."""
    lidar_yaw_deg: float = bounded(0.0, -360.0, 360.0, unit="deg")
    """yaw of the scanner on the base (180 for a LiDAR mounted backwards)."""
    null_range: str = choice("nan", "nan", "inf")
    """what a null range means: 'nan' (invalid, fail closed) or 'inf' (no return)."""
    max_linear_mps: float = bounded(0.2, 0.01, 3.0, unit="m/s")
    """speed limit of every Move."""
    max_angular_dps: float = bounded(60.0, 1.0, 720.0, unit="deg/s")
    """turn-rate limit of every Turn."""
    linear_accel_mps2: float = bounded(0.5, 0.01, 20.0, unit="m/s^2")
    """acceleration limit of the speed profile."""
    angular_accel_dps2: float = bounded(180.0, 1.0, 7200.0, unit="deg/s^2")
    """angular acceleration limit of the turn profile."""
    stop_distance_m: float = positive(0.15, 5.0, "m")
    """reactive stop: the clearance kept in the direction of travel."""
    sector_half_deg: float = positive(30.0, 180.0, "deg")
    """reactive stop: half-width of the sector watched ahead (or behind)."""
    decel_mps2: float = bounded(0.5, 0.01, 20.0, unit="m/s^2")
    """reactive stop: braking deceleration assumed when the stop distance grows with speed."""
    contact_m: float = bounded(0.11, 0.0, 5.0, unit="m")
    """a range this short counts as contact (a collision)."""
    stale_after_s: float = positive(0.5, 60.0, "s")
    """watchdog: a scan or odometry older than this during motion stops the robot."""
    sensor_timeout_s: float = positive(2.0, 600.0, "s")
    """how long observe() waits for fresh sensors before a RobotError."""
    settle_s: float = bounded(0.25, 0.0, 60.0, unit="s")
    """pause after each motion before the next observation counts as fresh."""
    control_hz: float = bounded(25.0, 1.0, 1000.0, unit="Hz")
    """rate of velocity commands during a Move or Turn."""

    def __post_init__(self) -> None:
        check_fields(self, self.LABEL)
        require(self.contact_m < self.stop_distance_m, "contact_m",
                f"{self.LABEL} contact_m={show(self.contact_m)}: must be below stop_distance_m "
                f"({show(self.stop_distance_m)} m), or the reactive stop fires only after contact")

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
        self._limits, self._safety = s.limits(), s.safety()
        self._lock = threading.Lock()
        self._scan: np.ndarray | None = None
        self._scan_max = 8.0
        self._image: np.ndarray | None = None
        self._pose: Pose | None = None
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
        self._refused: str | None = None  # why the velocity guard refused a velocity (the trial fails)
        self.clock: Callable[[], float] = time.monotonic
        """the closed loop's clock (a test may drive the loop on simulated time)."""
        self.sleep: Callable[[float], None] = time.sleep
        """the closed loop's sleep."""

    # ---- the transport (subclasses) --------------------------------------------------------
    def _connected(self) -> bool:
        raise NotImplementedError

    def _publish_twist(self, v: float, w: float) -> None:
        raise NotImplementedError

    def _close_transport(self) -> None:
        raise NotImplementedError

    def _start(self, after: float = 0.0, timeout_s: float | None = None) -> None:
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

    def _on_scan(self, msg: dict[str, Any]) -> None:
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

    def _on_odom(self, msg: dict[str, Any]) -> None:
        try:
            pose = odometry_to_pose(msg)
        except (ValueError, TypeError, KeyError) as exc:
            self._record("odometry", exc)
            return
        with self._lock:
            self._pose, self._t["odom"] = pose, time.monotonic()
        self.watchdog.feed("odom")

    def _on_image(self, msg: dict[str, Any]) -> None:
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
        """Publish a velocity; zero whenever the Stop latch is set.

        The velocity guard stands in front of the publisher: a velocity that is not finite or
        is beyond the limits is never sent; zero goes out instead, the Stop latch is set and
        :meth:`fault` reports why (the command, and with it the trial, fails).
        """
        lim = self._limits
        v, w, refused = guard_velocity(linear_mps, angular_rps, lim.max_linear_mps, lim.max_angular_rps)
        if refused is not None:
            with self._lock:
                self._refused = self._refused or refused
            self.latch.request(refused)
        v, w = self.latch.gate(v, w)
        if self._connected():
            self._publish_twist(v, w)

    def latest_pose(self) -> Pose:
        """The last odometry pose (RobotError before the first message)."""
        with self._lock:
            if self._pose is None:
                raise RobotError("no odometry received")
            return self._pose

    def latest_scan(self) -> np.ndarray | None:
        """The last converted scan."""
        with self._lock:
            return self._scan

    def fault(self) -> str | None:
        """A refused velocity, a fatal watchdog trip (lost link, stale sensor), if any, as a message."""
        with self._lock:
            refused = self._refused
        if refused is not None:
            return refused
        trip = self.watchdog.last_trip
        if trip is not None and trip.fatal and trip.time_s >= self._cmd_started:
            return f"watchdog stopped the robot: {trip.reason}"
        if not self._connected():
            return "connection to the robot lost"
        return None

    # ---- Robot protocol -------------------------------------------------------------------------
    def _wait_fresh(self, after: float, timeout_s: float | None = None) -> None:
        """Wait for every sensor to report after ``after`` and within the last ``sensor_timeout_s``
        (a robot that went silent, as a dead ROS 2 node does, has no connection to lose)."""
        s = self.settings
        need = ["scan", "odom"] + (["image"] if s.use_camera else [])
        after = max(after, time.monotonic() - s.sensor_timeout_s)
        wait = s.sensor_timeout_s if timeout_s is None else timeout_s
        deadline = Deadline(wait)
        while True:
            if not self._connected():
                self.watchdog.send_zero()
                raise RobotError("connection to the robot lost")
            with self._lock:
                missing = [k for k in need if self._t.get(k, -1.0) <= after]
            if not missing:
                return
            if deadline.expired():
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

    def execute(self, command: Command) -> Execution:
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
            with self._lock:
                refused = self._refused
            if refused is not None:  # the guard refused a velocity: this robot drives no more
                raise RobotError(refused)
            self.latch.rearm()
            budget = dog.budget_for(self._limits.nominal_s(command))
            dog.arm(budget + 1.0, ("scan", "odom"))
            try:
                res = run_closed_loop(command, self, self._limits, self._safety, self.latch, budget_s=budget,
                                      clock=self.clock, sleep=self.sleep)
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

    def target_reached(self) -> bool | None:
        """No ground truth on a real robot."""
        return None

    def describe(self) -> dict[str, Any]:
        """The connection and safety settings (no scene layout is known)."""
        return {"robot": self.kind, "settings": asdict(self.settings)}

    def close(self) -> None:
        """Zero velocity, then release the transport."""
        if self._started:
            self.watchdog.stop()
            if self._connected():
                self.watchdog.send_zero()
        self._close_transport()
