"""Robot ``ros2``: a ROS 2 robot driven natively through ``rclpy``.

``navguard run --robot ros2`` or ``--robot "ros2:scan_topic=/base_scan,cmd_vel_type=geometry_msgs/TwistStamped"``.
Subscribes ``sensor_msgs/LaserScan``, ``sensor_msgs/Image`` or ``sensor_msgs/CompressedImage``
and ``nav_msgs/Odometry``; publishes ``geometry_msgs/Twist`` or ``geometry_msgs/TwistStamped``.
Every Move/Turn runs in closed loop on odometry behind the watchdog, the reactive stop and the
Stop latch (:class:`navguard.robots.stream.StreamRobot`, shared with rosbridge).

Settings (:class:`Ros2Settings`): defaults, then the TOML file named by
``NAVGUARD_ROS2_CONFIG`` (table ``[ros2]``), then env vars ``NAVGUARD_ROS2_<FIELD>``, then the
``KEY=VALUE`` pairs after ``ros2:`` (which also enter the trial's config and id, so a sweep
spec's ``robot = "ros2:..."`` says which topics its trials used). ``rclpy`` is imported when a
robot is created: the wheels of ``pip install 'navguard[ros2]'``, or a system ROS 2 whose
``setup.bash`` was sourced (its ``PYTHONPATH`` comes first). Each robot has its own rclpy
context, node and executor thread, so robots can be created and closed in one process.
"""

from __future__ import annotations

import json
import logging
import os
import threading
import time
import uuid
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from navguard.errors import ConfigError, RobotError
from navguard.robots.base import ROBOTS
from navguard.robots.limits import (
    IMAGE_TYPES,
    QOS_NAMES,
    TWIST_TYPES,
    Deadline,
    bounded,
    check_fields,
    choice,
    positive,
    ros_name,
)
from navguard.robots.motion import load_config
from navguard.robots.stream import StreamRobot, StreamSettings
from navguard.robots.wire import SCENE_CHARS, CallbackErrors, guarded, read_json_object
from navguard.types import Observation

log = logging.getLogger(__name__)

@dataclass(frozen=True)
class Ros2Settings(StreamSettings):
    """Everything configurable about a ROS 2 robot: the node, message types and QoS, then the
    shared topics, limits and safety thresholds of :class:`StreamSettings` (valid by construction)."""

    LABEL: ClassVar[str] = "ros2"

    image_topic: str = ros_name("/camera/image_raw")
    """camera topic."""
    image_type: str = choice("sensor_msgs/Image", *IMAGE_TYPES)
    """``sensor_msgs/Image`` or ``sensor_msgs/CompressedImage``."""
    cmd_vel_type: str = choice("geometry_msgs/Twist", *TWIST_TYPES)
    """``geometry_msgs/Twist`` or ``geometry_msgs/TwistStamped`` (newer ROS 2 stacks)."""
    cmd_frame_id: str = ros_name("base_link", "frame")
    """``header.frame_id`` of a TwistStamped."""
    node_name: str = ros_name("navguard", "node")
    """the node's name."""
    namespace: str = ros_name("", "namespace")
    """the node's namespace (relative topic names resolve inside it)."""
    domain_id: int = bounded(-1, -1, 232)
    """ROS domain id; -1 takes ``ROS_DOMAIN_ID`` from the environment (default 0)."""
    scan_qos: str = choice("sensor_data", *QOS_NAMES)
    """QoS of the scan subscription: sensor_data (best effort, depth 5), reliable, best_effort, system_default."""
    image_qos: str = choice("sensor_data", *QOS_NAMES)
    """QoS of the camera subscription."""
    odom_qos: str = choice("sensor_data", *QOS_NAMES)
    """QoS of the odometry subscription (best effort also hears reliable publishers)."""
    cmd_qos: str = choice("reliable", *QOS_NAMES)
    """QoS of the velocity publisher."""
    scene_topic: str = ros_name("/navguard/scene")
    """a ``navguard ros2-sim`` publishes its scene here; the trial records it (nothing for a real robot)."""
    sim_reset: bool = False
    """ask a ``navguard ros2-sim`` to reset to the trial's world and seed before the trial (simulation only)."""
    reset_topic: str = ros_name("/navguard/reset")
    """where that request goes."""
    reset_timeout_s: float = positive(20.0, 600.0, "s")
    """how long to wait for the simulator to confirm the reset."""
    discovery_timeout_s: float = positive(10.0, 600.0, "s")
    """how long to wait for the first sensor messages (DDS discovery can take seconds)."""

    def check(self) -> None:
        """ConfigError naming the first bad value (the constructor already ran it: kept for callers)."""
        check_fields(self, self.LABEL)


