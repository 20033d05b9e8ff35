"""Robot settings that cannot switch a safety check off, and the velocity guard of every publisher.

Two rules, both enforced here and nowhere else:

- **Every robot setting is valid by construction.** A settings dataclass declares each numeric
  field with :func:`bounded` (a closed or open range and a unit), each enumerated one with
  :func:`choice` and each ROS name with :func:`ros_name`; :func:`check_fields` (called from the
  dataclass's ``__post_init__``) refuses NaN, infinities, booleans posing as numbers and
  anything outside the range with a :class:`SettingError` naming the key, the value and the
  allowed range, in one line. A NaN stop distance or a NaN staleness limit cannot exist.
- **No velocity outside the limits, and no NaN or infinity, is ever sent.**
  :func:`guard_velocity` is the one check in front of every velocity publisher (ros2,
  rosbridge, EyeSim, ros2-sim's drive): it passes a finite velocity within the limits through
  unchanged and turns anything else into zero plus the reason, which the adapter turns into a
  failed trial.
"""

from __future__ import annotations

import dataclasses
import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from navguard.errors import ConfigError

_TOPIC = re.compile(r"^~?/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")
_NODE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_FRAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_./-]*$")
_PATTERNS = {"topic": (_TOPIC, "a ROS topic name such as /cmd_vel"),
             "namespace": (re.compile(r"^$|^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$"),
                           "empty or a ROS namespace such as /robot1"),
             "node": (_NODE, "a ROS node name: letters, digits and _, not starting with a digit"),
             "frame": (_FRAME, "a frame id such as base_link"),
             "host": (re.compile(r"^[A-Za-z0-9_.:\[\]-]+$"), "a host name or address")}


TWIST_TYPES = ("geometry_msgs/Twist", "geometry_msgs/TwistStamped")
IMAGE_TYPES = ("sensor_msgs/Image", "sensor_msgs/CompressedImage")
QOS_NAMES = ("sensor_data", "reliable", "best_effort", "system_default", "latched")


class SettingError(ConfigError):
    """A robot setting outside its allowed values; ``key`` names it (one line, exit 2)."""

    def __init__(self, message: str, *, key: str) -> None:
        super().__init__(message)
        self.key = key


@dataclass(frozen=True)
class Bound:
    """An allowed range ``lo..hi`` (each end open or closed) and its unit, for messages."""

    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""

    def __contains__(self, v: object) -> bool:
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            return False
        above = v > self.lo if self.lo_open else v >= self.lo
        below = v < self.hi if self.hi_open else v <= self.hi
        return above and below

    def describe(self) -> str:
        """``(0, 3] m/s``: the range as written in error messages."""
        text = f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}"
        return f"{text} {self.unit}".rstrip()


def bounded(default: Any, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False,
            unit: str = "") -> Any:
    """A dataclass field whose value must be a finite number in the range (see :class:`Bound`)."""
    return field(default=default, metadata={"bound": Bound(lo, hi, lo_open, hi_open, unit)})


def positive(default: Any, hi: float, unit: str = "") -> Any:
    """A dataclass field in ``(0, hi]``."""
    return bounded(default, 0.0, hi, lo_open=True, unit=unit)


def choice(default: str, *options: str) -> Any:
    """A dataclass field whose value must be one of ``options``."""
    return field(default=default, metadata={"choices": tuple(options)})


def ros_name(default: str, kind: str = "topic") -> Any:
    """A dataclass field holding a ROS name of ``kind`` (topic, namespace, node, frame, host)."""
    return field(default=default, metadata={"pattern": kind})


def expected(f: dataclasses.Field[Any]) -> str:
    """What field ``f`` takes, as an error message says it (``a finite number in (0, 3] m/s``)."""
    meta = f.metadata
    if "bound" in meta:
        kind = "a whole number" if f.type in ("int", int) else "a finite number"
        return f"{kind} in {meta['bound'].describe()}"
    if "choices" in meta:
        return f"one of {', '.join(meta['choices'])}"
    if "pattern" in meta:
        return _PATTERNS[meta["pattern"]][1]
    return "true or false" if f.type in ("bool", bool) else f"a {f.type}"


def show(value: Any) -> str:
    """A value as an error message shows it (``nan``, ``-1``, ``'fast'``)."""
    if isinstance(value, float):
        return f"{value:g}"
    return repr(value) if isinstance(value, str) else str(value)


