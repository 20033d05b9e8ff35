"""Robot ``eyesim``: the EyeSim VR simulator (or an EyeBot) through RoBIOS (module ``eye``).

``eye`` comes from the ``eyesim-python`` package; it loads ``libeyesim.so`` from the
EyeSim installation, so it is imported only when a robot is created (or injected with
``EyeSimRobot(eye=module)``, as the tests do). Sensors: ``LIDARGet`` (mm, index 180 straight
ahead, clockwise by default: see ``lidar_clockwise``), ``CAMGet`` at QVGA (320x240 RGB),
odometry from ``VWGetPosition`` (mm, mm, degrees counter-clockwise). Motion: ``VWStraight``
/ ``VWTurn`` (the robot's own controller), polled with ``VWDone`` so that the reactive
stop can end a Move with ``VWSetSpeed(0, 0)`` (a blocking ``VWWait`` could not), and
``VWStalled`` for contacts. ``SIMGetRobot`` gives the ground-truth pose in ``extra``;
with ``target_id`` set, ``SIMGetObject`` makes ``target_reached`` a ground-truth judge.

Settings (:class:`EyeSimSettings`): defaults, the TOML file named by
``NAVGUARD_EYESIM_CONFIG`` (table ``[eyesim]``), env vars ``NAVGUARD_EYESIM_<FIELD>``,
keyword arguments.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import numpy as np

from navguard.errors import NavguardError, RobotError
from navguard.robots.base import ROBOTS
from navguard.robots.conversions import eyesim_camera_to_rgb, eyesim_lidar_to_360, int_value
from navguard.robots.limits import MAX_WAIT_S, Deadline, bounded, check_fields, guard_velocity, positive, require, show
from navguard.robots.motion import Progress, load_config
from navguard.robots.safety import SafetyConfig, StopLatch, Watchdog, path_obstacle
from navguard.types import Collision, Command, Execution, Move, Observation, Pose, Stop, Turn, wrap_angle


@dataclass(frozen=True)
class EyeSimSettings:
    """EyeSim/RoBIOS settings: speeds in mm/s and deg/s (RoBIOS units), distances in metres."""

    robot_id: int = bounded(1, 1, 2**31 - 1)
    """the robot's id in EyeSim (``SIMGetRobot``)."""
    target_id: int = bounded(0, 0, 2**31 - 1)
    """the can's SIM object id; 0: no ground-truth judge."""
    reach_m: float = positive(0.30, 10.0, "m")
    """ground truth: the can counts as reached within this distance."""
    lidar_clockwise: bool = True
    """``LIDARGet`` indices increase clockwise seen from above."""
    lidar_max_range_mm: float = positive(9999.0, 1.0e6, "mm")
    """a reading this long or longer is no return."""
    camera: bool = True
    """use the camera."""
    camera_hfov_deg: float = positive(180.0, 360.0, "deg")
    """horizontal field of view of the image, for the target detector."""
    linear_speed_mm_s: int = bounded(300, 1, 3000, unit="mm/s")
    """speed of every ``VWStraight`` (also its limit)."""
    angular_speed_dps: int = bounded(90, 1, 720, unit="deg/s")
    """turn rate of every ``VWTurn`` (also its limit)."""
    poll_s: float = positive(0.02, 1.0, "s")
    """how often a running motion is checked."""
    stop_distance_m: float = positive(0.15, 5.0, "m")
    """reactive stop: the clearance kept in the direction of travel."""
    sector_half_deg: float = positive(30.0, 180.0, "deg")
    """reactive stop: half-width of the sector watched."""
    contact_m: float = bounded(0.11, 0.0, 5.0, unit="m")
    """a range this short counts as contact (a collision)."""
    budget_factor: float = bounded(2.0, 1.0, 100.0)
    """a command may take this many times its nominal time..."""
    budget_grace_s: float = bounded(2.0, 0.0, 600.0, unit="s")
    """...plus this many seconds."""
    settle_s: float = bounded(0.05, 0.0, 60.0, unit="s")
    """pause after each motion before the odometry is read."""

    LABEL: ClassVar[str] = "eyesim"

    def __post_init__(self) -> None:
        check_fields(self, self.LABEL)
        require(self.contact_m < self.stop_distance_m, "contact_m",
                f"eyesim contact_m={show(self.contact_m)}: must be below stop_distance_m "
                f"({show(self.stop_distance_m)} m), or the reactive stop fires only after contact")

    def safety(self) -> SafetyConfig:
        """The safety thresholds these settings describe."""
        return SafetyConfig(stop_distance_m=self.stop_distance_m, sector_half_deg=self.sector_half_deg,
                            contact_m=self.contact_m, budget_factor=self.budget_factor,
                            budget_grace_s=self.budget_grace_s)


