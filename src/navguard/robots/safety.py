"""Real-robot safety shared by the rosbridge and EyeSim adapters, whatever the brain says.

Three parts, each usable and testable on its own:

- :func:`path_obstacle` -- the reactive stop: is there a LiDAR return inside the safety
  distance (grown by the stopping distance at the current speed) in the front sector when
  driving forward, the rear sector when driving backward?
- :class:`StopLatch` -- "Stop always wins": once a stop is requested (Stop command,
  reactive stop, watchdog), every velocity that passes the latch is zero until the next
  command explicitly re-arms it.
- :class:`Watchdog` -- sends zero velocity when a command overruns its time budget, a
  sensor goes stale or the connection drops; :meth:`Watchdog.check` is pure (pass the time),
  :meth:`Watchdog.start` runs it on a thread for adapters whose transport is asynchronous.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from navguard.perception.scan import travel_sector

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SafetyConfig:
    """Safety thresholds (metres, seconds, degrees).

    ``stop_distance_m`` is measured from the LiDAR centre (robot radius included);
    the trigger distance grows by ``v**2 / (2 * decel_mps2) + v * reaction_s`` at speed v.
    A return closer than ``contact_m`` when the stop fires counts as a collision.
    ``nan_blocks``: an invalid reading in the sector stops the robot (fail closed).
    """

    stop_distance_m: float = 0.15
    sector_half_deg: float = 30.0
    decel_mps2: float = 0.5
    reaction_s: float = 0.1
    contact_m: float = 0.11
    nan_blocks: bool = True
    stale_after_s: float = 0.5
    budget_factor: float = 2.0
    budget_grace_s: float = 2.0

    def __post_init__(self) -> None:
        positive = ("stop_distance_m", "sector_half_deg", "decel_mps2", "stale_after_s")
        for name in positive + ("reaction_s", "contact_m", "budget_factor", "budget_grace_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)) or v < 0 or (name in positive and v == 0):
                raise ValueError(f"safety {name}={v!r}: must be a finite number "
                                 f"{'> 0' if name in positive else '>= 0'}")
        if self.sector_half_deg > 180 or self.budget_factor < 1:
            raise ValueError("sector_half_deg <= 180 and budget_factor >= 1 required")


@dataclass(frozen=True)
class Obstacle:
    """The LiDAR return that triggered a reactive stop."""

    range_m: float
    bearing_deg: int
    trigger_m: float

    def describe(self, direction: int) -> str:
        side = "front" if direction > 0 else "rear"
        rng = "an invalid reading" if math.isnan(self.range_m) else f"an obstacle at {self.range_m:.3f} m"
        return (f"reactive stop: {rng} (bearing {self.bearing_deg} deg) in the {side} sector, "
                f"inside {self.trigger_m:.3f} m")


def trigger_distance(speed_mps: float, cfg: SafetyConfig) -> float:
    """Safety distance at ``speed_mps``: the static distance plus the stopping distance."""
    v = abs(speed_mps)
    return cfg.stop_distance_m + v * v / (2.0 * cfg.decel_mps2) + v * cfg.reaction_s


def path_obstacle(lidar_m: np.ndarray | None, direction: int, speed_mps: float,
                  cfg: SafetyConfig) -> Obstacle | None:
    """The nearest offending return on the path, or None when the path is clear.

    ``lidar_m`` is our 360 scan; None (no scan at all) blocks, as does NaN when
    ``cfg.nan_blocks``. ``direction`` is +1 forward, -1 backward, 0 (turning) never blocks.
    """
    if direction == 0:
        return None
    trig = trigger_distance(speed_mps, cfg)
    if lidar_m is None:
        return Obstacle(math.nan, 0 if direction > 0 else 180, trig)
    idx = travel_sector(direction, cfg.sector_half_deg)
    r = np.asarray(lidar_m, dtype=np.float64)[idx]
    if cfg.nan_blocks and np.isnan(r).any():
        return Obstacle(math.nan, int(idx[int(np.argmax(np.isnan(r)))]), trig)
    close = np.where(np.isfinite(r) & (r < trig))[0]
    if close.size == 0:
        return None
    j = close[int(np.argmin(r[close]))]
    return Obstacle(float(r[j]), int(idx[j]), trig)


class StopLatch:
    """Stop always wins: a latched stop zeroes every velocity until :meth:`rearm`.

    Thread-safe; :meth:`request` may be called from a watchdog thread while the control
    loop calls :meth:`gate`. The first reason is kept (it explains why motion ended).
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._reason: str | None = None

    def request(self, reason: str) -> None:
        """Latch a stop (idempotent; keeps the first reason)."""
        with self._lock:
            if self._reason is None:
                self._reason = reason

    @property
    def reason(self) -> str | None:
        """Why the latch is set, or None when motion is allowed."""
        with self._lock:
            return self._reason

    def rearm(self) -> None:
        """Allow motion again (only at the start of a new Move or Turn)."""
        with self._lock:
            self._reason = None

    def gate(self, linear: float, angular: float) -> tuple[float, float]:
        """The velocity that may be sent: zero while latched."""
        with self._lock:
            return (0.0, 0.0) if self._reason is not None else (linear, angular)