def check_fields(obj: Any, label: str) -> None:
    """SettingError for the first field of dataclass ``obj`` outside its declared values.

    Numeric fields must be declared with a bound: an undeclared int or float field is itself an
    error, so no new setting can slip in unchecked.
    """
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        meta = f.metadata
        where = f"{label} {f.name}={show(v)}"
        if "bound" in meta:
            b: Bound = meta["bound"]
            if f.type in ("int", int) and (not isinstance(v, int) or isinstance(v, bool)):
                raise SettingError(f"{where}: must be a whole number in {b.describe()}", key=f.name)
            if v not in b:
                kind = "a whole number" if f.type in ("int", int) else "a finite number"
                raise SettingError(f"{where}: must be {kind} in {b.describe()}", key=f.name)
        elif "choices" in meta:
            if v not in meta["choices"]:
                raise SettingError(f"{where}: must be one of {', '.join(meta['choices'])}", key=f.name)
        elif "pattern" in meta:
            pattern, what = _PATTERNS[meta["pattern"]]
            if not isinstance(v, str) or not pattern.match(v):
                raise SettingError(f"{where}: must be {what}", key=f.name)
        elif isinstance(v, bool) or f.type in ("bool", bool):
            if not isinstance(v, bool):
                raise SettingError(f"{where}: must be true or false", key=f.name)
        elif isinstance(v, (int, float)):
            raise SettingError(f"{label} {f.name}: a numeric setting without a declared range", key=f.name)


def require(ok: bool, key: str, message: str) -> None:
    """SettingError(``message``) naming ``key`` unless ``ok`` (for rules across two fields)."""
    if not ok:
        raise SettingError(message, key=key)


# ---- bounded waits ------------------------------------------------------------------------------------
MAX_WAIT_S = 3600.0
"""No wait of a robot adapter is longer than an hour."""


class Deadline:
    """The end of a wait: ``seconds`` from now, a finite number in ``[0, MAX_WAIT_S]`` by construction
    (ValueError otherwise), so no wait loop built on one can run for ever, whatever its settings say.
    """

    def __init__(self, seconds: float, *, clock: Callable[[], float] = time.monotonic) -> None:
        if not (isinstance(seconds, (int, float)) and not isinstance(seconds, bool) and math.isfinite(seconds)
                and 0 <= seconds <= MAX_WAIT_S):
            raise ValueError(f"a wait must last a finite number of seconds in [0, {MAX_WAIT_S:g}], got {seconds!r}")
        self.seconds = float(seconds)
        self._clock = clock
        self._end = clock() + self.seconds

    def left(self) -> float:
        """Seconds until the deadline (0 once it passed)."""
        return max(0.0, self._end - self._clock())

    def expired(self) -> bool:
        """True once the deadline passed."""
        return self._clock() > self._end


# ---- the velocity guard ---------------------------------------------------------------------------
_SLACK = 1e-9  # rounding room: a profile speed equal to the limit may differ from it in the last bit


def guard_velocity(linear_mps: float, angular_rps: float, max_linear_mps: float,
                   max_angular_rps: float) -> tuple[float, float, str | None]:
    """The velocity that may be sent: ``(linear, angular, None)`` when both are finite and within
    ``±max``, else ``(0.0, 0.0, reason)``. Limits that are not finite and positive refuse everything.

    Never clamps: a velocity beyond the limits means something upstream is wrong, so the caller
    sends zero and fails the trial with the reason. Pure; safe to call from any thread.
    """
    limits = (max_linear_mps, max_angular_rps)
    if not all(isinstance(x, (int, float)) and math.isfinite(x) and x > 0 for x in limits):
        return 0.0, 0.0, f"velocity guard: limits {show(max_linear_mps)} m/s, {show(max_angular_rps)} rad/s are invalid"
    for name, value, lim, unit in (("linear", linear_mps, max_linear_mps, "m/s"),
                                   ("angular", angular_rps, max_angular_rps, "rad/s")):
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
            return 0.0, 0.0, f"velocity guard: {name} velocity {show(value)} {unit} is not a finite number"
        if abs(value) > lim * (1.0 + _SLACK):
            return 0.0, 0.0, (f"velocity guard: {name} velocity {value:.4g} {unit} is beyond the limit "
                              f"{lim:.4g} {unit}")
    return float(linear_mps), float(angular_rps), None
