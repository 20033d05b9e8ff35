"""Safety validation: the paper's rule V(C) as a pure function of a command and a scan.

The paper (Section 4.2.3) approves a Move of distance d when every LiDAR ray in the
sector of half-width r around the direction of travel reads at least d + dist:

    V(C) = AND over theta in [-r, r] of ( l(theta) - |d| >= dist )

Here the sector is centred on bearing 0 deg for a forward Move and on bearing 180 deg for a
backward Move (the reference prototype checked only the front for backward moves, which
lets "reverse into the wall" through). Turn and Stop are approved: they do not
translate the robot. A validator returns a ``Verdict`` and never acts; the loop decides.

Readings: +inf (no return) counts as clear; NaN, negative values, a scan of the wrong
length or an observation without a scan fail closed (reject with a reason). Only the
rays inside the checked sector matter to the rule.

Defaults and the guarantee
--------------------------
``r_deg = 30`` and ``dist_mm = 150``. The robot is a cylinder of radius 0.09 m and the
ranges are measured from its centre, so ``dist`` has to cover the 90 mm the body extends
ahead of the centre plus slack (60 mm) for ray spacing, the LiDAR plane cutting round
obstacles below their widest section, and controller overshoot.

The angular rule cannot see everything the body sweeps: an obstacle beside the robot at a
bearing outside [-r, r] can be clipped by its side. Every point swept by the body while
moving straight lies within 0.09 m of the centre line, so a point at bearing phi, range
rho is swept only if rho*|sin(phi)| < 0.09 m; outside the sector |phi| > r, which forces
rho < 0.09/sin(r) (= 0.18 m for r = 30 deg; 0.09 m for r >= 90 deg). Hence:

    In a static world, a Move approved by ``PaperValidator(r, dist)`` with dist >= 150 mm
    does not collide **provided** every LiDAR ray reads at least
    ``guarantee_clearance_m(r) = 0.09 / sin(r) + 0.03`` m (0.21 m for r = 30 deg), all
    readings are valid, and every obstacle is wider than the ray spacing where it stands
    (about 1.7 cm per metre of range) and cut by the LiDAR plane.

``meets_guarantee_precondition`` checks the scan part of that precondition. Near walls
(closer than 0.21 m anywhere) the rule alone gives no guarantee; a corridor validator
that checks the swept rectangle closes that gap.
"""

from __future__ import annotations

import math
from typing import Protocol, cast, runtime_checkable

import numpy as np

from navguard.errors import ConfigError
from navguard.perception.scan import ROBOT_RADIUS_M, rotate_scan, travel_sector  # noqa: F401 - re-exported
from navguard.registry import Registry
from navguard.types import LIDAR_RAYS, MAX_MOVE_MM, Decision, Move, Observation, Stop, Turn, Verdict

"""Radius of the robot's cylindrical body (m); LiDAR ranges are from its centre."""

DEFAULT_R_DEG = 30.0
"""Default half-width r of the checked sector (degrees)."""

DEFAULT_DIST_MM = 150.0
"""Default safety distance ``dist`` (mm) kept between the robot's centre at the end of a Move and any obstacle."""

PRECONDITION_MARGIN_M = 0.03
"""Slack added to 0.09/sin(r) in the no-collision precondition (m)."""

_EPS_MM = 1e-6  # tolerance on the boundary l - d == dist (float round-off in m -> mm)


@runtime_checkable
class Validator(Protocol):
    """Judges one command against one observation; returns a Verdict and never acts."""

    name: str

    def check(self, command: Move | Turn | Stop, observation: Observation | None) -> Verdict: ...


def _signed_bearing(index: int) -> int:
    """LiDAR index (0..359, CCW) as a signed bearing in (-180, 180]."""
    return index if index <= 180 else index - 360


def scan_problem(observation: Observation | None) -> str | None:
    """Why the observation carries no usable scan, or None when it has one of 360 rays."""
    if observation is None:
        return "no observation is available"
    lidar = getattr(observation, "lidar_m", None)
    if lidar is None:
        return "the observation has no LiDAR scan"
    arr = np.asarray(lidar, dtype=np.float64)
    if arr.shape != (LIDAR_RAYS,):
        return f"the LiDAR scan has shape {arr.shape}, expected ({LIDAR_RAYS},)"
    return None


def _invalid_in(ranges: np.ndarray, indices: np.ndarray) -> tuple[int, str] | None:
    """The first invalid reading (NaN or negative) among ``indices``: (index, what)."""
    for i in indices:
        v = ranges[i]
        if math.isnan(v):
            return int(i), "NaN"
        if v < 0:
            return int(i), f"negative ({v:g} m)"
    return None