@dataclass(frozen=True)
class Trip:
    """A watchdog intervention: why, when, and whether the adapter must raise RobotError."""

    reason: str
    time_s: float
    fatal: bool


class Watchdog:
    """Zero velocity on command overrun, stale sensors or a lost connection.

    ``send_zero`` publishes a zero velocity (it may raise when the link is down: the
    failure is recorded in :attr:`errors` and logged, and the trip still stands).
    ``connected`` reports the link (None: no link to watch). Sensors are watched only
    while a command is armed. :attr:`trips` records every intervention.
    """

    def __init__(self, send_zero: Callable[[], None], latch: StopLatch, cfg: SafetyConfig, *,
                 connected: Callable[[], bool] | None = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._send_zero = send_zero
        self._latch = latch
        self._cfg = cfg
        self._connected = connected
        self._clock = clock
        self._lock = threading.Lock()
        self._seen: dict[str, float] = {}
        self._deadline: float | None = None
        self._watch: tuple[str, ...] = ()
        self._was_connected = True
        self.trips: list[Trip] = []
        self.errors: list[str] = []
        self.zero_sent: list[float] = []
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    def feed(self, sensor: str, t: float | None = None) -> None:
        """A message from ``sensor`` arrived (at ``t``, default now)."""
        with self._lock:
            self._seen[sensor] = self._clock() if t is None else t

    def arm(self, budget_s: float, sensors: tuple[str, ...] = ()) -> None:
        """Start watching a command: it must end within ``budget_s``; ``sensors`` must stay fresh."""
        with self._lock:
            self._deadline = self._clock() + budget_s
            self._watch = tuple(sensors)

    def disarm(self) -> None:
        """The command ended: stop watching its budget and its sensors."""
        with self._lock:
            self._deadline, self._watch = None, ()

    def budget_for(self, nominal_s: float) -> float:
        """The time budget of a command expected to take ``nominal_s``."""
        return self._cfg.budget_factor * nominal_s + self._cfg.budget_grace_s

    def check(self, now: float | None = None) -> Trip | None:
        """Pure check at ``now``: the first violated condition, or None. Does not act."""
        now = self._clock() if now is None else now
        if self._connected is not None and not self._connected():
            return Trip("connection to the robot lost", now, True)
        with self._lock:
            deadline, watch = self._deadline, self._watch
            seen = dict(self._seen)
        if deadline is None:
            return None
        for s in watch:
            last = seen.get(s)
            if last is None or now - last > self._cfg.stale_after_s:
                age = "never received" if last is None else f"{now - last:.2f} s old"
                return Trip(f"sensor {s} stale ({age}, limit {self._cfg.stale_after_s:g} s)", now, True)
        if now > deadline:
            return Trip("command overran its time budget", now, False)
        return None

    def trip(self, trip: Trip) -> None:
        """Act on ``trip``: latch the stop, send zero velocity, record it."""
        self._latch.request(f"watchdog: {trip.reason}")
        with self._lock:
            self.trips.append(trip)
            self._deadline, self._watch = None, ()
        self.send_zero()

    def send_zero(self) -> bool:
        """Send zero velocity now; False (recorded in :attr:`errors`) when it could not be sent."""
        try:
            self._send_zero()
        except Exception as exc:  # the link may be gone: record, the caller raises RobotError
            msg = f"zero velocity could not be sent: {type(exc).__name__}: {exc}"
            log.warning("navguard safety: %s", msg)
            self.errors.append(msg)
            return False
        self.zero_sent.append(self._clock())
        return True

    def poll(self) -> Trip | None:
        """One check-and-act step (what the thread runs); also catches a link that just dropped."""
        trip = self.check()
        if trip is not None:
            if trip.fatal and "connection" in trip.reason and not self._was_connected:
                return trip  # already acted on this drop
            self._was_connected = "connection" not in trip.reason
            self.trip(trip)
        else:
            self._was_connected = True
        return trip

    def start(self, period_s: float = 0.02) -> None:
        """Run :meth:`poll` every ``period_s`` on a daemon thread until :meth:`stop`."""
        if self._thread is not None:
            return
        self._stop.clear()

        def loop() -> None:
            while not self._stop.wait(period_s):
                self.poll()

        self._thread = threading.Thread(target=loop, name="navguard-watchdog", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread (waits up to 1 s)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    @property
    def last_trip(self) -> Trip | None:
        """The most recent intervention."""
        with self._lock:
            return self.trips[-1] if self.trips else None
