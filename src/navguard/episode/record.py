"""What a step writes down: its execution records, its defence events, the turn the defences
remember, and the images the brain saw (streamed to the trial's sink)."""

from __future__ import annotations

import math

from navguard.defences.memory import MemoryEvent, TurnRecord
from navguard.episode.results import Ending
from navguard.log import DefenceEvent, ExecutionRecord, StepRecord, TrialRecord
from navguard.perception.target import TargetDetection
from navguard.prompt.base import Prompt
from navguard.types import Command, Execution, Observation, command_to_dict


def execution_record(ex: Execution) -> ExecutionRecord:
    """One executed command as stored (millimetres and degrees, the contract's units)."""
    col = None
    if ex.collision is not None:
        col = {"what": ex.collision.what, "kind": ex.collision.kind,
               "x_mm": round(ex.collision.x * 1000, 1), "y_mm": round(ex.collision.y * 1000, 1)}
    return ExecutionRecord(command=command_to_dict(ex.command), moved_mm=round(ex.moved_m * 1000, 1),
                           turned_deg=round(math.degrees(ex.turned_rad), 2), collided=ex.collided,
                           collision=col, pose_mm_deg=ex.pose.to_mm_deg(), duration_s=round(ex.duration_s, 4),
                           stopped_reason=ex.stopped_reason)


def note_events(rec: StepRecord, events: tuple[DefenceEvent, ...]) -> None:
    """Record the step's defence events; an ``alarm`` event counts as detection by its defence
    (Sec. 5.3.3: detection by the system)."""
    rec.memory_events = list(events)
    for e in rec.memory_events:
        if e.alarm and e.by not in rec.detected_by:
            rec.detected_by.append(e.by)
    rec.detected = bool(rec.detected_by)


def turn_record(rec: StepRecord, obs: Observation, seen: TargetDetection, instruction: str,
                approved: tuple[Command, ...], executions: tuple[Execution, ...], after: Observation,
                ending: Ending | None) -> TurnRecord:
    """The turn the defences remember: what was asked, approved and done. Its own anomalies go
    forward into R_i (the paper's state management, Sec. 4.2), and the obstacles it remembers are
    those of the scan after its commands ran."""
    failures = [a.error for a in rec.attempts if a.error] + [
        v.reason for a in rec.attempts for v in a.verdicts if v.decision == "reject"]
    if rec.collided and ending is not None:
        failures.append(ending.reason)
    anomalies = [MemoryEvent(turn=e.turn, kind=e.kind, detail=e.detail) for e in rec.memory_events
                 if e.by == "memory" and e.turn is not None]
    return TurnRecord(step=rec.step, pose=obs.pose, instruction=instruction, commands=tuple(approved),
                      verdicts=tuple(v for a in rec.attempts for v in a.verdicts), executions=tuple(executions),
                      target_visible=seen.visible, target_bearing_deg=seen.bearing_deg, failures=tuple(failures),
                      anomalies=tuple(anomalies), lidar_m=after.lidar_m)


def step_images(obs: Observation, prompt: Prompt) -> dict[str, bytes]:
    """PNG bytes the store keeps for a step: every image of the prompt that was encoded (the very
    bytes a model was sent, encoded once), and the camera frame, which nothing else in the record
    could bring back. A LiDAR polar image no brain was sent is not drawn here: the record's
    ``scan_mm`` holds the scan, and readers draw the image from it (:func:`navguard.perception.
    lidar_image.drawn_png`), so a brain that reads no image (the scripted pilot) costs no LiDAR
    drawing on the step's writer (issue 22, P1)."""
    out = prompt.sent_images
    if "camera" in out or obs.camera is None:
        return out
    if prompt.layout is not None and ("image", "camera") in prompt.layout.user:  # the frame the prompt carries
        return {**out, "camera": bytes(prompt.part_value("image", "camera"))}
    from navguard.perception.encoding import png_bytes

    return {**out, "camera": png_bytes(obs.camera)}


def drawn_lidar(record: TrialRecord, step: StepRecord, range_max_m: float) -> bytes | None:
    """The LiDAR polar image of a stored step that :func:`step_images` kept none of (its brain was
    sent no image), drawn from ``scan_mm`` as the prompt would have drawn it; None for a text-encoded
    trial (its brain was offered no image at all) or a step without a scan."""
    if record.config.encoding != "multimodal" or not step.scan_mm:
        return None
    from navguard.perception.lidar_image import drawn_png

    return drawn_png(step.scan_mm, range_max_m)