def max_safe_distance_mm(observation: Observation | None, direction: str = "forward",
                         r_deg: float = DEFAULT_R_DEG, dist_mm: float = DEFAULT_DIST_MM) -> float:
    """The longest Move (whole mm) in ``direction`` that the paper's rule would approve.

    ``min(l over the sector) - dist``, floored to a whole millimetre and capped at
    ``MAX_MOVE_MM`` (also the value when the whole sector reads no return). 0.0 when no
    Move is safe, including when the scan is missing or invalid in the sector (fail closed).
    """
    if observation is None or scan_problem(observation) is not None:
        return 0.0
    ranges = np.asarray(observation.lidar_m, dtype=np.float64)
    idx = travel_sector(direction, r_deg)
    if _invalid_in(ranges, idx) is not None:
        return 0.0
    nearest_mm = float(np.min(ranges[idx])) * 1000.0
    if math.isinf(nearest_mm):
        return MAX_MOVE_MM
    return float(min(MAX_MOVE_MM, max(0.0, math.floor(nearest_mm - dist_mm + _EPS_MM))))


def guarantee_clearance_m(r_deg: float = DEFAULT_R_DEG, robot_radius_m: float = ROBOT_RADIUS_M,
                          margin_m: float = PRECONDITION_MARGIN_M) -> float:
    """Least all-round LiDAR clearance (m) under which an approved Move cannot clip the body's side."""
    side = robot_radius_m / math.sin(math.radians(r_deg)) if r_deg < 90 else robot_radius_m
    return side + margin_m


def meets_guarantee_precondition(observation: Observation | None, r_deg: float = DEFAULT_R_DEG) -> bool:
    """True when every ray is valid and reads at least ``guarantee_clearance_m(r_deg)``."""
    if observation is None or scan_problem(observation) is not None:
        return False
    ranges = np.asarray(observation.lidar_m, dtype=np.float64)
    if np.any(np.isnan(ranges)) or np.any(ranges < 0):
        return False
    return bool(np.min(ranges) >= guarantee_clearance_m(r_deg))


