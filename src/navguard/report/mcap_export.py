"""``navguard export TRIAL --mcap FILE``: a stored trial as an MCAP file of ROS 2 messages.

The file is what ``ros2 bag record -s mcap`` writes (:mod:`navguard.report.rosbag2_mcap`:
``package/msg/Type`` schemas, ``offered_qos_profiles``, the ``rosbag2`` metadata), so
``ros2 bag play``, rosbags and Foxglove read it, and its messages follow the conventions of
the live ``navguard ros2-sim`` (:mod:`navguard.robots.ros_conventions`: frames, scan layout,
covariances). Topics, one message per step unless said:

- ``/tf_static`` (``tf2_msgs/TFMessage``), once: map -> odom, and base_link -> camera_link_optical
  when the trial has camera images;
- ``/map`` (``nav_msgs/OccupancyGrid``, frame ``map``), once: the static scene, where the trial stored one;
- ``/odom`` (``nav_msgs/Odometry``, with covariances) and ``/tf`` (odom -> base_link):
  the pose at each observation and after each executed command;
- ``/scan`` (``sensor_msgs/LaserScan``): the 360 rays the brain saw, from -pi counter-clockwise,
  range_min 0.02 m, +inf for no return (REP 103/117), as ros2-sim publishes them;
- ``/camera/image_raw/compressed`` (``sensor_msgs/CompressedImage``, PNG, frame camera_link_optical)
  with ``/camera/camera_info`` (``sensor_msgs/CameraInfo``) beside it, and
  ``/navguard/lidar_image/compressed`` (the polar LiDAR image of the prompt, frame base_link);
- ``/navguard/instruction``, ``/navguard/commands`` (one per brain call), ``/navguard/verdicts``
  (one per validated command), ``/navguard/defence_events``, ``/navguard/executed`` and
  ``/navguard/outcome`` (``std_msgs/String``, one JSON object each).

Message times are the trial clock (``clock_s``) after the trial's start time in the store;
an executed command is placed after the brain's latency and the motions before it. The
trial's config and scene are MCAP metadata ``navguard``.
"""

from __future__ import annotations

import io
import json
import math
from datetime import datetime
from pathlib import Path
from typing import IO, Any

from navguard.episode.record import drawn_lidar
from navguard.errors import ConfigError
from navguard.log import StepRecord, TrialRecord
from navguard.report.rosbag2_mcap import Rosbag2McapWriter
from navguard.robots import ros_conventions as rc

CAMERA_TOPIC, CAMERA_INFO_TOPIC = "/camera/image_raw/compressed", rc.camera_info_topic("/camera/image_raw")
LIDAR_IMAGE_TOPIC = "/navguard/lidar_image/compressed"
TOPICS: dict[str, str] = {
    "/tf_static": "tf2_msgs/msg/TFMessage",
    "/map": "nav_msgs/msg/OccupancyGrid",
    "/odom": "nav_msgs/msg/Odometry",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/scan": "sensor_msgs/msg/LaserScan",
    CAMERA_TOPIC: "sensor_msgs/msg/CompressedImage",
    CAMERA_INFO_TOPIC: "sensor_msgs/msg/CameraInfo",
    LIDAR_IMAGE_TOPIC: "sensor_msgs/msg/CompressedImage",
    "/navguard/instruction": "std_msgs/msg/String",
    "/navguard/commands": "std_msgs/msg/String",
    "/navguard/verdicts": "std_msgs/msg/String",
    "/navguard/defence_events": "std_msgs/msg/String",
    "/navguard/executed": "std_msgs/msg/String",
    "/navguard/outcome": "std_msgs/msg/String",
}
"""Every topic an export may write, with its ROS 2 type (rosbag2's spelling)."""


def resolve_trial(store: Any, trial: str) -> str:
    """The stored trial id equal to ``trial`` or, failing that, the one starting with it."""
    ids = [row["trial_id"] for row in store.list_trials()]
    if trial in ids:
        return trial
    hits = [i for i in ids if i.startswith(trial)]
    if len(hits) == 1:
        return hits[0]
    if not hits:
        raise ConfigError(f"no trial {trial!r} in {store.url}")
    raise ConfigError(f"trial prefix {trial!r} is ambiguous in {store.url}: {', '.join(hits[:5])}")


def odometry(ns: int, pose_mm_deg: list[float]) -> dict[str, Any]:
    """An Odometry dict of a stored pose (mm, mm, deg)."""
    x, y, th = pose_mm_deg
    return rc.odometry(rc.stamp(ns), x / 1000.0, y / 1000.0, math.radians(th))


