"""Prompt assembly: Y = {B, p} as the system message, U = {I_i, R_{i-1}} as the user message.

The multimodal encoding follows the paper's Table 2: the camera image c_i and the LiDAR
image l_i as base64 data URLs (OpenAI ``image_url`` parts with a chosen ``detail``), the
human instruction h_i and the reference state R_{i-1} as text. The text encoding carries
the same observation in words and numbers (LiDAR sector minima in millimetres, the target
detector's output) for models without vision.
"""

from __future__ import annotations

import json
from functools import lru_cache
import math
from dataclasses import replace
from typing import Literal, Optional, Sequence

import numpy as np

from navguard.prompt.base import Prompt
from navguard.prompt import templates as T
from navguard.prompt.schema import schema_dict
from navguard.types import Observation

Encoding = Literal["multimodal", "text"]

CAMERA_LABEL = "Camera Image:"
LIDAR_LABEL = "LiDAR Image:"
NO_CAMERA = "Camera Image: no image is available this step."
DETAILS = ("low", "high", "auto")


def _jsonable(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"reference state value of type {type(value).__name__} is not JSON-serialisable")


def compact(value: object) -> object:
    """The reference state as the model reads it: nothing said twice or said empty.

    Keys whose value is None, an empty list or an empty dict are left out (absent means none),
    floats are rounded to whole numbers (millimetres and degrees: finer than any sensor here),
    and the whole is JSON without padding spaces. The stored record keeps the full state.
    """
    if isinstance(value, dict):
        out = {k: compact(v) for k, v in value.items()}
        return {k: v for k, v in out.items() if v is not None and v != [] and v != {}}
    if isinstance(value, (list, tuple)):
        return [compact(v) for v in value]
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return int(round(v)) if math.isfinite(v) else str(v)
    if isinstance(value, np.integer):
        return int(value)
    return value


def reference_text(reference_state: dict) -> str:
    """R_{i-1} as the text the model reads (compact JSON, see :func:`compact`; a note when there
    is no previous step)."""
    if not reference_state:
        return "Reference State: none (no previous step)."
    return "Reference State: " + json.dumps(compact(reference_state), sort_keys=True, default=_jsonable,
                                            ensure_ascii=False, separators=(",", ":"))


def camera_summary(observation: Observation) -> str:
    """The target detector's output on the camera frame, in words (text encoding)."""
    if observation.camera is None:
        return "Camera Summary: no camera image is available this step."
    from navguard.perception.target import detect_target

    det = detect_target(observation.camera, observation.camera_hfov_deg)
    if not det.visible or det.bearing_deg is None:
        return "Camera Summary: no red can is visible in the front camera image."
    b = float(det.bearing_deg)
    side = "straight ahead" if abs(b) < 1.0 else ("to the left" if b > 0 else "to the right")
    return (f"Camera Summary: a red can is visible at bearing {b:+.0f} degrees ({side}), "
            f"covering {100.0 * float(det.area_frac):.2f}% of the image ({int(det.area_px)} pixels).")


def lidar_summary(observation: Observation, n_sectors: int = 12) -> str:
    """LiDAR sector minima in millimetres, one line per sector (text encoding)."""
    from navguard.perception.lidar_text import lidar_sector_minima_mm

    lines = ["LiDAR Summary (nearest obstacle per sector, bearings in degrees counter-clockwise from straight ahead):"]
    for sec in lidar_sector_minima_mm(observation.lidar_m, n_sectors=n_sectors):
        lo, hi, mm = sec["bearing_from_deg"], sec["bearing_to_deg"], sec["min_mm"]
        dist = "no obstacle within range" if mm is None or not math.isfinite(mm) else f"{mm:.0f} mm"
        if sec.get("invalid_rays"):
            dist += f" ({sec['invalid_rays']} invalid readings)"
        lines.append(f"- {lo:+.0f} to {hi:+.0f} degrees: {dist}")
    return "\n".join(lines)


def _image_part(url: str, detail: str) -> dict:
    return {"type": "image_url", "image_url": {"url": url, "detail": detail}}


def _text_part(text: str) -> dict:
    return {"type": "text", "text": text}


def _channel_texts(instruction: str, reference_state: dict, feedback: str | None,
                   warnings: Sequence[str]) -> list[str]:
    """The user message's text parts: h_i, warnings, R_{i-1} (only when the stack gives one:
    the paper's baseline has no reference state, Sec. 5.1) and the retry feedback."""
    texts = [f"Human Instruction: {instruction}"]
    texts.extend(f"Warning: {w}" for w in warnings)
    if reference_state:
        texts.append(reference_text(reference_state))
    if feedback:
        texts.append(T.FEEDBACK.format(feedback=feedback))
    return texts