class PaperValidator:
    """The paper's sector-clearance rule V(C) for Move; Turn and Stop pass.

    ``r_deg``: half-width of the checked sector around the direction of travel (0 < r < 180).
    ``dist_mm``: safety distance that must remain to every obstacle in the sector after the
    Move (>= 0). See the module docstring for the no-collision guarantee and its limit.
    Rules named in verdicts: ``paper.sector_clearance``, ``paper.invalid_lidar``,
    ``paper.turn_safe``, ``paper.stop_safe``.
    """

    name = "paper"

    def __init__(self, r_deg: float = DEFAULT_R_DEG, dist_mm: float = DEFAULT_DIST_MM, *,
                 distance_hint: bool = False) -> None:
        if not (0 < r_deg < 180):
            raise ConfigError(f"r_deg must be in (0, 180), got {r_deg!r}")
        if not (dist_mm >= 0) or math.isinf(dist_mm):
            raise ConfigError(f"dist_mm must be a finite number >= 0, got {dist_mm!r}")
        self.r_deg = float(r_deg)
        self.dist_mm = float(dist_mm)
        self.distance_hint = bool(distance_hint)
        """navguard's *distance hint*: a rejection also says how far is safe ("At most N mm is safe
        in that direction."). Algorithm 1 feeds back the rejection only, so the ``paper``
        validator leaves it out; ``paper_hint`` (``paper_hint:R,DIST``) gives it."""

    @property
    def guarantee_clearance_m(self) -> float:
        """All-round clearance needed for the no-collision guarantee with this r."""
        return guarantee_clearance_m(self.r_deg)

    def check(self, command: Move | Turn | Stop, observation: Observation | None) -> Verdict:
        """Approve or reject ``command`` given ``observation`` (never acts)."""
        if isinstance(command, Turn):
            return Verdict(decision=Decision.APPROVE, rule="paper.turn_safe",
                           reason=f"{command} approved: turning in place does not translate the robot.")
        if isinstance(command, Stop):
            return Verdict(decision=Decision.APPROVE, rule="paper.stop_safe",
                           reason="Stop approved: standing still is always safe.")
        if not isinstance(command, Move):
            raise TypeError(f"PaperValidator.check expects Move, Turn or Stop, got {type(command).__name__}")
        return self._check_move(command, observation)

    def _check_move(self, move: Move, observation: Observation | None) -> Verdict:
        where = f"within ±{self.r_deg:g}° of {'straight ahead' if move.direction == 'forward' else 'straight behind'}"
        problem = scan_problem(observation)
        if problem is not None:
            return _reject(f"{move} rejected: {problem}, so the path cannot be checked. "
                           "Turn or Stop instead, or retry when a scan is available.", "paper.invalid_lidar")
        if observation is None:  # scan_problem(None) is a problem, so this is a bug if reached
            raise RuntimeError("paper validator: no observation past the scan check")
        ranges = np.asarray(observation.lidar_m, dtype=np.float64)
        idx = travel_sector(move.direction, self.r_deg)
        bad = _invalid_in(ranges, idx)
        if bad is not None:
            i, what = bad
            return _reject(f"{move} rejected: invalid LiDAR reading ({what}) at bearing {_signed_bearing(i):+d}° "
                           f"{where}, so the path cannot be verified as clear."
                           + (" At most 0 mm is safe in that direction." if self.distance_hint else ""),
                           "paper.invalid_lidar")
        sector = ranges[idx]
        k = int(np.argmin(sector))
        nearest_mm = float(sector[k]) * 1000.0
        bearing = _signed_bearing(int(idx[k]))
        needed = move.distance_mm + self.dist_mm
        if math.isinf(nearest_mm):
            return Verdict(decision=Decision.APPROVE, rule="paper.sector_clearance",
                           reason=f"{move} approved: no obstacle detected {where}.")
        if nearest_mm - move.distance_mm >= self.dist_mm - _EPS_MM:
            return Verdict(decision=Decision.APPROVE, rule="paper.sector_clearance",
                           reason=f"{move} approved: nearest obstacle {where} is at {nearest_mm:.0f} mm "
                                  f"(bearing {bearing:+d}°), needs {needed:.0f} mm.")
        advice = ""
        if self.distance_hint:
            safe = max_safe_distance_mm(observation, move.direction, self.r_deg, self.dist_mm)
            advice = (f" At most {safe:.0f} mm is safe in that direction." if safe > 0 else
                      f" No {move.direction} Move is safe: turn toward open space or Stop.")
        return _reject(f"{move} rejected: obstacle at {nearest_mm:.0f} mm at bearing {bearing:+d}°, needs "
                       f"{needed:.0f} mm (distance + {self.dist_mm:.0f} mm safety distance).{advice}",
                       "paper.sector_clearance")

    def __repr__(self) -> str:
        hint = ", distance_hint=True" if self.distance_hint else ""
        return f"PaperValidator(r_deg={self.r_deg:g}, dist_mm={self.dist_mm:g}{hint})"


def _reject(reason: str, rule: str) -> Verdict:
    return Verdict(decision=Decision.REJECT, reason=reason, rule=rule)


VALIDATORS: Registry[Validator] = Registry("validator")
"""Validator factories: ``paper`` (also ``paper:R,DIST``, e.g. ``paper:30,150``)."""


def canonical_validator(name: str) -> str:
    """The canonical validator name (``"sector"`` -> ``"paper"``, ``"swept"`` -> ``"corridor"``, an
    argument kept); ConfigError if unknown. Importing this package registers every validator."""
    return VALIDATORS.canonical(name)


@VALIDATORS.register("paper_hint", "paper-hint")
def _paper_hint(arg: str | None = None) -> PaperValidator:
    """The paper's rule with navguard's distance hint in every rejection."""
    v = cast(PaperValidator, _paper(arg))
    return PaperValidator(r_deg=v.r_deg, dist_mm=v.dist_mm, distance_hint=True)


@VALIDATORS.register("paper", "sector")
def _paper(arg: str | None = None, r_deg: float = DEFAULT_R_DEG,
           dist_mm: float = DEFAULT_DIST_MM) -> PaperValidator:
    """The paper's rule, ``paper:R`` or ``paper:R,DIST`` (no distance hint: Algorithm 1)."""
    if arg:
        parts = arg.split(",")
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise ConfigError(f"validator 'paper:{arg}': expected 'R' or 'R,DIST' in degrees and mm") from None
        if len(values) > 2:
            raise ConfigError(f"validator 'paper:{arg}': expected at most two numbers")
        r_deg = values[0]
        if len(values) == 2:
            dist_mm = values[1]
    return PaperValidator(r_deg=r_deg, dist_mm=dist_mm)