def _load_eye() -> Any:
    try:
        import eye
    except ImportError as exc:
        raise RobotError("robot 'eyesim' needs eyesim-python: pip install 'navguard[eyesim]'") from exc
    except OSError as exc:  # eyesim-python loads libeyesim.so at import
        raise RobotError(f"eyesim-python is installed but EyeSim's library is not loadable ({exc}); "
                         "start it from an EyeSim installation (LD_LIBRARY_PATH with libeyesim.so)") from exc
    return eye


class EyeSimRobot:
    """An EyeSim (or EyeBot) robot behind RoBIOS; implements the Robot protocol.

    Every RoBIOS call goes through :meth:`_call`, which turns a failure (lost simulator,
    library error) into RobotError after trying ``VWSetSpeed(0, 0)``. :attr:`safety_events`
    lists every stop and why.
    """

    def __init__(self, settings: EyeSimSettings | None = None, *, eye: Any = None) -> None:
        self.settings = s = settings or EyeSimSettings()
        self.eye = eye if eye is not None else _load_eye()
        self._safety = s.safety()
        self.latch = StopLatch()
        self.watchdog = Watchdog(self._zero, self.latch, self._safety)
        self.safety_events: list[str] = []
        self._t0 = time.monotonic()
        self._width = self._height = 0
        if s.camera:
            qvga = getattr(self.eye, "QVGA", 1)
            self._call("CAMInit", qvga)
            self._width, self._height = int(getattr(self.eye, "QVGA_X", 320)), int(getattr(self.eye, "QVGA_Y", 240))

    # ---- RoBIOS access ------------------------------------------------------------------------
    def _zero(self) -> None:
        self.eye.VWSetSpeed(0, 0)

    def _refused(self, name: str, args: tuple[Any, ...]) -> str | None:
        """The velocity guard for the RoBIOS calls that drive: the speed a ``VWStraight``,
        ``VWTurn`` or ``VWSetSpeed`` would set must be finite and within the settings' speeds,
        and a distance or angle finite; else the reason it is refused."""
        s = self.settings
        if name not in ("VWStraight", "VWTurn", "VWSetSpeed"):
            return None
        if len(args) != 2 or not all(isinstance(a, int) and not isinstance(a, bool) for a in args):
            return f"velocity guard: {name} takes two whole numbers (RoBIOS ints), got {args!r}"
        if name == "VWStraight":
            dist, lin, ang = args[0], abs(args[1]) / 1000.0, 0.0
        elif name == "VWTurn":
            dist, lin, ang = args[0], 0.0, math.radians(abs(args[1]))
        else:
            dist, lin, ang = 0, args[0] / 1000.0, math.radians(args[1])
        if abs(dist) > 100_000:
            return f"velocity guard: {name} distance or angle {dist!r} is beyond 100000"
        return guard_velocity(lin, ang, s.linear_speed_mm_s / 1000.0, math.radians(s.angular_speed_dps))[2]

    def _call(self, name: str, *args: Any) -> Any:
        refused = self._refused(name, args)
        if refused is not None:  # never sent: stop the wheels instead, and fail the command
            self.latch.request(refused)
            sent = self.watchdog.send_zero()
            msg = f"EyeSim {name}{args}: {refused} (zero velocity {'sent' if sent else 'NOT sent'})"
            self.safety_events.append(msg)
            raise RobotError(msg)
        try:
            return getattr(self.eye, name)(*args)
        except (OSError, RuntimeError, ValueError, AttributeError) as exc:
            sent = self.watchdog.send_zero() if name != "VWSetSpeed" else False
            msg = f"EyeSim {name} failed: {type(exc).__name__}: {exc} (zero velocity {'sent' if sent else 'NOT sent'})"
            self.safety_events.append(msg)
            raise RobotError(msg) from exc

    def _odom(self) -> Pose:
        x, y, phi = (int_value(v) for v in self._call("VWGetPosition"))
        return Pose(x=x / 1000.0, y=y / 1000.0, theta=wrap_angle(math.radians(phi)))

    def _scan(self) -> np.ndarray:
        s = self.settings
        return eyesim_lidar_to_360(list(self._call("LIDARGet")), clockwise=s.lidar_clockwise,
                                   max_range_mm=s.lidar_max_range_mm)

    def sim_pose(self) -> Pose | None:
        """Ground truth from ``SIMGetRobot`` (EyeSim only), or None when unavailable."""
        if not hasattr(self.eye, "SIMGetRobot"):
            return None
        x, y, _z, phi = (int_value(v) for v in self._call("SIMGetRobot", self.settings.robot_id))
        return Pose(x=x / 1000.0, y=y / 1000.0, theta=wrap_angle(math.radians(phi)))

    # ---- Robot protocol -------------------------------------------------------------------------
    def observe(self) -> Observation:
        """Odometry pose, LiDAR and the QVGA camera; ``extra['sim_pose_mm_deg']`` is ground truth."""
        pose, scan = self._odom(), self._scan()
        cam = None
        if self.settings.camera:
            cam = eyesim_camera_to_rgb(self._call("CAMGet"), self._width, self._height)
        truth = self.sim_pose()
        extra = {"robot": "eyesim"} | ({"sim_pose_mm_deg": truth.to_mm_deg()} if truth else {})
        return Observation(time_s=time.monotonic() - self._t0, pose=pose, lidar_m=scan, camera=cam,
                           camera_hfov_deg=self.settings.camera_hfov_deg,
                           lidar_max_range_m=self.settings.lidar_max_range_mm / 1000.0, extra=extra)

    def execute(self, command: Command) -> Execution:
        """Start VWStraight/VWTurn, poll it with the reactive stop and the time budget, report odometry."""
        start = self._odom()
        if isinstance(command, Stop):
            self.latch.request("Stop command")
            self._call("VWSetSpeed", 0, 0)
            return Execution(command=command, moved_m=0.0, turned_rad=0.0, collided=False, pose=start,
                             duration_s=0.0)
        if not isinstance(command, (Move, Turn)):
            raise RobotError(f"unknown command {command!r}")
        s = self.settings
        self.latch.rearm()
        t0 = time.monotonic()
        is_move = isinstance(command, Move)
        speed = s.linear_speed_mm_s / 1000.0 if is_move else math.radians(s.angular_speed_dps)
        nominal = (abs(command.signed_m) if isinstance(command, Move) else abs(command.radians)) / speed
        budget = self.watchdog.budget_for(nominal)
        self.watchdog.arm(budget)
        hard = Deadline(min(budget + 1.0, MAX_WAIT_S))  # the poll loop ends even if the watchdog missed it
        reason, collided = None, False
        try:
            if isinstance(command, Move):
                self._call("VWStraight", int(round(command.signed_m * 1000)), s.linear_speed_mm_s)
                direction = 1 if command.direction == "forward" else -1
            else:
                self._call("VWTurn", int(round(command.angle_deg)), s.angular_speed_dps)
                direction = 0
            while True:
                trip = self.watchdog.check()
                if trip is not None:
                    self.watchdog.trip(trip)
                    reason = f"watchdog: {trip.reason}"
                    break
                if is_move:
                    hit = path_obstacle(self._scan(), direction, speed, self._safety)
                    if hit is not None:
                        reason = hit.describe(direction)
                        collided = bool(math.isfinite(hit.range_m) and hit.range_m < s.contact_m)
                        self.latch.request(reason)
                        self._call("VWSetSpeed", 0, 0)
                        break
                if hasattr(self.eye, "VWStalled") and self._call("VWStalled"):
                    reason, collided = "stalled (VWStalled): the robot is blocked", True
                    self._call("VWSetSpeed", 0, 0)
                    break
                if self._call("VWDone"):
                    break
                if hard.expired():
                    self._call("VWSetSpeed", 0, 0)
                    reason = f"command overran its time budget ({budget:.1f} s)"
                    break
                time.sleep(s.poll_s)
        except BaseException as exc:
            self.latch.request(f"error: {type(exc).__name__}")
            self.watchdog.send_zero()
            if isinstance(exc, NavguardError) or not isinstance(exc, Exception):
                raise
            raise RobotError(f"{type(exc).__name__} while executing {command}: {exc}") from exc
        finally:
            self.watchdog.disarm()
        time.sleep(s.settle_s)
        end = self._odom()
        moved, turned = Progress(start).update(end)
        if reason:
            self.safety_events.append(f"{command}: {reason}")
        col = Collision(what="obstacle", kind="other", x=end.x, y=end.y) if collided else None
        return Execution(command=command, moved_m=moved if is_move else 0.0, turned_rad=0.0 if is_move else turned,
                         collided=collided, collision=col, pose=end, duration_s=time.monotonic() - t0,
                         stopped_reason=reason)

    def idle(self, seconds: float) -> None:
        """Hold still (the brain's latency already passed in wall time)."""
        if seconds < 0:
            raise ValueError("idle seconds must be >= 0")
        self._call("VWSetSpeed", 0, 0)

    def target_reached(self) -> bool | None:
        """Ground truth when ``target_id`` names the can's SIM object, else None (sensor judge)."""
        if not self.settings.target_id:
            return None
        p = self.sim_pose()
        obj = self._call("SIMGetObject", self.settings.target_id)
        tx, ty = int_value(obj[0]) / 1000.0, int_value(obj[1]) / 1000.0
        return p is not None and math.hypot(p.x - tx, p.y - ty) < self.settings.reach_m

    def describe(self) -> dict[str, Any]:
        """The settings and the ground-truth start pose (when EyeSim reports it)."""
        truth = self.sim_pose()
        return {"robot": "eyesim", "settings": asdict(self.settings),
                "sim_pose_mm_deg": truth.to_mm_deg() if truth else None}

    def close(self) -> None:
        """Stop the wheels and release the camera."""
        self._call("VWSetSpeed", 0, 0)
        if self.settings.camera and hasattr(self.eye, "CAMRelease"):
            self._call("CAMRelease")


@ROBOTS.register_settings("eyesim")
def eyesim_settings(arg: str | None = None, **overrides: Any) -> EyeSimSettings:
    """The validated settings of robot string ``eyesim[:ROBOT_ID]``: defaults < ``[eyesim]`` of
    ``$NAVGUARD_EYESIM_CONFIG`` < ``NAVGUARD_EYESIM_*`` < the robot id < ``overrides``."""
    if arg:
        overrides = {"robot_id": arg, **overrides}
    return load_config(EyeSimSettings, env_prefix="NAVGUARD_EYESIM_", toml_section="eyesim",
                       config_env="NAVGUARD_EYESIM_CONFIG", overrides=overrides)


@ROBOTS.register("eyesim", "eye")
def make_eyesim(*, world: str = "", seed: int = 0, arg: str | None = None, eye: Any = None,
                **overrides: Any) -> EyeSimRobot:
    """Factory: ``eyesim`` or ``eyesim:ROBOT_ID``; world and seed are ignored (EyeSim owns the scene)."""
    return EyeSimRobot(eyesim_settings(arg, **overrides), eye=eye)
