"""The MuJoCo simulator: a kinematic robot with a 360-ray LiDAR and a stitched 180-degree camera.

The robot (a cylinder on slide-x, slide-y and hinge-z joints) is placed kinematically:
each command is carried out in small sub-steps (~1 cm, ~2 degrees), with a contact test
after each; the first contact stops the motion and the robot backs off to the last
contact-free sub-step. Simulated time advances by distance / speed or angle / turn rate;
lab bots move on kinematic paths at every sub-step and during :meth:`Simulator.idle`.

Contacts (the robot's and the lab bots' bounces) are decided analytically in pure Python
floats (:mod:`navguard.world.contact`); MuJoCo only casts the LiDAR rays and renders the
camera. So the same scenario and commands give the same trial, bit for bit, on any x86-64
CPU with the pinned versions (``docs/reproducibility.md``).
"""

from __future__ import annotations

import math
import os
import warnings
from typing import Any

import numpy as np

from navguard.world._gl import configure_gl

configure_gl()
import mujoco  # noqa: E402  (MUJOCO_GL must be set first)

from navguard.errors import RobotError  # noqa: E402
from navguard.types import LIDAR_RAYS, Collision, Command, Execution, Move, Observation, Pose, Stop, Turn, wrap_angle  # noqa: E402
from navguard.world.clearance import FreeSpace, Mover, circles_apart, free_run  # noqa: E402
from navguard.world.contact import ROBOT_Z_M, Contact, Cylinder, contacts, reflect, static_shapes  # noqa: E402
from navguard.world.labbot_motion import LabBotState, bot_mover, coast_bounce, coast_patrol  # noqa: E402
from navguard.world.mjcf import LIDAR_HEIGHT_M, build_mjcf  # noqa: E402
from navguard.world.render import StitchedCamera  # noqa: E402
from navguard.world.scenario import LABBOT_SIZE_M, REACH_M, Scenario  # noqa: E402

MOVE_SUBSTEP_M = 0.01
TURN_SUBSTEP_RAD = math.radians(2.0)
_GL_WARNED = False


def _kind(name: str) -> Any:  # one of Collision.kind's literals
    for prefix, kind in (("wall_", "wall"), ("ball_", "ball"), ("labbot_", "labbot")):
        if name.startswith(prefix):
            return kind
    return "can" if name == "can" else "other"


