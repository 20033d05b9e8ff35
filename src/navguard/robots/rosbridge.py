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

from dataclasses import dataclass
from typing import Any, ClassVar

from navguard.errors import ConfigError, RobotError
from navguard.robots.base import ROBOTS
from navguard.robots.limits import bounded, positive, ros_name
from navguard.robots.motion import load_config
from navguard.robots.stream import StreamRobot, StreamSettings


@dataclass(frozen=True)
class RosbridgeSettings(StreamSettings):
    """Everything configurable about a rosbridge robot: the server, then the shared topics and limits
    (valid by construction)."""

    LABEL: ClassVar[str] = "rosbridge"

    host: str = ros_name("127.0.0.1", "host")
    """rosbridge server host."""
    port: int = bounded(9090, 1, 65535)
    """rosbridge server port."""
    connect_timeout_s: float = positive(5.0, 600.0, "s")
    """how long to wait for the websocket."""


def parse_address(arg: str | None) -> dict[str, Any]:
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


class RosbridgeRobot(StreamRobot):
    """A real (or Gazebo, or test-server) robot behind rosbridge; implements the Robot protocol.

    roslibpy delivers messages as dicts on the Twisted thread; everything else is
    :class:`navguard.robots.stream.StreamRobot`.
    """

    kind = "rosbridge"

    def __init__(self, settings: RosbridgeSettings | None = None, *, ros: Any = None) -> None:  # a roslibpy.Ros
        s: RosbridgeSettings = settings or RosbridgeSettings()
        super().__init__(s)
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
        self._start()

    def _connected(self) -> bool:
        return bool(self._ros.is_connected)

    def _publish_twist(self, v: float, w: float) -> None:
        self._cmd.publish(self._roslibpy.Message(_twist(v, w)))

    def _close_transport(self) -> None:
        """Unsubscribe and close the websocket (the reactor keeps running)."""
        if self._ros.is_connected:
            for t in self._subs:
                t.unsubscribe()
            self._cmd.unadvertise()
            self._ros.close()


def _twist(v: float, w: float) -> dict[str, Any]:
    return {"linear": {"x": float(v), "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": float(w)}}


@ROBOTS.register_settings("rosbridge")
def rosbridge_settings(arg: str | None = None, **overrides: Any) -> RosbridgeSettings:
    """The validated settings of robot string ``rosbridge://HOST:PORT``: defaults < ``[rosbridge]`` of
    ``$NAVGUARD_ROS_CONFIG`` < ``NAVGUARD_ROS_*`` < the address < ``overrides``."""
    return load_config(RosbridgeSettings, env_prefix="NAVGUARD_ROS_", toml_section="rosbridge",
                       config_env="NAVGUARD_ROS_CONFIG", overrides={**parse_address(arg), **overrides})


@ROBOTS.register("rosbridge", "ros")
def make_rosbridge(*, world: str = "", seed: int = 0, arg: str | None = None, **overrides: Any) -> RosbridgeRobot:
    """Factory: ``rosbridge://HOST:PORT``; world and seed are ignored (the scene is real)."""
    return RosbridgeRobot(rosbridge_settings(arg, **overrides))