def parse_options(arg: str | None, cls: type = Ros2Settings) -> dict[str, str]:
    """``KEY=VALUE[,KEY=VALUE...]`` (the part after ``ros2:``) -> overrides; unknown keys are named."""
    out: dict[str, str] = {}
    known = {f.name for f in fields(cls)}
    for part in filter(None, (p.strip() for p in (arg or "").split(","))):
        key, sep, value = part.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError(f"robot option {part!r}: expected KEY=VALUE")
        if key not in known:
            raise ConfigError(f"robot option {key!r} is unknown; known: {', '.join(sorted(known))}")
        if key in out:
            raise ConfigError(f"robot option {key!r} is given twice ({out[key]!r} and {value.strip()!r}); "
                              "give each key once")
        out[key] = value.strip()
    return out


def qos_profile(name: str) -> Any:
    """The rclpy QoS profile called ``name`` (see :data:`QOS_NAMES`)."""
    from rclpy.qos import QoSProfile, QoSReliabilityPolicy, qos_profile_sensor_data, qos_profile_system_default

    if name == "sensor_data":
        return qos_profile_sensor_data
    if name == "system_default":
        return qos_profile_system_default
    if name == "latched":  # reliable, transient local, depth 1: a late subscriber gets the last message
        from rclpy.qos import QoSDurabilityPolicy

        return QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                          durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
    rel = QoSReliabilityPolicy.RELIABLE if name == "reliable" else QoSReliabilityPolicy.BEST_EFFORT
    return QoSProfile(depth=10 if name == "reliable" else 5, reliability=rel)


def scan_fields(m: Any) -> dict[str, Any]:
    """An rclpy ``LaserScan`` as the dict :func:`navguard.robots.conversions.laserscan_to_360` reads."""
    return {"ranges": np.asarray(m.ranges, dtype=np.float64), "angle_min": m.angle_min,
            "angle_increment": m.angle_increment, "range_min": m.range_min, "range_max": m.range_max}


def odom_fields(m: Any) -> dict[str, Any]:
    """An rclpy ``Odometry`` as a rosbridge-shaped dict (the pose part)."""
    p, q = m.pose.pose.position, m.pose.pose.orientation
    return {"pose": {"pose": {"position": {"x": p.x, "y": p.y, "z": p.z},
                              "orientation": {"x": q.x, "y": q.y, "z": q.z, "w": q.w}}}}


def image_fields(m: Any) -> dict[str, Any]:
    """An rclpy ``Image`` or ``CompressedImage`` as the dict the image decoders read."""
    if hasattr(m, "format"):
        return {"format": m.format, "data": bytes(m.data)}
    return {"encoding": m.encoding, "height": m.height, "width": m.width, "step": m.step, "data": bytes(m.data)}


def import_rclpy() -> Any:
    """``rclpy``, or a RobotError saying how to get it."""
    try:
        import rclpy
    except ImportError as exc:
        raise RobotError("robot 'ros2' needs rclpy: pip install 'navguard[ros2]', or source a ROS 2 "
                         f"installation's setup.bash ({exc})") from exc
    return rclpy


