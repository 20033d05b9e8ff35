"""Closed-loop Move/Turn on odometry with speed and acceleration limits, and config loading.

:func:`run_closed_loop` drives one Move or Turn through a :class:`MotionIO` (send a
velocity, read the latest odometry pose and scan): a trapezoidal speed profile
(accelerate at the limit, cruise, decelerate so that ``v = sqrt(2 a d)`` reaches zero at
the goal), the reactive stop of :mod:`navguard.robots.safety` on every cycle, stall
detection (commanded motion but no odometry progress: a bumper or a wall), and zero
velocity on every exit. Progress is measured from odometry: the signed displacement
along the start heading for a Move, the unwrapped yaw change for a Turn.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from navguard.errors import ConfigError, RobotError
from navguard.robots.limits import Deadline, SettingError, expected
from navguard.robots.safety import SafetyConfig, StopLatch, path_obstacle
from navguard.types import Move, Pose, Turn, wrap_angle


@dataclass(frozen=True)
class MotionLimits:
    """Speed/acceleration limits and goal tolerances (SI; angles in radians)."""

    max_linear_mps: float = 0.2
    max_angular_rps: float = math.radians(60.0)
    linear_accel_mps2: float = 0.5
    angular_accel_rps2: float = math.radians(180.0)
    min_linear_mps: float = 0.03
    min_angular_rps: float = math.radians(8.0)
    distance_tol_m: float = 0.005
    angle_tol_rad: float = math.radians(1.0)
    control_hz: float = 25.0
    stall_s: float = 0.8
    settle_s: float = 0.25

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            low_ok = v >= 0 if f.name == "settle_s" else v > 0
            if not (isinstance(v, (int, float)) and math.isfinite(v) and low_ok):
                raise ConfigError(f"motion limit {f.name}={v!r}: must be a finite number "
                                  f"{'>= 0' if f.name == 'settle_s' else '> 0'}")

    def nominal_s(self, command: Move | Turn) -> float:
        """Time the command should take with these limits (trapezoid, plus settling)."""
        if isinstance(command, Move):
            d, v, a = abs(command.signed_m), self.max_linear_mps, self.linear_accel_mps2
        else:
            d, v, a = abs(command.radians), self.max_angular_rps, self.angular_accel_rps2
        ramp = v * v / a  # distance spent accelerating and decelerating
        t = 2 * math.sqrt(d / a) if d < ramp else d / v + v / a
        return t + self.settle_s


def profile_speed(remaining: float, current: float, vmax: float, accel: float, dt: float, vmin: float) -> float:
    """Next speed magnitude: accelerate, cruise, or brake to stop exactly at the goal."""
    if remaining <= 0:
        return 0.0
    v = min(vmax, abs(current) + accel * dt, math.sqrt(2.0 * accel * remaining))
    return max(v, min(vmin, vmax))


class Progress:
    """Motion since ``start`` from odometry: signed distance along the start heading, unwrapped yaw."""

    def __init__(self, start: Pose) -> None:
        self.start = start
        self._yaw = start.theta
        self.turned = 0.0

    def update(self, pose: Pose) -> tuple[float, float]:
        """(moved_m, turned_rad) at ``pose``."""
        self.turned += wrap_angle(pose.theta - self._yaw)
        self._yaw = pose.theta
        dx, dy = pose.x - self.start.x, pose.y - self.start.y
        moved = dx * math.cos(self.start.theta) + dy * math.sin(self.start.theta)
        return moved, self.turned


class MotionIO(Protocol):
    """What the closed loop needs from an adapter."""

    def send_velocity(self, linear_mps: float, angular_rps: float) -> None: ...

    def latest_pose(self) -> Pose: ...

    def latest_scan(self) -> np.ndarray | None: ...

    def fault(self) -> str | None: ...


@dataclass
class MotionResult:
    """What one closed-loop command did."""

    moved_m: float
    turned_rad: float
    duration_s: float
    stopped_reason: str | None = None
    collided: bool = False
    obstacle_range_m: float | None = None


def run_closed_loop(command: Move | Turn, io: MotionIO, limits: MotionLimits, safety: SafetyConfig,
                    latch: StopLatch, *, budget_s: float, clock: Callable[[], float] = time.monotonic,
                    sleep: Callable[[float], None] = time.sleep) -> MotionResult:
    """Drive ``command`` to completion, a reactive stop, a stall, a latched stop or the budget.

    Raises RobotError (after zero velocity) when ``io.fault()`` reports a fatal fault.
    The loop is bounded by ``budget_s`` whatever the odometry says.
    """
    is_move = isinstance(command, Move)
    goal = command.signed_m if isinstance(command, Move) else command.radians
    sign = 1.0 if goal >= 0 else -1.0
    vmax = limits.max_linear_mps if is_move else limits.max_angular_rps
    accel = limits.linear_accel_mps2 if is_move else limits.angular_accel_rps2
    vmin = limits.min_linear_mps if is_move else limits.min_angular_rps
    tol = limits.distance_tol_m if is_move else limits.angle_tol_rad
    dt = 1.0 / limits.control_hz
    t0 = clock()
    deadline = Deadline(budget_s, clock=clock)  # a finite budget by construction
    progress = Progress(io.latest_pose())
    done, speed, reason, collided, obstacle = 0.0, 0.0, None, False, None
    last_gain_t, best = t0, 0.0
    try:
        while True:
            now = clock()
            fault = io.fault()
            if fault is not None:
                raise RobotError(fault)
            if latch.reason is not None:
                reason = latch.reason
                break
            moved, turned = progress.update(io.latest_pose())
            done = moved if is_move else turned
            remaining = abs(goal) - sign * done
            if remaining <= tol:
                break
            if deadline.expired():
                reason = f"command overran its time budget ({budget_s:.1f} s)"
                latch.request(reason)
                break
            if sign * done > best + 0.002 * (1 if is_move else 0.5):
                best, last_gain_t = sign * done, now
            elif speed > 0 and now - last_gain_t > limits.stall_s:
                reason, collided = f"stalled: no odometry progress for {limits.stall_s:g} s", True
                latch.request(reason)
                break
            if is_move:
                hit = path_obstacle(io.latest_scan(), int(sign), speed, safety)
                if hit is not None:
                    reason, obstacle = hit.describe(int(sign)), hit.range_m
                    collided = bool(math.isfinite(hit.range_m) and hit.range_m < safety.contact_m)
                    latch.request(reason)
                    break
            # brake early by one control period plus the odometry delay (latency compensation)
            speed = profile_speed(remaining - speed * 2.0 * dt, speed, vmax, accel, dt, vmin)
            lin, ang = latch.gate(sign * speed if is_move else 0.0, 0.0 if is_move else sign * speed)
            io.send_velocity(lin, ang)
            sleep(dt)
    finally:
        io.send_velocity(0.0, 0.0)
    # let the base come to rest, then measure what really happened (overshoot included)
    end = clock() + limits.settle_s
    while clock() < end:
        sleep(dt)
        io.send_velocity(0.0, 0.0)
    moved, turned = progress.update(io.latest_pose())
    return MotionResult(moved_m=moved if is_move else 0.0, turned_rad=turned if not is_move else 0.0,
                        duration_s=clock() - t0, stopped_reason=reason, collided=collided,
                        obstacle_range_m=obstacle)


# ---- configuration: dataclass defaults < TOML file < environment < explicit overrides ---------
_TRUE, _FALSE = {"1", "true", "yes", "on"}, {"0", "false", "no", "off"}


def _coerce(value: Any, like: Any, f: dataclasses.Field[Any], label: str) -> Any:
    """``value`` (text from the CLI or the environment, or a TOML value) as the type of ``like``.

    Strict: a boolean is true/false/yes/no/on/off/1/0 and nothing else, a number is never a
    boolean, a whole-number setting takes no fraction. Ranges are checked by the dataclass.
    """
    bad = SettingError(f"{label} {f.name}={value!r}: must be {expected(f)}", key=f.name)
    if isinstance(like, bool):
        text = str(value).strip().lower()
        if isinstance(value, bool) or (isinstance(value, str) and text in _TRUE | _FALSE):
            return value if isinstance(value, bool) else text in _TRUE
        raise bad
    if isinstance(value, bool):
        raise bad
    try:
        if isinstance(like, float):
            return float(value) if isinstance(value, (int, float)) else float(str(value).strip())
        if isinstance(like, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            return value if isinstance(value, int) else int(str(value).strip())
    except ValueError:
        raise bad from None
    if not isinstance(value, str):
        raise bad
    return value


def load_config(cls: type, *, env_prefix: str, toml_section: str, config_env: str,
                overrides: dict[str, Any] | None = None, label: str | None = None,
                other_prefixes: tuple[str, ...] = ()) -> Any:
    """Build dataclass ``cls`` from defaults, the TOML file named by ``$config_env``
    (table ``[toml_section]``), env vars ``{env_prefix}{FIELD}`` and ``overrides``.

    Every source is checked: an unknown key (in the table, or an env var with the prefix that
    names no field and is not ``config_env`` nor under one of ``other_prefixes``) is an error,
    and so is a value that does not read as its field's type or lies outside its range (the
    error says where the value came from).
    """
    label = str(label or getattr(cls, "LABEL", toml_section))
    fields = {f.name: f for f in dataclasses.fields(cls)}
    values: dict[str, Any] = {}
    source: dict[str, str] = {}
    path = os.environ.get(config_env)
    if path:
        try:
            with open(path, "rb") as fh:
                table = tomllib.load(fh).get(toml_section, {})
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ConfigError(f"{config_env}={path}: {exc}") from exc
        if not isinstance(table, dict):
            raise ConfigError(f"{path}: [{toml_section}] must be a table")
        unknown = set(table) - set(fields)
        if unknown:
            raise ConfigError(f"{path} [{toml_section}]: unknown keys {sorted(unknown)}; known: {sorted(fields)}")
        values.update(table)
        source.update({k: f"{path} [{toml_section}]" for k in table})
    for key in sorted(os.environ):
        if not key.startswith(env_prefix) or key == config_env or (other_prefixes and key.startswith(other_prefixes)):
            continue
        name = key[len(env_prefix):].lower()
        if name not in fields:
            raise ConfigError(f"{key} names no {label} setting; known: {', '.join(sorted(fields))}")
        values[name], source[name] = os.environ[key], key
    for name, v in (overrides or {}).items():
        values[name] = v
        source.pop(name, None)  # the error names the key and value as given: no other source to add
    defaults = cls()
    try:
        out = {k: _coerce(v, getattr(defaults, k), fields[k], label) if getattr(defaults, k) is not None else v
               for k, v in values.items()}
        return dataclasses.replace(defaults, **out)
    except SettingError as exc:
        where = source.get(exc.key)
        raise SettingError(f"{exc} (from {where})" if where else str(exc), key=exc.key) from None