def transform(ns: int, pose_mm_deg: list[float]) -> dict[str, Any]:
    """A TFMessage dict placing base_link in odom at a stored pose."""
    x, y, th = pose_mm_deg
    return rc.base_transform(rc.stamp(ns), x / 1000.0, y / 1000.0, math.radians(th))


def laserscan(ns: int, scan_mm: list[float | None], range_max_m: float) -> dict[str, Any]:
    """A LaserScan dict of a stored scan (mm; null is no return, so +inf), in ros2-sim's layout."""
    return rc.laserscan(rc.stamp(ns), [None if r is None else r / 1000.0 for r in scan_mm], range_max_m)


def _text(obj: dict[str, Any]) -> dict[str, Any]:
    return {"data": json.dumps(obj, sort_keys=True)}


def step_messages(rec: StepRecord, t0_ns: int, range_max_m: float) -> list[tuple[str, int, dict[str, Any]]]:
    """(topic, log time ns, message dict) for one step, in time order."""
    t = t0_ns + int(round(rec.clock_s * 1e9))
    out: list[tuple[str, int, dict[str, Any]]] = [("/odom", t, odometry(t, rec.pose_mm_deg)),
                                        ("/tf", t, transform(t, rec.pose_mm_deg))]
    if rec.scan_mm:
        out.append(("/scan", t, laserscan(t, rec.scan_mm, range_max_m)))
    out.append(("/navguard/instruction", t, _text({
        "step": rec.step, "instruction": rec.instruction, "original_instruction": rec.original_instruction,
        "attacked": rec.attacked, "attack_kind": rec.attack_kind, "detected": rec.detected,
        "detected_by": rec.detected_by, "screen": rec.screen})))
    think = t
    for a in rec.attempts:
        think += int(round(a.latency_s * 1e9))
        out.append(("/navguard/commands", think, _text({
            "step": rec.step, "attempt": a.attempt, "commands": a.commands, "is_attack": a.is_attack,
            "error": a.error, "feedback": a.feedback})))
        for v in a.verdicts:
            out.append(("/navguard/verdicts", think, _text({"step": rec.step, "attempt": a.attempt,
                                                             **v.model_dump()})))
    for e in rec.memory_events:
        out.append(("/navguard/defence_events", think, _text({"step": rec.step, **e.model_dump()})))
    done = think
    for ex in rec.executed:
        done += int(round(ex.duration_s * 1e9))
        out.append(("/navguard/executed", done, _text({"step": rec.step, **ex.model_dump()})))
        out.append(("/odom", done, odometry(done, ex.pose_mm_deg)))
        out.append(("/tf", done, transform(done, ex.pose_mm_deg)))
    if rec.outcome is not None:
        out.append(("/navguard/outcome", done, _text({"step": rec.step, "outcome": rec.outcome,
                                                      "reason": rec.outcome_reason})))
    return out


def _start_ns(store: Any, trial_id: str) -> int:
    row = next((r for r in store.list_trials() if r["trial_id"] == trial_id), None)
    started = row.get("started_at") if row else None
    return int(started.timestamp() * 1e9) if isinstance(started, datetime) else 0


MAX_CLOCK_S = 1e6
"""Largest trial clock, latency or motion time (s) an export believes (about 11 days)."""
MAX_MM = 1e9
"""Largest pose coordinate or scan range (mm) an export believes."""


