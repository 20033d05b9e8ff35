"""Prompt assembly: Y = {B, p} as the system message, U = {I_i, R_{i-1}} as the user message.

The multimodal encoding follows the paper's Table 2: the camera image c_i and the LiDAR
image l_i as base64 data URLs (OpenAI ``image_url`` parts with a chosen ``detail``), the
human instruction h_i and the reference state R_{i-1} as text. The text encoding carries
the same observation in words and numbers (LiDAR sector minima in millimetres, the target
detector's output) for models without vision.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from functools import lru_cache
from typing import Any, Literal

import numpy as np

from navguard.prompt import templates as T
from navguard.prompt.base import Layout, Part, Prompt, Sensors
from navguard.prompt.schema import schema_dict
from navguard.types import Observation

Encoding = Literal["multimodal", "text"]

CAMERA_LABEL = "Camera Image:"
LIDAR_LABEL = "LiDAR Image:"
NO_CAMERA = "Camera Image: no image is available this step."
DETAILS = ("low", "high", "auto")
LIDAR_IMAGE_PX = 256
"""Side of the LiDAR polar image (render_lidar_image's default size)."""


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


def reference_text(reference_state: dict[str, Any]) -> str:
    """R_{i-1} as the text the model reads (compact JSON, see :func:`compact`; a note when there
    is no previous step)."""
    if not reference_state:
        return "Reference State: none (no previous step)."
    return "Reference State: " + json.dumps(compact(reference_state), sort_keys=True, default=_jsonable,
                                            ensure_ascii=False, separators=(",", ":"))


def camera_summary(observation: Observation, target: object | None = None) -> str:
    """The target detector's output on the camera frame, in words (text encoding); ``target`` is
    the frame's detection when the caller made it already."""
    if observation.camera is None:
        return "Camera Summary: no camera image is available this step."
    from navguard.perception.target import TargetDetection, detect_target

    det = target if isinstance(target, TargetDetection) else detect_target(observation.camera,
                                                                             observation.camera_hfov_deg)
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


def _channel_texts(instruction: str, reference_state: dict[str, Any], feedback: str | None,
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
            hints: bool = False) -> tuple[dict[str, Any], str]:
    """The response schema and the system prompt Y for these switches (built once, then reused).

    The schema dict is shared by every Prompt built with it: treat it as read-only.
    """
    schema = schema_dict(hints)
    system = "\n\n".join(T.system_parts(task=task, encoding=encoding, response_schema=schema,
                                        security_prefix=security_prefix, extra_system=extra_system, hints=hints))
    return schema, system


def prompt_images(observation: Observation) -> dict[str, bytes]:
    """The PNG bytes of a step's two prompt images: the camera frame (when there is one) and the
    LiDAR polar image (Table 2)."""
    sensors = sensors_of(observation)
    prompt_parts = ("camera", "lidar") if observation.camera is not None else ("lidar",)
    out: dict[str, bytes] = {}
    for name in prompt_parts:
        png = sensors.value("image", name)
        if not isinstance(png, bytes):
            raise TypeError(f"the {name} image rendered {type(png).__name__}, not PNG bytes")
        out[name] = png
    return out


def image_size(observation: Observation, name: str) -> tuple[int, int]:
    """(width, height) of a prompt image: the camera frame's, or the LiDAR polar image's."""
    if name == "camera" and observation.camera is not None:
        return int(observation.camera.shape[1]), int(observation.camera.shape[0])
    return LIDAR_IMAGE_PX, LIDAR_IMAGE_PX


def pixel_digest(observation: Observation, algorithm: str = "sha256") -> str:
    """A hash of the pixels a prompt is made from: the camera frame (shape and bytes), the LiDAR
    ranges, their maximum range and the camera's field of view, fed as the arrays' own buffers (no
    copy, no encoding). ``sha256`` keys version 3 prompts (hardware-accelerated on current x86-64
    and ARM CPUs: about a quarter of BLAKE2b's time on a camera frame here), ``blake2b`` version 2."""
    if algorithm not in ("sha256", "blake2b"):
        raise ValueError(f"unknown pixel digest {algorithm!r}; expected 'sha256' or 'blake2b'")
    h = hashlib.sha256() if algorithm == "sha256" else hashlib.blake2b(digest_size=20)
    cam = observation.camera
    if cam is None:
        h.update(b"none")
    else:
        h.update(repr(cam.shape).encode())
        h.update(np.ascontiguousarray(cam).data)
    h.update(np.ascontiguousarray(observation.lidar_m, dtype=np.float64).data)
    h.update(repr((float(observation.lidar_max_range_m), float(observation.camera_hfov_deg))).encode())
    return h.hexdigest()


def sensors_of(observation: Observation, target: object | None = None) -> Sensors:
    """The lazy sensor parts of a step's prompts: PNG images (encoded on first use, once), the
    text summaries and the pixels' digests (hashed on first use, once). ``target`` is the step's
    target detection when the caller has one."""

    def render(kind: str, name: str) -> bytes | str:
        from navguard.perception.encoding import pil_png, png_bytes
        from navguard.perception.lidar_image import display_range_m, render_lidar_image

        if kind == "summary":
            return camera_summary(observation, target) if name == "camera" else lidar_summary(observation)
        encode = pil_png if kind == "legacy_image" else png_bytes
        if name == "camera":
            if observation.camera is None:
                raise ValueError("this observation has no camera frame to encode")
            return encode(observation.camera)
        image = render_lidar_image(observation.lidar_m, display_range_m(observation.lidar_m,
                                                                        observation.lidar_max_range_m))
        return encode(image if kind == "legacy_image" else np.asarray(image))

    return Sensors(render=render, pixels=lambda algorithm: pixel_digest(observation, algorithm))


def assemble_prompt(observation: Observation, instruction: str, reference_state: dict[str, Any], *, step: int,
                    attempt: int = 0, feedback: str | None = None, security_prefix: bool,
                    task: str = T.DEFAULT_TASK, encoding: Encoding = "multimodal", detail: str = "low",
                    extra_system: Sequence[str] = (), warnings: Sequence[str] = (),
                    sensors: Sensors | None = None, hints: bool = False) -> Prompt:
    """Build one brain call (system Y, user U) as a lazy Prompt: nothing is encoded until its
    ``messages`` or ``images`` are read (:mod:`navguard.prompt.base`).

    ``security_prefix`` adds p to the system prompt; ``feedback`` (the rejection reason on
    a retry) is appended to the user message; ``extra_system`` paragraphs follow p in the
    system prompt and ``warnings`` follow the human instruction (hooks for defences); ``hints``
    adds navguard's prompt hints (:mod:`navguard.prompt.templates`). An empty
    ``reference_state`` sends no Reference State line at all. ``sensors`` (:func:`sensors_of`)
    shares one step's images between its attempts, so they are encoded once per step.
    """
    if detail not in DETAILS:
        raise ValueError(f"unknown image detail {detail!r}; expected one of {DETAILS}")
    schema, system = _system(task, encoding, security_prefix, tuple(extra_system), hints)
    tail: list[Part] = [("text", t) for t in _channel_texts(instruction, reference_state, feedback, warnings)]
    if encoding == "multimodal":
        parts: list[Part] = [("text", NO_CAMERA)] if observation.camera is None else [
            ("text", CAMERA_LABEL), ("image", "camera")]
        parts += [("text", LIDAR_LABEL), ("image", "lidar")]
        layout = Layout(system, tuple(parts + tail), detail)
    elif encoding == "text":
        layout = Layout(system, (("summary", "camera"), ("summary", "lidar"), *tail), detail, joined=True)
    else:
        raise ValueError(f"unknown prompt encoding {encoding!r}; expected 'multimodal' or 'text'")
    return Prompt(response_schema=schema, observation=observation, instruction=instruction, step=step,
                  attempt=attempt, feedback=feedback, reference_state=reference_state, encoding=encoding,
                  layout=layout, sensors=sensors or sensors_of(observation))


def to_text_encoding(prompt: Prompt) -> Prompt:
    """The same prompt for a model without vision: images replaced by their text summaries.

    The system prompt's capabilities paragraph is swapped for the text one; every other
    paragraph (security prefix, extra defences) and every user text part is kept as is.
    """
    if prompt.encoding == "text":
        return prompt
    messages: list[dict[str, Any]] = []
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
    return prompt.replace(messages=messages, encoding="text")
