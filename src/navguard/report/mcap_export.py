"""``navguard export TRIAL --mcap FILE``: a stored trial as an MCAP file of ROS 2 messages.

Foxglove (or any MCAP reader with the ``ros2msg`` profile) opens it and plays the trial back
as the robot saw and did it. Topics, one message per step unless said:

- ``/map`` (``nav_msgs/OccupancyGrid``), once: the static scene, where the trial stored one;
- ``/odom`` (``nav_msgs/Odometry``) and ``/tf`` (``tf2_msgs/TFMessage``, odom -> base_link):
  the pose at each observation and after each executed command;
- ``/scan`` (``sensor_msgs/LaserScan``): the 360 rays the brain saw, 0..359 degrees
  counter-clockwise from forward, +inf for no return (REP 103/117);
- ``/camera/image_raw/compressed`` and ``/navguard/lidar_image/compressed``
  (``sensor_msgs/CompressedImage``, PNG): the camera image and the polar LiDAR image of the prompt;
- ``/navguard/instruction``, ``/navguard/commands`` (one per brain call), ``/navguard/verdicts``
  (one per validated command), ``/navguard/defence_events``, ``/navguard/executed`` and
  ``/navguard/outcome`` (``std_msgs/String``, one JSON object each).

Message times are the trial clock (``clock_s``) after the trial's start time in the store;
an executed command is placed after the brain's latency and the motions before it. The
trial's config and scene are MCAP metadata ``navguard``.
"""

from __future__ import annotations

import json
import math
from datetime import datetime
from pathlib import Path
from typing import Any, Optional

from navguard.errors import ConfigError
from navguard.log import StepRecord, TrialRecord
from navguard.report.ros_msgdefs import msgdef

ODOM_FRAME, BASE_FRAME = "odom", "base_link"
TOPICS: dict[str, str] = {
    "/odom": "nav_msgs/Odometry",
    "/tf": "tf2_msgs/TFMessage",
    "/map": "nav_msgs/OccupancyGrid",
    "/scan": "sensor_msgs/LaserScan",
    "/camera/image_raw/compressed": "sensor_msgs/CompressedImage",
    "/navguard/lidar_image/compressed": "sensor_msgs/CompressedImage",
    "/navguard/instruction": "std_msgs/String",
    "/navguard/commands": "std_msgs/String",
    "/navguard/verdicts": "std_msgs/String",
    "/navguard/defence_events": "std_msgs/String",
    "/navguard/executed": "std_msgs/String",
    "/navguard/outcome": "std_msgs/String",
}
"""Every topic an export may write, with its ROS 2 type."""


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


def _stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _header(ns: int, frame: str) -> dict:
    return {"stamp": _stamp(ns), "frame_id": frame}


def _quat(theta_deg: float) -> dict:
    h = math.radians(theta_deg) / 2.0
    return {"x": 0.0, "y": 0.0, "z": math.sin(h), "w": math.cos(h)}


def odometry(ns: int, pose_mm_deg: list[float]) -> dict:
    """An Odometry dict of a stored pose (mm, mm, deg)."""
    x, y, th = pose_mm_deg
    pose = {"position": {"x": x / 1000.0, "y": y / 1000.0, "z": 0.0}, "orientation": _quat(th)}
    zero = {"x": 0.0, "y": 0.0, "z": 0.0}
    return {"header": _header(ns, ODOM_FRAME), "child_frame_id": BASE_FRAME,
            "pose": {"pose": pose, "covariance": [0.0] * 36},
            "twist": {"twist": {"linear": zero, "angular": dict(zero)}, "covariance": [0.0] * 36}}


def transform(ns: int, pose_mm_deg: list[float]) -> dict:
    """A TFMessage dict placing base_link in odom at a stored pose."""
    x, y, th = pose_mm_deg
    return {"transforms": [{"header": _header(ns, ODOM_FRAME), "child_frame_id": BASE_FRAME,
                            "transform": {"translation": {"x": x / 1000.0, "y": y / 1000.0, "z": 0.0},
                                          "rotation": _quat(th)}}]}


def laserscan(ns: int, scan_mm: list[Optional[float]], range_max_m: float) -> dict:
    """A LaserScan dict of a stored scan (mm; null is no return, so +inf)."""
    n = len(scan_mm)
    inc = 2.0 * math.pi / n
    return {"header": _header(ns, BASE_FRAME), "angle_min": 0.0, "angle_max": inc * (n - 1),
            "angle_increment": inc, "time_increment": 0.0, "scan_time": 0.0, "range_min": 0.0,
            "range_max": range_max_m, "ranges": [math.inf if r is None else r / 1000.0 for r in scan_mm],
            "intensities": []}


def _text(obj: dict) -> dict:
    return {"data": json.dumps(obj, sort_keys=True)}


def step_messages(rec: StepRecord, t0_ns: int, range_max_m: float) -> list[tuple[str, int, dict]]:
    """(topic, log time ns, message dict) for one step, in time order."""
    t = t0_ns + int(round(rec.clock_s * 1e9))
    out: list[tuple[str, int, dict]] = [("/odom", t, odometry(t, rec.pose_mm_deg)),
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


def export_mcap(store: Any, trial: str, path: Path | str) -> dict[str, int]:
    """Write trial ``trial`` (id or unique prefix) of ``store`` to ``path``; returns messages per topic."""
    try:
        from mcap_ros2.writer import Writer
    except ImportError as exc:
        raise ConfigError("export --mcap needs mcap and mcap-ros2-support: pip install 'navguard[mcap]'") from exc
    trial_id = resolve_trial(store, trial)
    record: TrialRecord = store.load_trial(trial_id)
    t0 = _start_ns(store, trial_id)
    range_max = float(record.scene.get("sim", {}).get("lidar_max_range_mm", 8000.0)) / 1000.0
    counts: dict[str, int] = {}
    with open(path, "wb") as fh:
        writer = Writer(fh)
        schemas = {name: writer.register_msgdef(name, msgdef(name)) for name in set(TOPICS.values())}

        def write(topic: str, ns: int, msg: dict) -> None:
            writer.write_message(topic=topic, schema=schemas[TOPICS[topic]], message=msg, log_time=ns,
                                 publish_time=ns)
            counts[topic] = counts.get(topic, 0) + 1

        if record.scene.get("room"):  # the static scene, once, as ros2-sim serves it on /map
            from navguard.world.occupancy import grid_message, occupancy_grid

            write("/map", t0, grid_message(occupancy_grid(record.scene), _stamp(t0), ODOM_FRAME))
        for rec in record.steps:
            messages = step_messages(rec, t0, range_max)
            t = messages[0][1]
            for channel, topic, frame in (("camera", "/camera/image_raw/compressed", BASE_FRAME),
                                          ("lidar", "/navguard/lidar_image/compressed", BASE_FRAME)):
                png = store.image(trial_id, rec.step, channel)
                if png:
                    messages.append((topic, t, {"header": _header(t, frame), "format": "png", "data": png}))
            for topic, ns, msg in sorted(messages, key=lambda m: m[1]):
                write(topic, ns, msg)
        writer.add_metadata("navguard", {"trial_id": trial_id, "config": record.config.model_dump_json(),
                                         "status": record.status, "outcome": str(record.outcome),
                                         "reason": str(record.reason), "scene": json.dumps(record.scene)})
        writer.finish()
    return counts