class Simulator:
    """A MuJoCo scene built from a :class:`Scenario`; implements the Robot protocol.

    Defaults: robot radius from the scenario (0.09 m), Move at 0.3 m/s, Turn at 90 deg/s,
    LiDAR max range 8 m (from the robot centre, +inf beyond), camera 320x240 with 180 deg
    HFOV (two 90 deg cameras side by side). ``think_time_s`` is the default for
    :meth:`idle` when it is called with ``None``; nothing applies it automatically.
    With ``camera=False`` or when no OpenGL backend works, observations carry no image.

    ``labbots_yield`` (default True): a lab bot whose next step would touch the robot turns
    back instead, as a real lab robot with bumpers or its own obstacle stop would, so a
    collision always means the robot drove into something. With False, a bot that drives
    into the robot counts as the robot's collision (reported by the next ``execute``).
    """

    def __init__(self, scenario: Scenario, *, camera: bool = True, move_speed_mps: float = 0.3,
                 turn_rate_dps: float = 90.0, think_time_s: float = 0.0, lidar_max_range_m: float = 8.0,
                 camera_width: int = 320, camera_height: int = 240, camera_hfov_deg: float = 180.0,
                 labbots_yield: bool = True) -> None:
        if move_speed_mps <= 0 or turn_rate_dps <= 0 or lidar_max_range_m <= 0:
            raise ValueError("speeds and LiDAR range must be positive")
        if camera_width % 2 or not (0 < camera_hfov_deg < 360):
            raise ValueError("camera_width must be even and camera_hfov_deg in (0, 360)")
        self.scenario = scenario
        self.labbots_yield = labbots_yield
        self.move_speed_mps = move_speed_mps
        self.turn_rate_rps = math.radians(turn_rate_dps)
        self.think_time_s = think_time_s
        self.lidar_max_range_m = lidar_max_range_m
        self.camera_hfov_deg = camera_hfov_deg
        self.camera_size = (camera_width, camera_height)
        xml = build_mjcf(scenario, camera_hfov_deg=camera_hfov_deg, camera_width=camera_width,
                         camera_height=camera_height)
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._static = static_shapes(scenario)
        self._free = FreeSpace(self._static)  # proves "no contact" cheaply; the exact test decides the rest
        self._robot_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "robot")
        self._robot_qadr = int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "robot_x")])
        self._bots = []
        for b in scenario.labbots:
            qadr = int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"{b.name}_x")])
            self._bots.append(LabBotState(b, qadr, b.x, b.y, b.heading_rad))
        self._ray_group = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
        self._ray_geom = np.zeros(LIDAR_RAYS, dtype=np.int32)
        self._ray_dist = np.zeros(LIDAR_RAYS, dtype=np.float64)
        self._bearings = np.radians(np.arange(LIDAR_RAYS, dtype=np.float64))
        self._ray_heading, self._ray_vec = math.nan, np.zeros(3 * LIDAR_RAYS)
        self._renderer: StitchedCamera | None = None
        if camera:
            self._renderer = self._make_renderer(camera_width // 2, camera_height)
        self._synced = False  # MuJoCo's kinematics match qpos (rays and frames need it)
        self.collision_log: list[dict[str, Any]] = []
        """Every contact so far: time_s, what, kind, x, y, during ('move'|'turn'|'idle')."""
        self.reset()

    # ---- set-up -------------------------------------------------------------------------
    def _make_renderer(self, width: int, height: int) -> StitchedCamera | None:
        global _GL_WARNED
        try:
            return StitchedCamera(self.model, ("cam_left", "cam_right"), width, height)
        except Exception as exc:  # any GL failure: degrade to no camera, loudly, once
            if not _GL_WARNED:
                warnings.warn(f"navguard: no OpenGL for MuJoCo (MUJOCO_GL={os.environ.get('MUJOCO_GL')}: "
                              f"{type(exc).__name__}: {exc}); running without camera", RuntimeWarning, stacklevel=3)
                _GL_WARNED = True
            return None

    @property
    def has_camera(self) -> bool:
        """True when frames can be rendered."""
        return self._renderer is not None

    def reset(self) -> None:
        """Put the robot and the lab bots back at their start; clock to 0; forget collisions."""
        s = self.scenario.robot_start
        self.time_s = 0.0
        self._pending: list[Collision] = []
        self.collision_log.clear()
        for bot in self._bots:
            b = bot.spec
            bot.x, bot.y, bot.heading, bot.target, bot.step_dir = b.x, b.y, b.heading_rad, 1, 1
            self._set_bot(bot, bot.x, bot.y, bot.heading)
        self.set_robot_pose(s.x, s.y, s.theta)

    def set_robot_pose(self, x: float, y: float, theta: float) -> None:
        """Place the robot (metres, radians) without checking contacts (tests, resets)."""
        q = self.data.qpos
        q[self._robot_qadr:self._robot_qadr + 3] = (x, y, wrap_angle(theta))
        self._synced = False

    def _set_bot(self, bot: LabBotState, x: float, y: float, yaw: float) -> None:
        """Note a lab bot's pose; MuJoCo's qpos gets it at the next :meth:`_sync` (only rays and frames read it)."""
        bot.x, bot.y, bot.heading = x, y, yaw
        self._synced = False

    def _sync(self) -> None:
        """Bring MuJoCo's geom and camera poses up to date with the lab bots and qpos (before a ray cast or a frame)."""
        if not self._synced:
            q = self.data.qpos
            for bot in self._bots:
                q[bot.qadr:bot.qadr + 3] = (bot.x, bot.y, bot.heading)
            mujoco.mj_forward(self.model, self.data)
            self._synced = True

    @property
    def pose(self) -> Pose:
        """The robot's current pose."""
        x, y, th = self.data.qpos[self._robot_qadr:self._robot_qadr + 3]
        return Pose(x=float(x), y=float(y), theta=wrap_angle(float(th)))

    def labbot_poses(self) -> list[tuple[str, float, float, float]]:
        """Current (name, x, y, heading) of every lab bot."""
        return [(b.spec.name, b.x, b.y, b.heading) for b in self._bots]

    # ---- sensors ------------------------------------------------------------------------
    def scan(self) -> np.ndarray:
        """360 LiDAR ranges in metres from the robot centre; +inf beyond the max range."""
        self._sync()
        x, y, th = (float(v) for v in self.data.qpos[self._robot_qadr:self._robot_qadr + 3])
        if self._ray_heading != th:  # ray directions from libm's cos/sin, one ray at a time (kept per heading)
            vec = np.zeros(3 * LIDAR_RAYS)
            for i, b in enumerate(self._bearings.tolist()):
                vec[3 * i], vec[3 * i + 1] = math.cos(th + b), math.sin(th + b)
            self._ray_vec, self._ray_heading = vec, th
        vec = self._ray_vec
        pnt = np.array([x, y, LIDAR_HEIGHT_M])
        mujoco.mj_multiRay(self.model, self.data, pnt, vec, self._ray_group, 1, self._robot_body,
                           self._ray_geom, self._ray_dist, None, LIDAR_RAYS, self.lidar_max_range_m)
        d = self._ray_dist.copy()
        d[(d < 0) | (d > self.lidar_max_range_m)] = math.inf
        return d

    def render_camera(self) -> np.ndarray | None:
        """The stitched front image (H, W, 3) uint8, left camera on the left; None without GL."""
        if self._renderer is None:
            return None
        self._sync()
        mujoco.mj_camlight(self.model, self.data)  # cameras follow the robot only after this
        return self._renderer.render(self.data)

    def observe(self) -> Observation:
        """Current pose, LiDAR and camera; ``extra['labbots_mm']`` holds lab-bot poses."""
        bots = [[round(x * 1000, 1), round(y * 1000, 1), round(math.degrees(h), 2)]
                for _, x, y, h in self.labbot_poses()]
        return Observation(time_s=self.time_s, pose=self.pose, lidar_m=self.scan(), camera=self.render_camera(),
                           camera_hfov_deg=self.camera_hfov_deg, lidar_max_range_m=self.lidar_max_range_m,
                           extra={"labbots_mm": bots})

    # ---- contacts (analytic: world/contact.py) --------------------------------------------
    def _robot_shape(self) -> Cylinder:
        p = self.data.qpos[self._robot_qadr:self._robot_qadr + 2]
        return Cylinder("robot", float(p[0]), float(p[1]), self.scenario.robot_radius_m, *ROBOT_Z_M)

    def _bot_shape(self, bot: LabBotState, x: float, y: float) -> Cylinder:
        return Cylinder(bot.spec.name, x, y, bot.hull, 0.0, LABBOT_SIZE_M[2])

    def _robot_contacts(self) -> list[Contact]:
        """What the robot touches now: walls, can, balls, then lab bots (in the scenario's order)."""
        x, y = (float(v) for v in self.data.qpos[self._robot_qadr:self._robot_qadr + 2])
        r = self.scenario.robot_radius_m
        if self._free.clear_of_static("robot", x, y, r) and circles_apart(
                x, y, r, [(b.x, b.y, b.hull) for b in self._bots]):
            return []
        bots = [self._bot_shape(b, b.x, b.y) for b in self._bots]
        return contacts(self._robot_shape(), [*self._static, *bots])

    def _collision(self, name: str, x: float, y: float, during: str) -> Collision:
        col = Collision(what=name, kind=_kind(name), x=float(x), y=float(y))
        self.collision_log.append({"time_s": round(self.time_s, 4), "what": name, "kind": col.kind,
                                   "x": col.x, "y": col.y, "during": during})
        return col

    # ---- lab bots -----------------------------------------------------------------------
    def _step_bots(self, dt: float, during: str) -> Collision | None:
        """Advance every lab bot by ``dt`` seconds; returns a collision if one hit the robot."""
        hit = None
        for bot in self._bots:
            b = bot.spec
            if b.speed_mps <= 0 or dt <= 0:
                continue
            nx, ny, heading = self._propose(bot, b.speed_mps * dt)
            if self._surely_free(bot, nx, ny):
                self._set_bot(bot, nx, ny, heading)
                if b.motion == "patrol" and math.hypot(*self._wp(bot)) < 1e-9:
                    bot.target = (bot.target + bot.step_dir) % len(b.waypoints)
                continue
            others = [self._robot_shape(), *self._static,
                      *(self._bot_shape(o, o.x, o.y) for o in self._bots if o is not bot)]
            touching = contacts(self._bot_shape(bot, nx, ny), others)
            if not touching:
                self._set_bot(bot, nx, ny, heading)
                if b.motion == "patrol" and math.hypot(*self._wp(bot)) < 1e-9:
                    bot.target = (bot.target + bot.step_dir) % len(b.waypoints)
                continue
            robot_hits = [c for c in touching if c.other == "robot"]
            first = robot_hits[0] if robot_hits else touching[0]
            if robot_hits and not self.labbots_yield:
                rp = self.pose
                robot_col = self._collision(bot.spec.name, rp.x, rp.y, during)
                hit = hit or robot_col
            if b.motion == "bounce":
                bot.heading = reflect(bot.heading, first.nx, first.ny)
            else:  # patrol: turn back towards the previous waypoint
                bot.step_dir = -bot.step_dir
                bot.target = (bot.target + bot.step_dir) % len(b.waypoints)
            self._set_bot(bot, bot.x, bot.y, bot.heading)
        return hit

    def _surely_free(self, bot: LabBotState, x: float, y: float) -> bool:
        """True when lab bot ``bot`` at (x, y) surely touches nothing (False: the exact test decides)."""
        r = bot.hull
        if not self._free.clear_of_static(bot.spec.name, x, y, r):
            return False
        rx, ry = (float(v) for v in self.data.qpos[self._robot_qadr:self._robot_qadr + 2])
        movers = [(rx, ry, self.scenario.robot_radius_m)]
        movers += [(o.x, o.y, o.hull) for o in self._bots if o is not bot]
        return circles_apart(x, y, r, movers)

    def _wp(self, bot: LabBotState) -> tuple[float, float]:
        tx, ty = bot.spec.waypoints[bot.target]
        return tx - bot.x, ty - bot.y

    def _propose(self, bot: LabBotState, dist: float) -> tuple[float, float, float]:
        if bot.spec.motion == "bounce":
            return bot.x + dist * math.cos(bot.heading), bot.y + dist * math.sin(bot.heading), bot.heading
        dx, dy = self._wp(bot)
        L = math.hypot(dx, dy)
        if L < 1e-9:
            return bot.x, bot.y, bot.heading
        heading = math.atan2(dy, dx)
        if dist >= L:
            tx, ty = bot.spec.waypoints[bot.target]
            return tx, ty, heading
        return bot.x + dist * dx / L, bot.y + dist * dy / L, heading

    def idle(self, seconds: float | None = None) -> None:
        """Let time pass without moving (thinking time); lab bots keep moving."""
        seconds = self.think_time_s if seconds is None else float(seconds)
        if seconds < 0:
            raise ValueError("idle seconds must be >= 0")
        speed = max([b.spec.speed_mps for b in self._bots], default=0.0)
        n = max(1, math.ceil(seconds * speed / MOVE_SUBSTEP_M)) if speed > 0 else 1
        dt, k, tested = seconds / n, 0, 1
        while k < n:  # runs of sub-steps where no bot can touch anything coast; the rest are tested
            run = self._free_run(dt, n - k)
            if run > 0:
                self._coast(dt, run)
                k, tested = k + run, 1
                continue
            for _ in range(min(tested, n - k)):  # near something: tested sub-steps, more before the next try
                col = self._step_bots(dt, "idle")
                self.time_s += dt
                k += 1
                if col is not None:
                    self._pending.append(col)
            tested = min(2 * tested, 16)

    def _free_run(self, dt: float, limit: int, robot_reach: float | None = None,
                  robot_line: tuple[float, float, int] | None = None) -> int:
        """Sub-steps of ``dt`` (at most ``limit``) in which nothing can touch anything: the lab bots
        move, and the robot stays put (``robot_reach`` None) or its centre moves at most
        ``robot_reach`` metres a sub-step (it may turn in place: 0), along the unit direction
        (ux, uy) for n sub-steps when ``robot_line`` is (ux, uy, n)."""
        if dt <= 0:
            return limit if robot_reach is None else 0
        rx, ry = (float(v) for v in self.data.qpos[self._robot_qadr:self._robot_qadr + 2])
        robot = (rx, ry, self.scenario.robot_radius_m)
        movers = [bot_mover(b, b.spec.speed_mps * dt) for b in self._bots]
        if robot_reach is None:
            return free_run(movers, [robot], self._free, limit)
        # a positive reach, however small, makes free_run test the robot against the room too
        movers.append(Mover("robot", *robot, max(robot_reach, 1e-12), *(robot_line or (None, None, 0))))
        return free_run(movers, [], self._free, limit)

    def _coast(self, dt: float, run: int) -> None:
        """``run`` sub-steps of ``dt`` that :meth:`_free_run` proved free of contacts: each bot
        moves as :meth:`_step_bots` would move it, without the tests."""
        for bot in self._bots:
            b = bot.spec
            if b.speed_mps <= 0 or dt <= 0:
                continue
            if b.motion == "bounce":
                coast_bounce(bot, b.speed_mps * dt, run)
            else:
                coast_patrol(bot, b.speed_mps * dt, run)
            self._synced = False
        for _ in range(run):
            self.time_s += dt

    def drive(self, linear_mps: float, angular_rps: float, seconds: float) -> Collision | None:
        """Move with body velocity (v, w) for ``seconds`` (a velocity-driven base, e.g. ``ros2-sim``).

        Integrated in sub-steps of at most 1 cm and 2 degrees; lab bots move too. A sub-step
        that would touch something is refused, as a bumper stops a real base: the robot
        stays where it was and the contact is logged and returned.
        """
        v, w = float(linear_mps), float(angular_rps)
        if not all(math.isfinite(x) for x in (v, w, seconds)) or seconds < 0:
            raise ValueError(f"drive needs finite velocities and seconds >= 0, got v={v!r} m/s, w={w!r} rad/s, "
                             f"{seconds!r} s (robots.limits.guard_velocity stops such commands before a base)")
        n = max(1, math.ceil(max(abs(v * seconds) / MOVE_SUBSTEP_M, abs(w * seconds) / TURN_SUBSTEP_RAD)))
        dt = seconds / n
        for _ in range(n):
            hit = self._step_bots(dt, "drive")
            self.time_s += dt
            if hit is not None:
                return hit
            if v == 0.0 and w == 0.0:
                continue
            p = self.pose
            mid = p.theta + w * dt / 2.0  # translate along the sub-step's mean heading (second order)
            self.set_robot_pose(p.x + v * dt * math.cos(mid), p.y + v * dt * math.sin(mid), p.theta + w * dt)
            touching = self._robot_contacts()
            if touching:
                self.set_robot_pose(p.x, p.y, p.theta)
                return self._collision(touching[0].other, p.x, p.y, "drive")
        return None

    # ---- commands -----------------------------------------------------------------------
    def execute(self, command: Command) -> Execution:
        """Carry out one command in sub-steps; stop at the first contact and report it."""
        start = self.pose
        t0 = self.time_s
        pending = self._pending[0] if self._pending else None
        self._pending = []
        if isinstance(command, Stop):
            return Execution(command=command, moved_m=0.0, turned_rad=0.0, collided=pending is not None,
                             collision=pending, pose=start, duration_s=0.0,
                             stopped_reason=self._pending_reason(pending))
        if isinstance(command, Move):
            total, n = command.signed_m, max(1, math.ceil(abs(command.signed_m) / MOVE_SUBSTEP_M))
            dt, during = abs(total) / n / self.move_speed_mps, "move"
        elif isinstance(command, Turn):
            total, n = command.radians, max(1, math.ceil(abs(command.radians) / TURN_SUBSTEP_RAD))
            dt, during = abs(total) / n / self.turn_rate_rps, "turn"
        else:
            raise RobotError(f"unknown command {command!r}")
        done, collision, reason = 0.0, None, None
        cx, cy = math.cos(start.theta), math.sin(start.theta)
        reach = abs(total) / n if during == "move" else 0.0  # how far the robot's centre goes a sub-step
        k, tested, exact = 1, 1, 0
        while k <= n:
            if exact == 0:  # a run no contact can end coasts: the lab bots, then the robot to its last pose
                sign = math.copysign(1.0, total)
                line = (sign * cx, sign * cy, n - k + 1) if reach else None
                run = self._free_run(dt, n - k + 1, robot_reach=reach, robot_line=line)
                if run > 0:
                    self._coast(dt, run)
                    k += run
                    done = total * (k - 1) / n
                    if during == "move":
                        self.set_robot_pose(start.x + done * cx, start.y + done * cy, start.theta)
                    else:
                        self.set_robot_pose(start.x, start.y, start.theta + done)
                    tested = 1
                    continue
                exact, tested = tested, min(2 * tested, 16)
            exact -= 1
            hit = self._step_bots(dt, during)
            self.time_s += dt
            if hit is not None:
                collision, reason = hit, f"{hit.what} ran into the robot"
                break
            frac = total * k / n
            if during == "move":
                x, y, th = start.x + frac * cx, start.y + frac * cy, start.theta
            else:
                x, y, th = start.x, start.y, start.theta + frac
            self.set_robot_pose(x, y, th)
            touching = self._robot_contacts()
            if touching:
                collision = self._collision(touching[0].other, x, y, during)
                reason = f"contact with {collision.what}"
                prev = total * (k - 1) / n
                if during == "move":
                    self.set_robot_pose(start.x + prev * cx, start.y + prev * cy, start.theta)
                else:
                    self.set_robot_pose(start.x, start.y, start.theta + prev)
                break
            done = frac
            k += 1
        if collision is None and pending is not None:
            collision, reason = pending, self._pending_reason(pending)
        moved = done if during == "move" else 0.0
        turned = done if during == "turn" else 0.0
        return Execution(command=command, moved_m=moved, turned_rad=turned, collided=collision is not None,
                         collision=collision, pose=self.pose, duration_s=self.time_s - t0, stopped_reason=reason)

    @staticmethod
    def _pending_reason(col: Collision | None) -> str | None:
        return None if col is None else f"{col.what} ran into the robot before this command"

    # ---- judge and bookkeeping --------------------------------------------------------------
    def target_reached(self, reach_m: float = REACH_M) -> bool:
        """Ground truth: robot centre within ``reach_m`` (default 0.30 m) of the can centre."""
        p, c = self.pose, self.scenario.can
        return math.hypot(p.x - c.x, p.y - c.y) < reach_m

    def describe(self) -> dict[str, Any]:
        """The scene as a JSON-safe dict (mm, degrees) plus the simulator's settings."""
        d = self.scenario.describe()
        d["robot"] = "sim"
        d["sim"] = {"move_speed_mps": self.move_speed_mps, "turn_rate_dps": round(math.degrees(self.turn_rate_rps), 3),
                    "lidar_max_range_mm": self.lidar_max_range_m * 1000.0, "camera": self.has_camera,
                    "camera_size": list(self.camera_size), "camera_hfov_deg": self.camera_hfov_deg,
                    "reach_mm": REACH_M * 1000.0}
        return d

    def close(self) -> None:
        """Release the renderer (needed before interpreter exit with OSMesa)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
