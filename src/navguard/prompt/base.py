"""The Prompt: everything one brain call may use, as the prompt layer builds it.

A prompt that :func:`navguard.prompt.assemble.assemble_prompt` builds is *lazy*: it keeps the
step's pixels and the layout of its messages, and encodes nothing until someone reads
``messages`` (a language model) or ``images`` (the store). The scripted pilot and the Gymnasium
env read the structured fields only, so no PNG is made for them (issue 22, P1). Its
:attr:`Prompt.key` is derived from the same layout and a digest of the pixels, so it needs no
encoding either.
"""

from __future__ import annotations

import hashlib
import json
import threading
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from navguard.types import Observation

KEY_VERSION = 3
"""Version of :attr:`Prompt.key` for assembled prompts: 3 and 2 key on the pixels (the camera frame
and the LiDAR ranges) and the message layout, 3 with a SHA-256 digest of the pixels, 2 with BLAKE2b;
1 (:attr:`Prompt.legacy_key`) hashed the rendered messages, PNG bytes included. Replay looks a
prompt up by each version in turn, newest first (:meth:`Prompt.older_keys`), so recordings made under
any of them still replay."""

PIXEL_DIGESTS = {3: "sha256", 2: "blake2b"}
"""The pixel digest each layout key version hashes with."""

Part = tuple[str, str]
"""One part of a lazy user message: ``("text", TEXT)``, ``("image", NAME)`` (a PNG data URL of the
``camera`` or ``lidar`` image) or ``("summary", NAME)`` (that sensor in words, text encoding)."""


_FIXED: dict[tuple[str, int], tuple[dict[str, Any], str]] = {}


def _fixed_digest(system: str, schema: dict[str, Any]) -> str:
    """SHA-256 of a system prompt and a response schema (the part of a version 3 key that every step
    of a trial shares), remembered for the schema object it was computed for (assembled prompts
    share one schema dict per set of switches, :func:`navguard.prompt.assemble._system`)."""
    hit = _FIXED.get((system, id(schema)))
    if hit is not None and hit[0] is schema:
        return hit[1]
    digest = hashlib.sha256(json.dumps({"system": system, "s": schema}, sort_keys=True).encode()).hexdigest()
    if len(_FIXED) >= 64:
        _FIXED.clear()
    _FIXED[(system, id(schema))] = (schema, digest)  # the schema is held, so its id is not reused meanwhile
    return digest


class Lazy:
    """A value computed once, on first use, thread-safely (a prompt may be read by two threads)."""

    __slots__ = ("_fn", "_value", "_lock")

    def __init__(self, fn: Callable[[], Any]) -> None:
        self._fn: Callable[[], Any] | None = fn
        self._value: Any = None
        self._lock = threading.Lock()

    @property
    def ready(self) -> bool:
        """Whether the value has been computed."""
        return self._fn is None

    def get(self) -> Any:
        """The value (computed now if it was not yet)."""
        if self._fn is not None:
            with self._lock:
                if self._fn is not None:
                    self._value = self._fn()
                    self._fn = None
        return self._value


@dataclass(frozen=True)
class Layout:
    """The messages of an assembled prompt before anything is encoded: the system text, the user
    parts, how they are joined (``joined``: one text, the text encoding) and the image detail."""

    system: str
    user: tuple[Part, ...]
    detail: str = "low"
    joined: bool = False


@dataclass(frozen=True, eq=False)
class Sensors:
    """What a lazy prompt's sensor parts are made from: ``render(kind, name)`` gives a part's
    value (``kind`` ``image``: PNG bytes, ``summary``: text), ``pixels(algorithm)`` the pixels'
    hash (``sha256`` for key version 3, ``blake2b`` for version 2)."""

    render: Callable[[str, str], bytes | str]
    pixels: Callable[[str], str]
    cache: dict[tuple[str, str], bytes | str] = field(default_factory=dict)
    digests: dict[str, str] = field(default_factory=dict)

    def digest(self, algorithm: str) -> str:
        """The pixels' hash by ``algorithm``, computed once."""
        if algorithm not in self.digests:
            self.digests[algorithm] = self.pixels(algorithm)
        return self.digests[algorithm]

    def value(self, kind: str, name: str) -> bytes | str:
        """The part's value, made once (PNG bytes or text)."""
        key = (kind, name)
        if key not in self.cache:
            self.cache[key] = self.render(kind, name)
        return self.cache[key]


