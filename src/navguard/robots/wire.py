"""What a robot reads off a topic is bounded before it is believed, and no callback kills its executor.

- :func:`read_json_object` -- JSON from a ``std_msgs/String`` (``/navguard/reset``,
  ``/navguard/scene``): at most ``max_chars`` characters, nested at most ``max_depth`` deep
  (checked by one linear scan *before* the parser runs, so 100,000 nested ``[`` cost a scan, not
  a RecursionError), one JSON object, no duplicate keys (the last one does not silently win),
  no NaN or Infinity. Anything else is a ValueError naming what was wrong.
- :func:`guarded` -- wraps a subscription callback: any exception it raises is logged and
  counted, and the message is dropped; the executor thread never sees it.
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Callable
from typing import Any

from navguard.log import unique_keys

log = logging.getLogger(__name__)

MAX_DEPTH = 32
"""Deepest nesting of arrays and objects a topic's JSON may have."""
RESET_CHARS = 4096
"""A reset request (world, seed, id) is small."""
SCENE_CHARS = 1 << 20
"""A served scene (room, walls, obstacles, settings) fits in 1 MiB."""


def json_depth_exceeds(text: str, max_depth: int) -> bool:
    """True when arrays/objects in ``text`` nest deeper than ``max_depth`` (strings skipped)."""
    depth, in_string, escaped = 0, False, False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            if depth > max_depth:
                return True
        elif ch in "]}":
            depth -= 1
    return False


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def read_json_object(text: Any, *, max_chars: int, max_depth: int = MAX_DEPTH) -> dict[str, Any]:
    """The JSON object in ``text``; ValueError when it is not text, too long, too deep, not an
    object, has a duplicate key or a NaN/Infinity."""
    if not isinstance(text, str):
        raise ValueError(f"expected JSON text, got {type(text).__name__}")
    if len(text) > max_chars:
        raise ValueError(f"message of {len(text)} characters, more than {max_chars}")
    if json_depth_exceeds(text, max_depth):
        raise ValueError(f"JSON nested deeper than {max_depth} levels")
    try:
        value = json.loads(text, object_pairs_hook=unique_keys, parse_constant=_no_constant)
    except RecursionError:  # unreachable after the depth scan; kept as a plain refusal all the same
        raise ValueError("JSON nested too deeply") from None
    if not isinstance(value, dict):
        raise ValueError(f"expected a JSON object, got {type(value).__name__}")
    return value


class CallbackErrors:
    """Counts (and keeps the last few of) the exceptions guarded callbacks swallowed, per topic."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self.counts: dict[str, int] = {}
        self.last: list[str] = []

    def add(self, what: str, exc: BaseException) -> None:
        """Record one dropped message."""
        with self._lock:
            self.counts[what] = self.counts.get(what, 0) + 1
            self.last = (self.last + [f"{what}: {type(exc).__name__}: {str(exc)[:200]}"])[-5:]


def guarded(callback: Callable[[Any], None], what: str, errors: CallbackErrors) -> Callable[[Any], None]:
    """``callback`` that never raises: a failure is logged, counted in ``errors`` and the message dropped."""

    def run(msg: Any) -> None:
        try:
            callback(msg)
        except Exception as exc:  # a bad message must not stop the executor: log, count, drop
            errors.add(what, exc)
            log.warning("navguard: dropped a %s message: %s: %s", what, type(exc).__name__, str(exc)[:200])

    return run