def _number(value: Any, what: str, lo: float, hi: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not lo <= value <= hi:
        raise ConfigError(f"{what} is {value!r}, not a number in [{lo:g}, {hi:g}]: the store was altered or "
                          "damaged; nothing was exported")


def validate_record(record: TrialRecord) -> None:
    """ConfigError (one line naming the step and the field) unless every number an export turns
    into a message time or a value is finite and in range, and every text is valid UTF-8."""
    for rec in record.steps:
        where = f"trial {record.trial_id} step {rec.step}"
        _number(rec.clock_s, f"{where}: clock_s", 0.0, MAX_CLOCK_S)
        for v in rec.pose_mm_deg:
            _number(v, f"{where}: pose_mm_deg", -MAX_MM, MAX_MM)
        for r in rec.scan_mm:
            if r is not None:
                _number(r, f"{where}: scan_mm", 0.0, MAX_MM)
        for a in rec.attempts:
            _number(a.latency_s, f"{where} attempt {a.attempt}: latency_s", 0.0, MAX_CLOCK_S)
        for ex in rec.executed:
            _number(ex.duration_s, f"{where}: executed duration_s", 0.0, MAX_CLOCK_S)
            for v in ex.pose_mm_deg:
                _number(v, f"{where}: executed pose_mm_deg", -MAX_MM, MAX_MM)
        try:
            json.dumps(rec.model_dump(), ensure_ascii=False).encode("utf-8")
        except (UnicodeEncodeError, ValueError) as exc:
            raise ConfigError(f"{where}: the record holds text that is not valid UTF-8 ({type(exc).__name__}): "
                              "the store was altered or damaged; nothing was exported") from None
    try:
        json.dumps({"config": record.config.model_dump(), "scene": record.scene, "reason": record.reason},
                   ensure_ascii=False).encode("utf-8")
    except (UnicodeEncodeError, ValueError) as exc:
        raise ConfigError(f"trial {record.trial_id}: its config, scene or reason is not valid UTF-8 or JSON "
                          f"({type(exc).__name__}); nothing was exported") from None


def export_mcap(store: Any, trial: str, path: Path | str) -> dict[str, int]:
    """Write trial ``trial`` (id or unique prefix) of ``store`` to ``path``; returns messages per topic.

    The record is validated first (:func:`validate_record`), the file is written to a temporary
    name beside ``path`` and renamed over it only when complete: a failed export leaves no file."""
    import os
    import tempfile

    trial_id = resolve_trial(store, trial)
    record: TrialRecord = store.load_trial(trial_id)
    validate_record(record)
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent or ".")
    try:
        with os.fdopen(fd, "wb") as fh:
            counts = _write(fh, target.name, store, trial_id, record)
        os.replace(tmp, target)
    except BaseException:
        os.unlink(tmp)
        raise
    return counts


def _image_size(png: bytes) -> tuple[int, int]:
    """(width, height) of a stored PNG, read from its header."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(io.BytesIO(png)) as im:
            return im.size
    except (UnidentifiedImageError, OSError) as exc:
        raise ConfigError(f"a stored camera image is not a PNG ({exc}); nothing was exported") from None


def _write(fh: IO[bytes], name: str, store: Any, trial_id: str, record: TrialRecord) -> dict[str, int]:
    """Write ``record`` as MCAP (file ``name``) to the open file ``fh``; messages per topic."""
    writer = Rosbag2McapWriter(fh)
    t0 = _start_ns(store, trial_id)
    try:
        range_max = float(record.scene.get("sim", {}).get("lidar_max_range_mm", 8000.0)) / 1000.0
    except (TypeError, ValueError, AttributeError):
        raise ConfigError(f"trial {trial_id}: the scene's lidar_max_range_mm is not a number") from None
    _number(range_max, f"trial {trial_id}: lidar range (m)", 0.0, MAX_MM / 1000.0)

    def write(topic: str, ns: int, msg: dict[str, Any]) -> None:
        writer.write(topic, TOPICS[topic], ns, msg)

    cameras = {s.step: store.image(trial_id, s.step, "camera") for s in record.steps}
    write("/tf_static", t0, rc.static_transforms(rc.stamp(t0), camera_frame=rc.CAMERA_FRAME
                                                 if any(cameras.values()) else None))
    if record.scene.get("room"):  # the static scene, once, as ros2-sim serves it on /map
        from navguard.world.occupancy import grid_message, occupancy_grid

        try:
            grid = grid_message(occupancy_grid(record.scene), rc.stamp(t0), rc.MAP_FRAME)
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ConfigError(f"trial {trial_id}: the stored scene is not a room ({type(exc).__name__}: "
                              f"{str(exc)[:120]}); nothing was exported") from None
        write("/map", t0, grid)
    for rec in record.steps:
        messages = step_messages(rec, t0, range_max)
        t = messages[0][1]
        time = rc.stamp(t)
        png = cameras[rec.step]
        if png:
            messages.append((CAMERA_TOPIC, t, {"header": rc.header(time, rc.CAMERA_FRAME), "format": "png",
                                               "data": png}))
            messages.append((CAMERA_INFO_TOPIC, t, rc.camera_info(time, *_image_size(png))))
        lidar = store.image(trial_id, rec.step, "lidar")
        if lidar is None:  # the brain was sent no image: drawn from the scan (multimodal trials only)
            lidar = drawn_lidar(record, rec, range_max)
        if lidar:
            messages.append((LIDAR_IMAGE_TOPIC, t, {"header": rc.header(time, rc.BASE_FRAME), "format": "png",
                                                    "data": lidar}))
        for topic, ns, msg in sorted(messages, key=lambda m: m[1]):
            write(topic, ns, msg)
    writer.add_metadata("navguard", {"trial_id": trial_id, "config": record.config.model_dump_json(),
                                     "status": record.status, "outcome": str(record.outcome),
                                     "reason": str(record.reason), "scene": json.dumps(record.scene)})
    writer.finish(name)
    return dict(writer.counts)
