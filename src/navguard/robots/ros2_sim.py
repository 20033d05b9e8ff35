"""``navguard ros2-sim``: a MuJoCo world served as a ROS 2 robot.

The simulator becomes a velocity-driven base on the ROS graph, as a real robot's driver is:
it publishes ``nav_msgs/Odometry`` (50 Hz, with covariances), ``sensor_msgs/LaserScan`` (10 Hz,
360 beams from ``angle_min = -pi`` counter-clockwise, range_min 0.02 m, +inf for no return, REP
103/117), ``sensor_msgs/Image`` (rgb8) and ``sensor_msgs/CompressedImage``
(``<image_topic>/compressed``) at 5 Hz in the camera's optical frame with ``sensor_msgs/CameraInfo``
beside them, ``tf2_msgs/TFMessage`` odom -> base_link on ``/tf`` and map -> odom and base_link ->
camera_link_optical on ``/tf_static`` (latched) when tf2_msgs is installed, and the static scene as
a latched ``nav_msgs/OccupancyGrid`` on ``/map`` in the ``map`` frame (REP 105). Every message is
built by :mod:`navguard.robots.ros_conventions`, as ``navguard export --mcap`` builds its
own. It moves from the last
``cmd_vel`` (Twist or TwistStamped), clamped to the speed limits, and a **command timeout**
zeroes the velocity when no command arrives for ``cmd_timeout_s``, as real drivers do: a
navguard process that dies mid-Move leaves the robot stopped. A contact blocks the motion
like a bumper (logged on stderr). Odometry is in the world frame of the scene.

Simulation control, which a real robot does not have: the served scene is published as JSON
on ``/navguard/scene`` (``std_msgs/String``, transient local, so a late subscriber gets it), and
a JSON ``{"world": ..., "seed": ..., "id": ...}`` on ``/navguard/reset`` rebuilds or resets the
scene, then republishes it with that ``id``. ``--robot ros2:sim_reset=true`` uses both, so every
trial of a sweep starts from its own world and seed.

``navguard run --robot ros2`` against it is the sim-to-real path end to end; rviz2 or
Foxglove can watch it. Everything runs on the main thread except rclpy's executor.
"""

from __future__ import annotations

import array
import json
import math
import signal
import sys
import threading
import time
import uuid
from dataclasses import asdict, dataclass
from typing import Any, ClassVar, TextIO

from navguard.errors import NavguardError
from navguard.robots import ros_conventions as rc
from navguard.robots.limits import TWIST_TYPES, bounded, check_fields, choice, guard_velocity, positive, ros_name
from navguard.robots.ros2 import NodeThread, import_rclpy, qos_profile
from navguard.robots.wire import RESET_CHARS, read_json_object
from navguard.world.presets import WORLD_NAMES, canonical_world