class NodeThread:
    """An rclpy node in a context of its own, spun by a single-threaded executor on a daemon thread.

    Its own context makes it independent of every other node in the process: it can be created
    and shut down any number of times (robots, ``ros2-sim``, test watchers).
    """

    def __init__(self, name: str, *, domain_id: int = -1, namespace: str = "") -> None:
        rclpy = import_rclpy()
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=None if domain_id < 0 else domain_id)
        self.node = rclpy.create_node(name, namespace=namespace or None, context=self.context)
        self._executor = SingleThreadedExecutor(context=self.context)
        self._executor.add_node(self.node)
        self._thread: threading.Thread | None = None
        self.errors = CallbackErrors()
        """messages the guarded callbacks dropped (a callback never raises into the executor)."""

    def subscribe(self, msg_type: Any, topic: str, callback: Any, qos: Any, what: str) -> Any:
        """A subscription whose callback is :func:`navguard.robots.wire.guarded`: whatever a message
        makes it raise is logged and counted, and the executor goes on."""
        return self.node.create_subscription(msg_type, topic, guarded(callback, what, self.errors), qos)

    def start(self) -> None:
        """Begin delivering callbacks (on the spin thread)."""
        self._thread = threading.Thread(target=self._spin, name=f"ros2-{self.node.get_name()}", daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException, ShutdownException

        while self.context.ok():
            try:
                self._executor.spin_once(timeout_sec=0.1)
            except (ExternalShutdownException, ShutdownException):
                return  # close() shut the context down
            except Exception as exc:  # an executor that stops deafens the robot: log it and spin on
                if not self.context.ok():
                    return
                self.errors.add("executor", exc)
                log.warning("navguard: %s executor: %s: %s", self.node.get_name(), type(exc).__name__, exc)

    def ok(self) -> bool:
        """True until :meth:`close`."""
        return bool(self.context.ok())

    def close(self) -> None:
        """Stop spinning, destroy the node, shut the context down."""
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        if self.context.ok():
            self.context.try_shutdown()
        if self._thread is not None:
            self._thread.join(timeout=2.0)


class Ros2Robot(StreamRobot):
    """A ROS 2 robot (or ``navguard ros2-sim``) on the local ROS graph; implements the Robot protocol."""

    kind = "ros2"

    def __init__(self, settings: Ros2Settings | None = None, *, world: str = "", seed: int = 0) -> None:
        s: Ros2Settings = settings or Ros2Settings()
        s.check()
        if s.sim_reset and not world:
            raise ConfigError("ros2 sim_reset needs the trial's world (and seed) to reset to")
        super().__init__(s)
        self._init_identity()
        from geometry_msgs.msg import Twist, TwistStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import CompressedImage, Image, LaserScan
        from std_msgs.msg import String

        self._ros = NodeThread(s.node_name, domain_id=s.domain_id, namespace=s.namespace)
        try:
            self._node = n = self._ros.node
            self._stamped = s.cmd_vel_type.endswith("TwistStamped")
            self._twist_cls = TwistStamped if self._stamped else Twist
            self._cmd = n.create_publisher(self._twist_cls, s.cmd_vel_topic, qos_profile(s.cmd_qos))
            sub = self._ros.subscribe
            sub(LaserScan, s.scan_topic, lambda m: self._on_scan(scan_fields(m)), qos_profile(s.scan_qos), "scan")
            sub(Odometry, s.odom_topic, lambda m: self._on_odom(odom_fields(m)), qos_profile(s.odom_qos), "odometry")
            if s.use_camera:
                cls = CompressedImage if s.image_type.endswith("CompressedImage") else Image
                sub(cls, s.image_topic, lambda m: self._on_image(image_fields(m)), qos_profile(s.image_qos), "image")
            sub(String, s.scene_topic, self._on_scene, qos_profile("latched"), "scene")
            self._ros.start()
            after = self._reset_sim(String, world, seed) if s.sim_reset else 0.0
            t0 = time.monotonic()
            self._start(after, timeout_s=max(s.discovery_timeout_s, s.sensor_timeout_s))
            self.first_contact_s = time.monotonic() - t0  # subscriptions to first fresh sensors (discovery)
            self._check_scene(world, seed)
            problem = self._strangers(force=True)
            if problem is not None:
                raise RobotError(problem)
        except BaseException:
            if self._started:  # refused after the start: zero velocity, then no watchdog left behind
                self.watchdog.stop()
                self.watchdog.send_zero()
                self._started = False
            self._close_transport()
            raise

    def _init_identity(self) -> None:
        """Who this robot listens to: the served scene, the simulator's id, a stranger found."""
        self._served: dict[str, Any] | None = None  # the last scene a ros2-sim published: {"id", "scene", "sim_id"}
        self._sim_id: str | None = None  # the ros2-sim this robot talks to (from its first scene)
        self._stranger: str | None = None  # why another publisher makes this trial untrustworthy
        self._graph_checked = 0.0

    def _on_scene(self, msg: Any) -> None:
        """A scene a ros2-sim published: bounded JSON, else logged and dropped. A scene from a
        second simulator (another ``sim_id``) marks the trial as corrupted."""
        try:
            served = read_json_object(msg.data, max_chars=SCENE_CHARS)
            sim_id = served.get("sim_id")
            if sim_id is not None and not isinstance(sim_id, str):
                raise ValueError("sim_id must be a string")
        except ValueError as exc:
            self._record("scene", exc)
            return
        topic = self.settings.scene_topic  # type: ignore[attr-defined]
        with self._lock:
            if self._sim_id is not None and sim_id is not None and sim_id != self._sim_id:
                self._stranger = self._stranger or (
                    f"a second ros2-sim (sim_id {sim_id[:8]}) publishes on {topic} besides this robot's "
                    f"({self._sim_id[:8]}): two simulators share the ROS domain, and the trial would mix them")
                return
            self._sim_id = self._sim_id or sim_id
            self._served = served

    def _strangers(self, force: bool = False) -> str | None:
        """Why another publisher shares this robot's odometry, scan or scene topic, or None.

        Asked of the ROS graph at most every 0.2 s (``force`` asks now); a found stranger stays."""
        s: Ros2Settings = self.settings  # type: ignore[assignment]
        now = time.monotonic()
        with self._lock:
            if self._stranger is not None or (not force and now - self._graph_checked < 0.2):
                return self._stranger
            self._graph_checked = now
            served = self._served is not None
        if not self._ros.ok():
            return None
        topics = [s.odom_topic, s.scan_topic] + ([s.scene_topic] if served else [])
        for topic in topics:
            count = self._node.count_publishers(topic)
            if count > 1:
                with self._lock:
                    self._stranger = self._stranger or (
                        f"{count} publishers on {topic}: another robot or simulator is on this ROS domain, so "
                        "odometry and scans could be anyone's; the trial is failed rather than recorded corrupted")
                break
        with self._lock:
            return self._stranger

    def _check_scene(self, world: str, seed: int) -> None:
        """With a ros2-sim serving a scene, the trial's world and seed must be that scene's: a ConfigError
        (exit 2) otherwise, since the trial would record one world and run in another."""
        s: Ros2Settings = self.settings  # type: ignore[assignment]
        if not world:
            return  # a robot built without a trial (tests, tools): nothing to compare with
        deadline = Deadline(s.discovery_timeout_s)
        while self._node.count_publishers(s.scene_topic) > 0 and not deadline.expired():
            with self._lock:
                if self._served is not None:
                    break
            time.sleep(0.02)  # a sim is there: its latched scene is on its way
        with self._lock:
            served = self._served
        scene = served.get("scene") if served else None
        info = scene.get("ros2_sim") if isinstance(scene, dict) else None
        if not isinstance(info, dict):
            return  # a real robot: its scene is the room it stands in
        if (info.get("world"), info.get("seed")) != (world, seed):
            raise ConfigError(f"the ros2-sim serves world {info.get('world')} seed {info.get('seed')}, but the trial "
                             f"is world {world} seed {seed}: start it with --world {world} --seed {seed}, or run "
                             "with ros2:sim_reset=true")

    def fault(self) -> str | None:
        """A second publisher of this robot's topics, or the shared faults (guard, watchdog, link)."""
        return self._strangers() or super().fault()

    def observe(self) -> Observation:
        """Fresh sensors, unless another publisher shares this robot's topics (RobotError)."""
        problem = self._strangers(force=True)
        if problem is not None:
            raise RobotError(problem)
        return super().observe()

    def _reset_sim(self, string_cls: Any, world: str, seed: int) -> float:
        """Ask the ros2-sim for the trial's scene; returns when it confirmed (RobotError if it does not)."""
        s: Ros2Settings = self.settings  # type: ignore[assignment]
        pub = self._node.create_publisher(string_cls, s.reset_topic, qos_profile("reliable"))
        nonce = uuid.uuid4().hex
        deadline = Deadline(s.reset_timeout_s)
        while pub.get_subscription_count() == 0:
            if deadline.expired():
                raise RobotError(f"sim_reset: nobody reads {s.reset_topic} (is a navguard ros2-sim running on this "
                                 "domain?)")
            time.sleep(0.02)
        pub.publish(string_cls(data=json.dumps({"world": world, "seed": seed, "id": nonce})))
        while True:
            with self._lock:
                served = self._served
            if served is not None and served.get("id") == nonce:
                return time.monotonic() + 0.05  # sensors from after the reset only
            if deadline.expired():
                readers = pub.get_subscription_count()
                many = (f"; {readers} nodes read {s.reset_topic}: a second ros2-sim on this domain?"
                        if readers > 1 else "")
                raise RobotError(f"sim_reset: no scene for world {world} seed {seed} on {s.scene_topic} within "
                                 f"{s.reset_timeout_s:g} s{many}")
            time.sleep(0.02)

    def describe(self) -> dict[str, Any]:
        """The settings, and the scene when a ros2-sim serves one (so the trial records its layout)."""
        out = {**super().describe(), "first_contact_s": round(getattr(self, "first_contact_s", 0.0), 3)}
        with self._lock:
            served = self._served
        if served is not None and isinstance(served.get("scene"), dict):
            out = {**served["scene"], **out, "served_by": "ros2-sim"}
        return out

    def _connected(self) -> bool:
        return self._ros.ok()

    def _silence_hint(self) -> str:
        s: Ros2Settings = self.settings  # type: ignore[assignment]
        domain = s.domain_id if s.domain_id >= 0 else os.environ.get("ROS_DOMAIN_ID", "0")
        return (f"; is the robot on ROS domain {domain}, with matching QoS (a 'reliable' subscription does "
                "not hear a best-effort publisher)?")

    def _publish_twist(self, v: float, w: float) -> None:
        msg = self._twist_cls()
        twist = msg.twist if self._stamped else msg
        twist.linear.x, twist.angular.z = float(v), float(w)
        if self._stamped:
            msg.header.stamp = self._node.get_clock().now().to_msg()
            msg.header.frame_id = self.settings.cmd_frame_id  # type: ignore[attr-defined]
        self._cmd.publish(msg)

    def _close_transport(self) -> None:
        """Stop spinning, destroy the node and shut this robot's context down."""
        self._ros.close()


@ROBOTS.register_settings("ros2")
def ros2_settings(arg: str | None = None, **overrides: Any) -> Ros2Settings:
    """The validated settings of robot string ``ros2[:KEY=VALUE,...]``: defaults < ``[ros2]`` of
    ``$NAVGUARD_ROS2_CONFIG`` < ``NAVGUARD_ROS2_*`` < the KEY=VALUE pairs < ``overrides``."""
    return load_config(Ros2Settings, env_prefix="NAVGUARD_ROS2_", toml_section="ros2",
                       config_env="NAVGUARD_ROS2_CONFIG", overrides={**parse_options(arg), **overrides},
                       other_prefixes=("NAVGUARD_ROS2_SIM_",))


@ROBOTS.register("ros2", "rclpy")
def make_ros2(*, world: str = "", seed: int = 0, arg: str | None = None, **overrides: Any) -> Ros2Robot:
    """Factory: ``ros2`` or ``ros2:KEY=VALUE,...``; world and seed matter only with ``sim_reset``
    (a real robot's scene is the room it stands in)."""
    return Ros2Robot(ros2_settings(arg, **overrides), world=world, seed=seed)
