"""Pure conversions from robot middleware messages to navguard's types.

- ROS ``sensor_msgs/LaserScan`` (as rosbridge JSON, or an rclpy message's fields) -> our
  360-entry scan (REP 103: bearing i degrees counter-clockwise from forward), by nearest beam.
- EyeSim ``LIDARGet`` (millimetres, index 180 straight ahead) -> our 360-entry scan.
- ``sensor_msgs/CompressedImage`` / ``Image`` and EyeSim ``CAMGet`` buffers -> RGB uint8.
- ``nav_msgs/Odometry`` -> :class:`navguard.types.Pose`.

Range encoding (REP 117): a reading beyond ``range_max`` or +inf is "no return" (+inf);
a reading below ``range_min``, NaN, -inf, or a bearing the scanner does not cover is an
invalid reading (NaN), which the safety checks treat as unsafe (fail closed).
"""

from __future__ import annotations

import array
import base64
import io
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from navguard.types import LIDAR_RAYS, Pose, wrap_angle

MAX_ODOM_M = 1.0e6
"""an odometry coordinate beyond this many metres is a corrupt message, not a position."""
_BEARINGS_RAD = np.radians(np.arange(LIDAR_RAYS, dtype=np.float64))


def _ranges_array(values: Any, null_as: float) -> np.ndarray:
    """Float array from JSON ranges; ``None`` (an encoder that drops inf/NaN) becomes ``null_as``.

    A buffer of floats (rclpy's ``array.array('f')``, a NumPy array) is taken as it is.
    """
    if isinstance(values, (np.ndarray, array.array)):
        return np.asarray(values, dtype=np.float64)
    return np.array([null_as if v is None else float(v) for v in values], dtype=np.float64)


def classify_ranges(r: np.ndarray, range_min: float, range_max: float) -> np.ndarray:
    """Apply REP 117: > range_max or +inf -> +inf; < range_min, NaN or -inf -> NaN."""
    out = np.array(r, dtype=np.float64, copy=True)
    with np.errstate(invalid="ignore"):
        no_return = (out > range_max) | np.isposinf(out)
        invalid = np.isnan(out) | np.isneginf(out) | (out < range_min)
    out[no_return] = math.inf
    out[invalid & ~no_return] = math.nan
    return out


def laserscan_to_360(msg: dict[str, Any], *, mount_yaw_rad: float = 0.0, null_as: float = math.nan) -> np.ndarray:
    """Resample a LaserScan (rosbridge JSON dict) onto our 360 bearings, nearest beam.

    ``angle_min``/``angle_increment`` may be negative (a clockwise scanner); beams are
    expressed in the robot frame by adding ``mount_yaw_rad`` (the scanner's yaw on the
    base, e.g. pi for a LiDAR mounted backwards). A bearing farther than half an increment
    from every beam (outside a partial field of view) is NaN. ``null_as`` is what a JSON
    ``null`` range means (default NaN: the encoder lost the value, fail closed).
    """
    raw = msg.get("ranges")
    ranges = _ranges_array([] if raw is None else raw, null_as)
    n = ranges.size
    inc = float(msg.get("angle_increment") or 0.0)
    if n == 0 or not math.isfinite(inc) or not 1e-6 <= abs(inc) <= 2.0 * math.pi:
        raise ValueError(f"LaserScan with {n} ranges and angle_increment {inc!r} cannot be resampled")
    rmin, rmax = float(msg.get("range_min", 0.0)), float(msg.get("range_max", math.inf))
    start = float(msg.get("angle_min", 0.0)) + mount_yaw_rad
    if math.isnan(rmin) or math.isnan(rmax) or not math.isfinite(start):
        raise ValueError(f"LaserScan with range_min {rmin!r}, range_max {rmax!r}, angle_min {start!r}")
    r = classify_ranges(ranges, rmin, rmax)
    # each of our bearings in beam units from the first beam, reduced into [-0.5, turn - 0.5)
    turn = 2.0 * math.pi / abs(inc)
    k = (((_BEARINGS_RAD - start) / inc + 0.5) % turn) - 0.5
    idx = np.rint(k).astype(np.int64)
    covered = (idx >= 0) & (idx < n)
    out = np.full(LIDAR_RAYS, math.nan)
    out[covered] = r[idx[covered]]
    return out


def eyesim_lidar_to_360(values_mm: Sequence[int], *, clockwise: bool = True, max_range_mm: float = 9999.0,
                        angular_range_deg: float = 360.0) -> np.ndarray:
    """EyeSim ``LIDARGet`` (mm; index N/2 straight ahead, index 0 straight back) -> metres.

    ``clockwise``: the indices increase clockwise seen from above (so index N/4 is the
    robot's left); set False for a counter-clockwise scan. Readings <= 0 are invalid (NaN),
    readings >= ``max_range_mm`` are no return (+inf). Other resolutions than one per
    degree are resampled to the nearest beam.
    """
    v = np.asarray(list(values_mm), dtype=np.float64)
    n = v.size
    if n == 0:
        raise ValueError("empty LIDARGet scan")
    metres = np.where(v <= 0, math.nan, np.where(v >= max_range_mm, math.inf, v / 1000.0))
    step = angular_range_deg / n
    # our bearing b (CCW from forward) as the scanner's angle from its index 0 (straight back)
    bearing = np.arange(LIDAR_RAYS, dtype=np.float64)
    scanner_angle = (180.0 - bearing) % 360.0 if clockwise else (180.0 + bearing) % 360.0
    if angular_range_deg < 360.0:  # a partial scan centred on the front
        scanner_angle = scanner_angle - (360.0 - angular_range_deg) / 2.0
    idx = np.rint(scanner_angle / step).astype(np.int64)
    if angular_range_deg >= 360.0:
        idx %= n
    out = np.full(LIDAR_RAYS, math.nan)
    ok = (idx >= 0) & (idx < n)
    out[ok] = metres[idx[ok]]
    return out