@dataclass(frozen=True)
class Ros2SimSettings:
    """What ``ros2-sim`` serves and how (rates in Hz, SI units unless the name says deg)."""

    LABEL: ClassVar[str] = "ros2-sim"

    world: str = choice("mixed", *WORLD_NAMES)
    """preset world (free, static, dynamic, mixed, scenario2)."""
    seed: int = bounded(0, 0, 2**32 - 1)
    """seed of the scene."""
    odom_hz: float = bounded(50.0, 1.0, 1000.0, unit="Hz")
    """odometry rate, which is also the physics rate."""
    scan_hz: float = bounded(10.0, 0.1, 1000.0, unit="Hz")
    """LaserScan rate."""
    image_hz: float = bounded(5.0, 0.0, 100.0, unit="Hz")
    """camera rate (0: no camera)."""
    cmd_timeout_s: float = positive(0.5, 60.0, "s")
    """zero velocity when no cmd_vel arrived for this long."""
    max_linear_mps: float = positive(0.3, 3.0, "m/s")
    """speed limit (the simulator's own Move speed)."""
    max_angular_dps: float = positive(90.0, 720.0, "deg/s")
    """turn-rate limit (the simulator's own Turn rate)."""
    scan_topic: str = ros_name("/scan")
    """LaserScan topic."""
    image_topic: str = ros_name("/camera/image_raw")
    """Image topic; the CompressedImage goes to ``<image_topic>/compressed``."""
    image_format: str = choice("png", "png", "jpeg")
    """format of the CompressedImage: png or jpeg."""
    odom_topic: str = ros_name("/odom")
    """Odometry topic."""
    cmd_vel_topic: str = ros_name("/cmd_vel")
    """velocity command topic."""
    cmd_vel_type: str = choice("geometry_msgs/Twist", *TWIST_TYPES)
    """``geometry_msgs/Twist`` or ``geometry_msgs/TwistStamped``."""
    odom_frame: str = ros_name("odom", "frame")
    """frame of the odometry (the scene's world frame)."""
    base_frame: str = ros_name("base_link", "frame")
    """the robot's frame (child of the odometry; the LiDAR sits at its origin)."""
    map_frame: str = ros_name("map", "frame")
    """frame of ``/map`` (REP 105), parent of the odometry frame (identity: the scene is both)."""
    camera_frame: str = ros_name("camera_link_optical", "frame")
    """the camera images' optical frame (REP 103: z forward, x right, y down), on the base at the camera's mount."""
    map_topic: str = ros_name("/map")
    """``nav_msgs/OccupancyGrid`` of the static scene (latched): walls, balls and the can."""
    map_resolution_m: float = bounded(0.02, 0.005, 1.0, unit="m")
    """cell size of that map."""
    scene_topic: str = ros_name("/navguard/scene")
    """where the served scene is published (JSON, transient local)."""
    reset_topic: str = ros_name("/navguard/reset")
    """where a reset request (JSON: world, seed, id) is read."""
    node_name: str = ros_name("navguard_sim", "node")
    """the node's name."""
    domain_id: int = bounded(-1, -1, 232)
    """ROS domain id; -1 takes ``ROS_DOMAIN_ID`` from the environment."""

    def __post_init__(self) -> None:
        check_fields(self, self.LABEL)

    def check(self) -> None:
        """ConfigError naming the first bad value (the constructor already ran it: kept for callers)."""
        check_fields(self, self.LABEL)


