"""What a step writes down: its execution records, its defence events, the turn the defences
remember, and the step itself with the images the brain saw (streamed to the trial's sink)."""

from __future__ import annotations

import base64
import math
from typing import Callable, Optional

from navguard.defences.memory import MemoryEvent, TurnRecord
from navguard.log import DefenceEvent, ExecutionRecord, StepRecord, TrialRecord, TrialSink
from navguard.perception.target import TargetDetection
from navguard.prompt.assemble import CAMERA_LABEL, LIDAR_LABEL
from navguard.prompt.base import Prompt
from navguard.types import Execution, Observation, command_to_dict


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


def note_events(rec: StepRecord, events: list[dict]) -> None:
    """Record the step's defence events, typed; an ``alarm`` event counts as detection by its defence."""
    rec.memory_events = [DefenceEvent.model_validate(e) for e in events]
    for e in rec.memory_events:
        if e.alarm and e.by not in rec.detected_by:
            rec.detected_by.append(e.by)
    rec.detected = bool(rec.detected_by)


def turn_record(rec: StepRecord, obs: Observation, seen: TargetDetection, instruction: str, approved: list,
                executions: list[Execution], after: Observation, ended: Optional[tuple]) -> TurnRecord:
    """The turn the defences remember: what was asked, approved and done. Its own anomalies go
    forward into R_i (the paper's state management), and the obstacles it remembers are those of
    the scan after its commands ran."""
    failures = [a.error for a in rec.attempts if a.error] + [
        v.reason for a in rec.attempts for v in a.verdicts if v.decision == "reject"]
    if rec.collided and ended is not None:
        failures.append(ended[1])
    anomalies = [MemoryEvent(turn=e.turn, kind=e.kind, detail=e.detail) for e in rec.memory_events
                 if e.by == "memory" and e.turn is not None]
    return TurnRecord(step=rec.step, pose=obs.pose, instruction=instruction, commands=tuple(approved),
                      verdicts=tuple(v for a in rec.attempts for v in a.verdicts), executions=tuple(executions),
                      target_visible=seen.visible, target_bearing_deg=seen.bearing_deg, failures=tuple(failures),
                      anomalies=tuple(anomalies), lidar_m=after.lidar_m)


def prompt_texts(messages: list[dict]) -> tuple[str, str]:
    """System text and the user message's text parts (images left out)."""
    system, user = "", []
    for m in messages:
        content = m.get("content")
        if m.get("role") == "system":
            system = content if isinstance(content, str) else " ".join(
                p.get("text", "") for p in content or [] if p.get("type") == "text")
        elif m.get("role") == "user":
            if isinstance(content, str):
                user.append(content)
            else:
                user.extend(p.get("text", "") for p in content or [] if p.get("type") == "text")
    return system, "\n".join(user)


def finish_step(rec: StepRecord, record: TrialRecord, sink: Optional[TrialSink], obs: Observation,
                prompt: Optional[Prompt], on_step: Optional[Callable[[StepRecord], None]]) -> None:
    """Append the step to the trial and stream it (with the images the brain saw) to ``sink``."""
    record.steps.append(rec)
    if sink is not None:
        sink.append_step(record.trial_id, rec, step_images(obs, prompt) if prompt is not None else {})
    if on_step is not None:
        on_step(rec)


def step_images(obs: Observation, prompt: Prompt) -> dict[str, bytes]:
    """PNG bytes of what the brain saw: the prompt's own image bytes (no re-encoding, no decoding).

    A text-encoded prompt carries no images: then only the camera frame is encoded, if the
    robot has one, and the LiDAR polar image is left to be drawn from ``scan_mm``.
    """
    out: dict[str, bytes] = dict(prompt.images)  # the very bytes the brain was sent
    if out:
        return out
    content = prompt.messages[-1]["content"]
    if isinstance(content, list):  # a prompt built elsewhere: read its data URLs
        label = None
        for part in content:
            if part.get("type") == "text":
                label = {CAMERA_LABEL: "camera", LIDAR_LABEL: "lidar"}.get(part["text"])
            elif part.get("type") == "image_url" and label:
                url = part["image_url"]["url"]
                out[label] = base64.b64decode(url.split(",", 1)[1])
                label = None
    elif obs.camera is not None:
        from navguard.perception.encoding import png_bytes

        out["camera"] = png_bytes(obs.camera)
    return out