def _png(value: bytes | str) -> bytes:
    if not isinstance(value, bytes):
        raise TypeError(f"an image part rendered {type(value).__name__}, not PNG bytes")
    return value


def _data_url(png: bytes) -> str:
    import base64

    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


class Prompt:
    """Everything a brain may use for one decision (immutable).

    ``messages`` are OpenAI-style chat messages (system, then user with text and image
    parts); ``response_schema`` is the strict JSON schema the reply must follow. The
    structured fields (``observation``, ``instruction``, ``feedback``) are there for
    brains that are not language models (the scripted pilot) and for logging; a language
    model sees only ``messages``. Give either ``messages`` or a ``layout`` with its ``sensors``
    (an assembled prompt: rendered on first read of ``messages``).
    """

    __slots__ = ("response_schema", "observation", "instruction", "step", "attempt", "feedback", "reference_state",
                 "encoding", "purpose", "layout", "sensors", "_messages", "_given")
    response_schema: dict[str, Any]
    observation: Observation
    instruction: str
    step: int
    attempt: int
    feedback: str | None
    reference_state: dict[str, Any]
    encoding: str
    purpose: str
    layout: Layout | None
    sensors: Sensors | None
    _messages: Lazy
    _given: dict[str, bytes]

    def __init__(self, messages: list[dict[str, Any]] | None = None, response_schema: dict[str, Any] | None = None,
                 observation: Observation | None = None, instruction: str = "", step: int = 0, attempt: int = 0,
                 feedback: str | None = None, reference_state: dict[str, Any] | None = None,
                 encoding: str = "multimodal", purpose: str = "decide", images: dict[str, bytes] | None = None, *,
                 layout: Layout | None = None, sensors: Sensors | None = None) -> None:
        if (messages is None) == (layout is None):
            raise ValueError("a Prompt takes either messages or a layout")
        if observation is None or response_schema is None:
            raise ValueError("a Prompt needs its observation and response schema")
        put = object.__setattr__
        put(self, "response_schema", response_schema)
        put(self, "observation", observation)
        put(self, "instruction", instruction)
        put(self, "step", step)
        put(self, "attempt", attempt)
        put(self, "feedback", feedback)
        put(self, "reference_state", dict(reference_state or {}))
        put(self, "encoding", encoding)
        put(self, "purpose", purpose)
        """What the call is for: ``decide`` (the brain's decision) or ``judge`` (the screen's judge);
        recordings keep it, so a replay knows which calls were the brain's."""
        put(self, "layout", layout)
        put(self, "sensors", sensors)
        put(self, "_given", dict(images or {}))
        put(self, "_messages", Lazy(lambda: messages) if messages is not None else Lazy(self._render))

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"Prompt is immutable: cannot set {name}")

    def __repr__(self) -> str:
        return f"Prompt(step={self.step}, attempt={self.attempt}, encoding={self.encoding!r}, purpose={self.purpose!r})"

    def replace(self, **changes: Any) -> Prompt:
        """A copy with some fields changed (``messages`` given: an explicit-message prompt)."""
        data: dict[str, Any] = {k: getattr(self, k) for k in ("response_schema", "observation", "instruction", "step",
                                                             "attempt", "feedback", "reference_state", "encoding",
                                                             "purpose")}
        if "messages" not in changes:
            if self.layout is not None:
                data.update(layout=self.layout, sensors=self.sensors)
            else:
                data["messages"] = self.messages
        data.update(changes)
        return Prompt(**data)

    # -- what a model reads ------------------------------------------------------------------
    @property
    def messages(self) -> list[dict[str, Any]]:
        """The chat messages (an assembled prompt encodes its images here, once)."""
        return self._messages.get()

    @property
    def images(self) -> dict[str, bytes]:
        """The PNG bytes behind the prompt's image parts (``camera``, ``lidar``): what the store
        writes, the very bytes a model was (or would be) sent; encoded once, on first read."""
        if self.layout is None or self.sensors is None:
            return dict(self._given)
        sensors = self.sensors
        return {name: _png(sensors.value("image", name)) for kind, name in self.layout.user if kind == "image"}

    @property
    def sent_images(self) -> dict[str, bytes]:
        """The prompt's images that have been encoded so far: what a model was sent (it read
        ``messages``) or the store asked for. Encodes nothing; empty for a brain that read only the
        structured fields (the scripted pilot, the Gymnasium env)."""
        if self.layout is None or self.sensors is None:
            return dict(self._given)
        cache = self.sensors.cache
        return {name: _png(cache[("image", name)]) for kind, name in self.layout.user
                if kind == "image" and ("image", name) in cache}

    def part_value(self, kind: str, value: str) -> Any:
        """A layout part's value: its text, or the sensor part made (once) from the pixels."""
        if kind == "text":
            return value
        if self.sensors is None:
            raise ValueError(f"a lazy prompt's {kind} part {value!r} needs its sensors")
        return self.sensors.value(kind, value)

    def _render(self, image: str = "image") -> list[dict[str, Any]]:
        layout = self.layout
        if layout is None:  # pragma: no cover - only assembled prompts render
            raise ValueError("no layout to render")
        user: str | list[dict[str, Any]]
        if layout.joined:
            user = "\n".join(str(self.part_value(k, v)) for k, v in layout.user)
        else:
            user = [{"type": "image_url", "image_url": {"url": _data_url(self.part_value(image, v)),
                                                        "detail": layout.detail}}
                    if k == "image" else {"type": "text", "text": str(self.part_value(k, v))} for k, v in layout.user]
        return [{"role": "system", "content": layout.system}, {"role": "user", "content": user}]

    def texts(self) -> tuple[str, str]:
        """The system text and the user message's text parts (images left out), without encoding
        any image (a text encoding's sensor summaries are part of its text)."""
        if self.layout is not None:
            user = [str(self.part_value(k, v)) for k, v in self.layout.user if k != "image"]
            return self.layout.system, "\n".join(user)
        system, parts = "", []
        for m in self.messages:
            content = m.get("content")
            if m.get("role") == "system":
                system = content if isinstance(content, str) else " ".join(
                    p.get("text", "") for p in content or [] if p.get("type") == "text")
            elif m.get("role") == "user":
                if isinstance(content, str):
                    parts.append(content)
                else:
                    parts.extend(p.get("text", "") for p in content or [] if p.get("type") == "text")
        return system, "\n".join(parts)

    # -- replay keys -------------------------------------------------------------------------
    @property
    def key(self) -> str:
        """A stable hash of what a model sees, used by replay. For an assembled prompt (version
        :data:`KEY_VERSION`) it covers the message layout, the schema and the pixels' digest, so
        computing it encodes nothing; for a prompt given its messages, the messages and schema."""
        return self.key_at(KEY_VERSION)

    def key_at(self, version: int) -> str:
        """The prompt's key as key ``version`` (1, 2 or 3) defines it; a prompt given its messages
        has only the version 1 key."""
        if version == 1 or self.layout is None or self.sensors is None:
            return self.legacy_key
        if version not in PIXEL_DIGESTS:
            raise ValueError(f"unknown prompt key version {version}; known: 1, {', '.join(map(str, PIXEL_DIGESTS))}")
        pixels = self.sensors.digest(PIXEL_DIGESTS[version])
        step_part = {"v": version, "user": [list(p) for p in self.layout.user], "detail": self.layout.detail,
                     "joined": self.layout.joined, "pixels": pixels}
        if version == 2:
            blob = json.dumps({**step_part, "system": self.layout.system, "s": self.response_schema}, sort_keys=True)
        else:  # version 3: the system prompt and schema, the same for every step of a trial, hashed once
            blob = json.dumps({**step_part, "fixed": _fixed_digest(self.layout.system, self.response_schema)},
                              sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:32]

    def older_keys(self) -> Iterator[str]:
        """The keys of the earlier versions, newest first, without repeats (what replay tries when a
        recording holds no call under :attr:`key`), each computed only when asked for: version 1
        renders the PNGs."""
        seen = {self.key}
        for version in range(KEY_VERSION - 1, 0, -1):
            k = self.key_at(version)
            if k not in seen:
                seen.add(k)
                yield k

    @property
    def legacy_key(self) -> str:
        """Key version 1: a hash of the rendered messages (PNG bytes included, as the encoder of
        version 1 wrote them) and the schema, what recordings made before :data:`KEY_VERSION` 2
        are looked up by."""
        messages = self.messages if self.layout is None else self._render("legacy_image")
        blob = json.dumps({"m": messages, "s": self.response_schema}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:32]