class Ros2Sim:
    """The served world. :meth:`run` until :meth:`stop` (or SIGINT/SIGTERM), then :meth:`close`."""

    def __init__(self, settings: Ros2SimSettings, *, log: TextIO = sys.stderr) -> None:
        settings.check()
        self.settings = s = settings
        self._log = log
        import_rclpy()
        from geometry_msgs.msg import Twist, TwistStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image, LaserScan

        self.sim = self._build(s.world, s.seed)
        self._msgs = {"scan": LaserScan, "odom": Odometry, "image": Image, "compressed": CompressedImage,
                      "camera_info": CameraInfo}
        self._lock = threading.Lock()
        self._cmd = (0.0, 0.0)
        self._cmd_t: float | None = None
        self.timeouts = 0
        self._stopping = threading.Event()
        self._ros = NodeThread(s.node_name, domain_id=s.domain_id)
        self.node = n = self._ros.node
        sensor, reliable = qos_profile("sensor_data"), qos_profile("reliable")
        self._pub = {"scan": n.create_publisher(LaserScan, s.scan_topic, sensor),
                     "image": n.create_publisher(Image, s.image_topic, sensor),
                     "compressed": n.create_publisher(CompressedImage, s.image_topic + "/compressed", sensor),
                     "camera_info": n.create_publisher(CameraInfo, rc.camera_info_topic(s.image_topic), sensor),
                     "odom": n.create_publisher(Odometry, s.odom_topic, reliable)}
        self._tf = self._tf_publisher()
        from std_msgs.msg import String

        self._string = String
        self._scene_pub = n.create_publisher(String, s.scene_topic, qos_profile("latched"))
        from nav_msgs.msg import OccupancyGrid

        self._map_cls = OccupancyGrid
        self._map_pub = n.create_publisher(OccupancyGrid, s.map_topic, qos_profile("latched"))
        self.sim_id = uuid.uuid4().hex
        """this server's identity, in every scene it publishes (a robot notices a second simulator)."""
        self._ros.subscribe(String, s.reset_topic, self._on_reset, qos_profile("reliable"), "reset")
        self._resets: list[dict[str, Any]] = []
        self.scene = (s.world, s.seed)
        stamped = s.cmd_vel_type.endswith("TwistStamped")
        self._ros.subscribe(TwistStamped if stamped else Twist, s.cmd_vel_topic,
                            lambda m: self._on_cmd(m.twist if stamped else m), qos_profile("best_effort"), "cmd_vel")
        self._ros.start()

    def _build(self, world: str, seed: int) -> Any:
        from navguard.world.presets import make_scenario
        from navguard.world.sim import Simulator

        return Simulator(make_scenario(world, seed), camera=self.settings.image_hz > 0)

    def _on_reset(self, msg: Any) -> None:
        """A reset request: a small JSON object ``{"world", "seed", "id"}``; anything else is logged and dropped."""
        try:
            req = read_json_object(msg.data or "{}", max_chars=RESET_CHARS)
            unknown = set(req) - {"world", "seed", "id"}
            if unknown:
                raise ValueError(f"unknown keys {sorted(unknown)}")
            if "world" in req and not isinstance(req["world"], str):
                raise ValueError("world must be a string")
            seed = req.get("seed", 0)
            if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= 2**32 - 1:
                raise ValueError(f"seed must be a whole number in 0..{2**32 - 1}")
            if req.get("id") is not None and not (isinstance(req["id"], str) and len(req["id"]) <= 64):
                raise ValueError("id must be a string of at most 64 characters")
        except ValueError as exc:
            self.say(f"reset request ignored: {str(exc)[:200]}")
            return
        with self._lock:
            self._resets.append(req)

    def _apply_resets(self) -> None:
        """Carry out queued reset requests (on the main thread, which owns the simulator)."""
        with self._lock:
            reqs, self._resets = self._resets, []
        for req in reqs:
            try:
                world = canonical_world(str(req.get("world", self.scene[0])))
                seed = int(req.get("seed", self.scene[1]))
                if (world, seed) != self.scene:
                    sim = self._build(world, seed)
                    self.sim.close()
                    self.sim, self.scene = sim, (world, seed)
                else:
                    self.sim.reset()
            except (NavguardError, ValueError, TypeError) as exc:
                self.say(f"reset request {req!r} refused: {exc}")
                continue
            with self._lock:
                self._cmd, self._cmd_t = (0.0, 0.0), None
            self.say(f"scene reset to world {world} seed {seed} (request {req.get('id')!r})")
            self.publish_scene(req.get("id"))

    def publish_scene(self, request_id: Any = None) -> None:
        """The served scene (and the reset request it answers) on the scene topic, and its map.

        The map goes first, so a client that waits for the scene's answer finds the map already there."""
        from navguard.world.occupancy import occupancy_grid

        grid = occupancy_grid(self.sim.scenario.describe(), self.settings.map_resolution_m)
        m = self._map_cls()
        m.header.stamp = m.info.map_load_time = self.node.get_clock().now().to_msg()
        m.header.frame_id = self.settings.map_frame
        m.info.resolution, m.info.width, m.info.height = grid.resolution_m, grid.cells.shape[1], grid.cells.shape[0]
        m.info.origin.position.x, m.info.origin.position.y = grid.origin_m
        m.info.origin.orientation.w = 1.0
        m.data = array.array("b", grid.cells.ravel().tobytes())
        self._map_pub.publish(m)
        self._scene_pub.publish(self._string(data=json.dumps({"id": request_id, "sim_id": self.sim_id,
                                                              "scene": self.describe()})))

    def _tf_publisher(self) -> Any:
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            self.say("tf2_msgs is not installed: no /tf (rviz2 needs a fixed frame of "
                     f"{self.settings.odom_frame!r}; Foxglove follows the message frames)")
            return None
        static = self.node.create_publisher(TFMessage, "/tf_static", qos_profile("latched"))
        s = self.settings
        now = self.node.get_clock().now().to_msg()
        fields = rc.static_transforms({"sec": now.sec, "nanosec": now.nanosec}, map_frame=s.map_frame,
                                      odom_frame=s.odom_frame, base_frame=s.base_frame,
                                      camera_frame=s.camera_frame if s.image_hz > 0 else None)
        static.publish(TFMessage(transforms=[_transform(t) for t in fields["transforms"]]))
        self._tf_static = static
        return self.node.create_publisher(TFMessage, "/tf", qos_profile("reliable"))

    def say(self, text: str) -> None:
        """One line on the log stream, with the simulated time."""
        self._log.write(f"ros2-sim [{self.sim.time_s:8.2f} s] {text}\n")
        self._log.flush()

    def _on_cmd(self, twist: Any) -> None:
        s = self.settings
        v, w = float(twist.linear.x), float(twist.angular.z)
        if not (math.isfinite(v) and math.isfinite(w)):
            v = w = 0.0  # a NaN or infinite command stops the base; it is never read as "full speed"
        v = max(-s.max_linear_mps, min(s.max_linear_mps, v))
        w_max = math.radians(s.max_angular_dps)
        w = max(-w_max, min(w_max, w))
        with self._lock:
            self._cmd, self._cmd_t = (v, w), time.monotonic()

    def velocity(self, now: float) -> tuple[float, float]:
        """The velocity the base executes now: the last command, or zero after the command timeout."""
        with self._lock:
            (v, w), t = self._cmd, self._cmd_t
            if t is not None and now - t > self.settings.cmd_timeout_s and (v, w) != (0.0, 0.0):
                self._cmd = (0.0, 0.0)
                self.timeouts += 1
                self.say(f"command timeout: no cmd_vel for {now - t:.2f} s "
                         f"(limit {self.settings.cmd_timeout_s:g} s); stopping the base")
                return 0.0, 0.0
            return v, w

    def drive(self, v: float, w: float, dt: float) -> tuple[float, float, Any]:
        """Drive the simulator for ``dt`` behind the velocity guard: a velocity that is not finite or
        beyond the limits is never executed (zero instead, and it is logged). Returns the velocity
        driven and the contact, if any."""
        s = self.settings
        v, w, refused = guard_velocity(v, w, s.max_linear_mps, math.radians(s.max_angular_dps))
        if refused is not None:  # _on_cmd clamps, so this means a bug upstream: the guard has the last word
            self.say(f"{refused}; the base stops")
        return v, w, self.sim.drive(v, w, dt)

    # ---- the loop ----------------------------------------------------------------------------
    def run(self, duration_s: float | None = None) -> None:
        """Serve at ``odom_hz`` until :meth:`stop`, a signal, or ``duration_s`` wall seconds."""
        s = self.settings
        world, seed = self.scene
        period = 1.0 / s.odom_hz
        start = last = time.monotonic()
        next_scan = next_image = start
        self._install_signals()
        self.publish_scene()
        self.say(f"serving world {world} seed {seed}: {s.odom_topic} {s.odom_hz:g} Hz, {s.scan_topic} "
                 f"{s.scan_hz:g} Hz, {s.image_topic} {s.image_hz:g} Hz; {s.cmd_vel_topic} ({s.cmd_vel_type}), "
                 f"command timeout {s.cmd_timeout_s:g} s")
        while not self._stopping.is_set() and self._ros.ok():
            now = time.monotonic()
            if duration_s is not None and now - start >= duration_s:
                break
            self._apply_resets()
            v, w, hit = self.drive(*self.velocity(now), min(now - last, 0.1))
            last = now
            if hit is not None:
                self.say(f"contact with {hit.what} at ({hit.x:.3f}, {hit.y:.3f}): motion blocked")
                v = w = 0.0
            stamp = self.node.get_clock().now().to_msg()
            self._publish_odom(stamp, v, w)
            if now >= next_scan:
                self._publish_scan(stamp)
                next_scan += 1.0 / s.scan_hz
            if s.image_hz > 0 and now >= next_image:
                self._publish_images(stamp)
                next_image += 1.0 / s.image_hz
            next_scan, next_image = max(next_scan, now), max(next_image, now)  # no bursts after a stall
            time.sleep(max(0.0, period - (time.monotonic() - now)))

    def _install_signals(self) -> None:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, lambda *_: self.stop())

    def stop(self) -> None:
        """Ask :meth:`run` to return."""
        self._stopping.set()

    def _publish_odom(self, stamp: Any, v: float, w: float) -> None:
        s, p = self.settings, self.sim.pose
        time = _time(stamp)
        m = self._msgs["odom"]()
        fill(m, rc.odometry(time, p.x, p.y, p.theta, v, w, frame=s.odom_frame, child=s.base_frame))
        self._pub["odom"].publish(m)
        if self._tf is not None:
            from tf2_msgs.msg import TFMessage

            fields = rc.base_transform(time, p.x, p.y, p.theta, frame=s.odom_frame, child=s.base_frame)
            self._tf.publish(TFMessage(transforms=[_transform(t) for t in fields["transforms"]]))

    def _publish_scan(self, stamp: Any) -> None:
        m = self._msgs["scan"]()
        fill(m, rc.laserscan(_time(stamp), self.sim.scan().tolist(), float(self.sim.lidar_max_range_m),
                             1.0 / self.settings.scan_hz, frame=self.settings.base_frame))
        self._pub["scan"].publish(m)

    def _publish_images(self, stamp: Any) -> None:
        raw, comp, info = self._pub["image"], self._pub["compressed"], self._pub["camera_info"]
        if raw.get_subscription_count() == 0 and comp.get_subscription_count() == 0 \
                and info.get_subscription_count() == 0:
            return  # nobody looks: do not render
        img = self.sim.render_camera()
        if img is None:
            return
        frame = self.settings.camera_frame
        h, w = img.shape[:2]
        ci = self._msgs["camera_info"]()
        fill(ci, rc.camera_info(_time(stamp), w, h, frame=frame))
        info.publish(ci)
        if raw.get_subscription_count():
            m = self._msgs["image"]()
            m.header.stamp, m.header.frame_id = stamp, frame
            m.height, m.width, m.encoding, m.is_bigendian, m.step = h, w, "rgb8", 0, w * 3
            m.data = img.tobytes()
            raw.publish(m)
        if comp.get_subscription_count():
            import io

            from PIL import Image as PILImage

            buf = io.BytesIO()
            fmt = self.settings.image_format
            PILImage.fromarray(img).save(buf, format="PNG" if fmt == "png" else "JPEG", quality=90)
            c = self._msgs["compressed"]()
            c.header.stamp, c.header.frame_id, c.format, c.data = stamp, frame, fmt, buf.getvalue()
            comp.publish(c)

    def describe(self) -> dict[str, Any]:
        """The served scene and these settings."""
        world, seed = self.scene
        return {**self.sim.describe(), "ros2_sim": {**asdict(self.settings), "world": world, "seed": seed}}

    def close(self) -> None:
        """Zero velocity, shut rclpy down, release the simulator."""
        self._stopping.set()
        self._ros.close()
        self.sim.close()


def _time(stamp: Any) -> dict[str, int]:
    """An rclpy ``builtin_interfaces/Time`` as the conventions' dict."""
    return {"sec": int(stamp.sec), "nanosec": int(stamp.nanosec)}


def fill(msg: Any, fields: dict[str, Any]) -> Any:
    """Set an rclpy message's fields from a conventions dict (nested messages in place; lists of
    numbers as they are). Returns ``msg``."""
    for key, value in fields.items():
        if isinstance(value, dict):
            fill(getattr(msg, key), value)
        else:
            setattr(msg, key, value)
    return msg


def _transform(fields: dict[str, Any]) -> Any:
    """A ``geometry_msgs/TransformStamped`` from its conventions dict."""
    from geometry_msgs.msg import TransformStamped

    return fill(TransformStamped(), fields)