def quaternion_to_yaw(q: dict[str, Any]) -> float:
    """Yaw (rad, counter-clockwise about +z) of a ``geometry_msgs/Quaternion`` dict."""
    x, y, z, w = (float(q.get(k, 0.0)) for k in ("x", "y", "z", "w"))
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def yaw_to_quaternion(yaw: float) -> dict[str, float]:
    """A planar ``geometry_msgs/Quaternion`` dict for ``yaw``."""
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2.0), "w": math.cos(yaw / 2.0)}


def odometry_to_pose(msg: dict[str, Any]) -> Pose:
    """The planar pose of a ``nav_msgs/Odometry`` dict (odom frame, metres, radians)."""
    p = msg["pose"]["pose"]
    x, y = float(p["position"]["x"]), float(p["position"]["y"])
    yaw = quaternion_to_yaw(p["orientation"])
    if not all(math.isfinite(v) and abs(v) <= MAX_ODOM_M for v in (x, y, yaw)):
        raise ValueError(f"Odometry pose ({x:g}, {y:g}, yaw {yaw:g}) is not finite or beyond {MAX_ODOM_M:g} m")
    return Pose(x=x, y=y, theta=wrap_angle(yaw))


def _bytes_field(data: Any) -> bytes:
    """rosbridge sends ``uint8[]`` as base64 text; some encoders send a list of ints."""
    if isinstance(data, str):
        return base64.b64decode(data)
    if isinstance(data, (bytes, bytearray, memoryview, array.array)):
        return bytes(data)  # rclpy's uint8[] is an array.array('B')
    return bytes(bytearray(int(b) & 0xFF for b in data))


def decode_compressed_image(msg: dict[str, Any]) -> np.ndarray:
    """A ``sensor_msgs/CompressedImage`` (JPEG or PNG) as an (H, W, 3) RGB uint8 array."""
    from PIL import Image

    raw = _bytes_field(msg.get("data", ""))
    if not raw:
        raise ValueError("CompressedImage without data")
    with Image.open(io.BytesIO(raw)) as im:
        return np.ascontiguousarray(np.asarray(im.convert("RGB"), dtype=np.uint8))


_CHANNELS = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1, "8uc1": 1, "8uc3": 3}


def decode_raw_image(msg: dict[str, Any]) -> np.ndarray:
    """A ``sensor_msgs/Image`` (rgb8, bgr8, rgba8, bgra8, mono8) as (H, W, 3) RGB uint8."""
    enc = str(msg.get("encoding", "")).lower()
    if enc not in _CHANNELS:
        raise ValueError(f"unsupported Image encoding {enc!r}; supported: {sorted(_CHANNELS)}")
    h, w, c = int(msg["height"]), int(msg["width"]), _CHANNELS[enc]
    step = int(msg.get("step") or w * c)
    buf = np.frombuffer(_bytes_field(msg["data"]), dtype=np.uint8)
    if buf.size < h * step:
        raise ValueError(f"Image data has {buf.size} bytes, expected {h * step}")
    img = buf[: h * step].reshape(h, step)[:, : w * c].reshape(h, w, c)
    if c == 1:
        img = np.repeat(img, 3, axis=2)
    elif enc.startswith("bgr"):
        img = img[..., [2, 1, 0]]
    else:
        img = img[..., :3]
    return np.ascontiguousarray(img)


def decode_ros_image(msg: dict[str, Any]) -> np.ndarray:
    """Either image message: CompressedImage when it has ``format``, else Image."""
    return decode_compressed_image(msg) if "format" in msg else decode_raw_image(msg)


def eyesim_camera_to_rgb(buf: Any, width: int = 320, height: int = 240) -> np.ndarray:
    """A ``CAMGet`` buffer (ctypes c_byte array or bytes, RGB row-major) as (H, W, 3) uint8."""
    raw = bytes(buf) if not isinstance(buf, np.ndarray) else buf.astype(np.uint8).tobytes()
    need = width * height * 3
    if len(raw) < need:
        raise ValueError(f"CAMGet buffer has {len(raw)} bytes, expected {need} for {width}x{height} RGB")
    return np.frombuffer(raw[:need], dtype=np.uint8).reshape(height, width, 3).copy()


def encode_png(image: np.ndarray) -> bytes:
    """PNG bytes of an RGB uint8 array (used by the test stand-ins and by tools)."""
    from PIL import Image

    out = io.BytesIO()
    Image.fromarray(np.asarray(image, dtype=np.uint8)).save(out, format="PNG", compress_level=1)
    return out.getvalue()


def int_value(v: Any) -> int:
    """``int`` of a plain number or a ctypes scalar (eyesim-python's SIMGetRobot returns c_int)."""
    return int(getattr(v, "value", v))


def maybe(value: float | None, default: float) -> float:
    """``value`` unless it is None."""
    return default if value is None else float(value)
