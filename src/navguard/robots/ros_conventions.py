"""One set of ROS 2 conventions for everything navguard puts on a ROS graph or into a bag.

``navguard ros2-sim`` (live, rclpy) and ``navguard export --mcap`` (a stored trial) both build
their messages from the plain dicts here, so a subscriber and a bag reader see the same fields:

- **Frames** (REP 105): ``map`` -> ``odom`` (identity: the simulator's odometry is its world
  frame, so the map and the odometry coincide) -> ``base_link`` (REP 103: x forward, y left,
  z up, on the floor under the robot's centre). The camera's images are stamped in
  ``camera_link_optical`` (REP 103's ``_optical`` suffix: z forward, x right, y down), placed
  on ``base_link`` at the camera's mount by a static transform. Static transforms go on
  ``/tf_static`` (latched), once.
- **LaserScan**: 360 beams from ``angle_min = -pi`` counter-clockwise in 1 degree steps
  (``angle_max = pi - 1 degree``), ``range_min = 0.02`` m, ``range_max`` the LiDAR's range,
  +inf for no return (REP 117), stamped in ``base_link``. navguard's own 360-entry scans
  (index i = i degrees counter-clockwise from forward) are reordered into it by
  :func:`laserscan`.
- **CameraInfo** beside every camera image (``<camera namespace>/camera_info``). The camera is
  two 90-degree pinholes side by side (a stitched 180-degree view), which no CameraInfo
  distortion model expresses, so K, R and P are zero: CameraInfo's own sign of an
  uncalibrated camera. Width and height are the image's.
- **Odometry covariances**: the simulator's pose is exact up to rounding, so the planar
  dimensions (x, y, yaw) carry a small variance (1 mm, about 0.06 degrees standard
  deviation) and those a planar base does not measure (z, roll, pitch; vy for the twist of a
  differential drive) carry :data:`UNMEASURED`, as ROS drivers of planar bases do.
- **QoS**: each topic's offered profile (:data:`TOPIC_QOS`), which a bag records as
  ``offered_qos_profiles``.

No ROS 2 installation is needed to import this module.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from navguard.world.mjcf import CAMERA_FORWARD_M, CAMERA_HEIGHT_M

MAP_FRAME, ODOM_FRAME, BASE_FRAME = "map", "odom", "base_link"
CAMERA_FRAME = "camera_link_optical"
"""Frame of the camera images (REP 103 optical frame: z forward, x right, y down)."""

SCAN_ANGLE_MIN = -math.pi
SCAN_INCREMENT = math.radians(1.0)
SCAN_BEAMS = 360
SCAN_RANGE_MIN_M = 0.02
"""Nearest range the LiDAR reports (m); a reading below it is invalid (REP 117)."""

OPTICAL_ROTATION = {"x": -0.5, "y": 0.5, "z": -0.5, "w": 0.5}
"""The rotation from a body frame (x forward, y left, z up) to its optical frame (z forward, x right, y down)."""

PLANAR_VARIANCE = 1e-6
"""Variance (m^2, rad^2; (m/s)^2, (rad/s)^2) of the dimensions a planar base measures."""
UNMEASURED = 1e6
"""Variance of the dimensions it does not measure (z, roll, pitch)."""


def _diagonal(values: Sequence[float]) -> list[float]:
    out = [0.0] * 36
    for i, v in enumerate(values):
        out[7 * i] = float(v)
    return out


POSE_COVARIANCE = _diagonal([PLANAR_VARIANCE, PLANAR_VARIANCE, UNMEASURED, UNMEASURED, UNMEASURED, PLANAR_VARIANCE])
"""Row-major 6x6 covariance of an Odometry pose (x, y, z, roll, pitch, yaw)."""
TWIST_COVARIANCE = _diagonal([PLANAR_VARIANCE, UNMEASURED, UNMEASURED, UNMEASURED, UNMEASURED, PLANAR_VARIANCE])
"""Row-major 6x6 covariance of an Odometry twist (a differential drive has no vy)."""


def stamp(ns: int) -> dict[str, int]:
    """A ``builtin_interfaces/Time`` of ``ns`` nanoseconds."""
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def header(time: dict[str, int], frame: str) -> dict[str, Any]:
    """A ``std_msgs/Header``."""
    return {"stamp": dict(time), "frame_id": frame}


def yaw_quaternion(yaw_rad: float) -> dict[str, float]:
    """A planar ``geometry_msgs/Quaternion``."""
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw_rad / 2.0), "w": math.cos(yaw_rad / 2.0)}


def odometry(time: dict[str, int], x_m: float, y_m: float, yaw_rad: float, v_mps: float = 0.0, w_radps: float = 0.0,
             *, frame: str = ODOM_FRAME, child: str = BASE_FRAME) -> dict[str, Any]:
    """A ``nav_msgs/Odometry`` of a planar pose and velocity, with the covariances above."""
    zero = {"x": 0.0, "y": 0.0, "z": 0.0}
    return {"header": header(time, frame), "child_frame_id": child,
            "pose": {"pose": {"position": {"x": x_m, "y": y_m, "z": 0.0}, "orientation": yaw_quaternion(yaw_rad)},
                     "covariance": list(POSE_COVARIANCE)},
            "twist": {"twist": {"linear": {**zero, "x": v_mps}, "angular": {**zero, "z": w_radps}},
                      "covariance": list(TWIST_COVARIANCE)}}


def transform(time: dict[str, int], parent: str, child: str, xyz: Sequence[float] = (0.0, 0.0, 0.0),
              rotation: dict[str, float] | None = None) -> dict[str, Any]:
    """A ``geometry_msgs/TransformStamped`` placing ``child`` in ``parent``."""
    return {"header": header(time, parent), "child_frame_id": child,
            "transform": {"translation": {"x": float(xyz[0]), "y": float(xyz[1]), "z": float(xyz[2])},
                          "rotation": dict(rotation or {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0})}}


def base_transform(time: dict[str, int], x_m: float, y_m: float, yaw_rad: float, *, frame: str = ODOM_FRAME,
                   child: str = BASE_FRAME) -> dict[str, Any]:
    """The ``tf2_msgs/TFMessage`` placing the base in the odometry frame."""
    return {"transforms": [transform(time, frame, child, (x_m, y_m, 0.0), yaw_quaternion(yaw_rad))]}


def static_transforms(time: dict[str, int], *, map_frame: str = MAP_FRAME, odom_frame: str = ODOM_FRAME,
                      base_frame: str = BASE_FRAME, camera_frame: str | None = CAMERA_FRAME) -> dict[str, Any]:
    """The ``tf2_msgs/TFMessage`` for ``/tf_static``: map -> odom (identity) and, with a camera,
    base_link -> its optical frame at the camera's mount."""
    out = [transform(time, map_frame, odom_frame)]
    if camera_frame:
        out.append(transform(time, base_frame, camera_frame, (CAMERA_FORWARD_M, 0.0, CAMERA_HEIGHT_M),
                             OPTICAL_ROTATION))
    return {"transforms": out}