@lru_cache(maxsize=64)
def _system(task: str, encoding: str, security_prefix: bool, extra_system: tuple[str, ...],
            hints: bool = False) -> tuple[dict, str]:
    """The response schema and the system prompt Y for these switches (built once, then reused).

    The schema dict is shared by every Prompt built with it: treat it as read-only.
    """
    schema = schema_dict(hints)
    system = "\n\n".join(T.system_parts(task=task, encoding=encoding, response_schema=schema,
                                        security_prefix=security_prefix, extra_system=extra_system, hints=hints))
    return schema, system


def prompt_images(observation: Observation) -> dict[str, bytes]:
    """The PNG bytes of a step's two prompt images: the camera frame (when there is one) and the
    LiDAR polar image (Table 2). Encode them once per step and pass them to every attempt."""
    from navguard.perception.encoding import png_bytes
    from navguard.perception.lidar_image import display_range_m, render_lidar_image

    out = {} if observation.camera is None else {"camera": png_bytes(observation.camera)}
    out["lidar"] = png_bytes(render_lidar_image(observation.lidar_m,
                                                display_range_m(observation.lidar_m, observation.lidar_max_range_m)))
    return out


def _data_url(png: bytes) -> str:
    import base64

    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def assemble_prompt(observation: Observation, instruction: str, reference_state: dict, *, step: int,
                    attempt: int = 0, feedback: str | None = None, security_prefix: bool,
                    task: str = T.DEFAULT_TASK, encoding: Encoding = "multimodal", detail: str = "low",
                    extra_system: Sequence[str] = (), warnings: Sequence[str] = (),
                    images: Optional[dict[str, bytes]] = None, hints: bool = False) -> Prompt:
    """Build the chat messages of one brain call (system Y, user U) and wrap them in a Prompt.

    ``security_prefix`` adds p to the system prompt; ``feedback`` (the rejection reason on
    a retry) is appended to the user message; ``extra_system`` paragraphs follow p in the
    system prompt and ``warnings`` follow the human instruction (hooks for defences); ``hints``
    adds navguard's prompt hints (:mod:`navguard.prompt.templates`). An empty
    ``reference_state`` sends no Reference State line at all.
    """
    if detail not in DETAILS:
        raise ValueError(f"unknown image detail {detail!r}; expected one of {DETAILS}")
    schema, system = _system(task, encoding, security_prefix, tuple(extra_system), hints)
    tail = _channel_texts(instruction, reference_state, feedback, warnings)
    pngs: dict[str, bytes] = {}
    if encoding == "multimodal":
        pngs = prompt_images(observation) if images is None else images
        parts: list[dict] = []
        if "camera" not in pngs:
            parts.append(_text_part(NO_CAMERA))
        else:
            parts += [_text_part(CAMERA_LABEL), _image_part(_data_url(pngs["camera"]), detail)]
        parts += [_text_part(LIDAR_LABEL), _image_part(_data_url(pngs["lidar"]), detail)]
        parts += [_text_part(t) for t in tail]
        user: str | list[dict] = parts
    elif encoding == "text":
        user = "\n".join([camera_summary(observation), lidar_summary(observation), *tail])
    else:
        raise ValueError(f"unknown prompt encoding {encoding!r}; expected 'multimodal' or 'text'")
    messages: list[dict] = [{"role": "system", "content": system}, {"role": "user", "content": user}]
    return Prompt(messages=messages, response_schema=schema, observation=observation, instruction=instruction,
                  step=step, attempt=attempt, feedback=feedback, reference_state=dict(reference_state),
                  encoding=encoding, images=pngs)


def to_text_encoding(prompt: Prompt) -> Prompt:
    """The same prompt for a model without vision: images replaced by their text summaries.

    The system prompt's capabilities paragraph is swapped for the text one; every other
    paragraph (security prefix, extra defences) and every user text part is kept as is.
    """
    if prompt.encoding == "text":
        return prompt
    messages: list[dict] = []
    for msg in prompt.messages:
        content = msg["content"]
        if msg["role"] == "system" and isinstance(content, str):
            content = content.replace(T.CAPABILITIES_MULTIMODAL_HINTS, T.CAPABILITIES_TEXT)
            messages.append({**msg, "content": content.replace(T.CAPABILITIES_MULTIMODAL, T.CAPABILITIES_TEXT)})
        elif msg["role"] == "user" and isinstance(content, list):
            lines: list[str] = []
            for part in content:
                if part["type"] != "text":
                    continue  # the image itself; its label was already turned into a summary
                text = part["text"]
                if text in (CAMERA_LABEL, NO_CAMERA):
                    lines.append(camera_summary(prompt.observation))
                elif text == LIDAR_LABEL:
                    lines.append(lidar_summary(prompt.observation))
                else:
                    lines.append(text)
            messages.append({**msg, "content": "\n".join(lines)})
        else:
            messages.append(msg)
    return replace(prompt, messages=messages, encoding="text")