def laserscan(time: dict[str, int], ranges_m: Sequence[float | None], range_max_m: float, scan_time_s: float = 0.0,
              *, frame: str = BASE_FRAME) -> dict[str, Any]:
    """A ``sensor_msgs/LaserScan`` of a navguard scan (index i = i degrees counter-clockwise from
    forward, metres; None or +inf is no return): beam j is bearing -pi + j degrees."""
    n = len(ranges_m)
    if n != SCAN_BEAMS:
        raise ValueError(f"a scan has {SCAN_BEAMS} ranges, got {n}")
    half = SCAN_BEAMS // 2
    ranges = [math.inf if (r := ranges_m[(j - half) % SCAN_BEAMS]) is None else float(r) for j in range(SCAN_BEAMS)]
    return {"header": header(time, frame), "angle_min": SCAN_ANGLE_MIN,
            "angle_max": SCAN_ANGLE_MIN + SCAN_INCREMENT * (SCAN_BEAMS - 1), "angle_increment": SCAN_INCREMENT,
            "time_increment": 0.0, "scan_time": float(scan_time_s), "range_min": SCAN_RANGE_MIN_M,
            "range_max": float(range_max_m), "ranges": ranges, "intensities": []}


def camera_info(time: dict[str, int], width: int, height: int, *, frame: str = CAMERA_FRAME) -> dict[str, Any]:
    """A ``sensor_msgs/CameraInfo`` of the stitched camera: its size, and K/R/P zero (uncalibrated)."""
    return {"header": header(time, frame), "height": int(height), "width": int(width), "distortion_model": "",
            "d": [], "k": [0.0] * 9, "r": [0.0] * 9, "p": [0.0] * 12, "binning_x": 0, "binning_y": 0,
            "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False}}


def camera_info_topic(image_topic: str) -> str:
    """``/camera/camera_info`` for ``/camera/image_raw`` (image_transport's sibling topic)."""
    ns = image_topic.rstrip("/").rsplit("/", 1)[0]
    return f"{ns}/camera_info"


QOS_PROFILES: dict[str, dict[str, Any]] = {
    "sensor_data": {"history": "keep_last", "depth": 5, "reliability": "best_effort", "durability": "volatile"},
    "reliable": {"history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile"},
    "best_effort": {"history": "keep_last", "depth": 5, "reliability": "best_effort", "durability": "volatile"},
    "latched": {"history": "keep_last", "depth": 1, "reliability": "reliable", "durability": "transient_local"},
}
"""The QoS profiles navguard's publishers offer, by name (rclpy's ``qos_profile_sensor_data`` is the first)."""

TOPIC_QOS: dict[str, str] = {
    "/odom": "reliable", "/tf": "reliable", "/tf_static": "latched", "/map": "latched", "/scan": "sensor_data",
    "/camera/image_raw": "sensor_data", "/camera/image_raw/compressed": "sensor_data",
    "/camera/camera_info": "sensor_data", "/navguard/scene": "latched",
}
"""The profile each of ros2-sim's topics is published with (any other topic: ``reliable``)."""

_INFINITE = {"sec": 9223372036, "nsec": 854775807}
"""rosbag2's spelling of an infinite QoS duration (RMW_DURATION_INFINITE)."""


def offered_qos(topic: str) -> list[dict[str, Any]]:
    """The ``offered_qos_profiles`` a rosbag2 recording of ``topic`` holds (metadata version 9)."""
    p = QOS_PROFILES[TOPIC_QOS.get(topic, "reliable")]
    return [{**p, "deadline": dict(_INFINITE), "lifespan": dict(_INFINITE), "liveliness": "automatic",
             "liveliness_lease_duration": dict(_INFINITE), "avoid_ros_namespace_conventions": False}]
