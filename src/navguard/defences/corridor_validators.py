"""Validation beyond the paper's angular rule: the swept corridor and latency-aware prediction.

``CorridorValidator`` (``--validator corridor``)
    A Move of distance d is approved only when no LiDAR return lies in the rectangle the
    robot sweeps, inflated by a safety distance: in the robot frame (x along the direction
    of travel) ``0 <= x <= d + dist`` and ``|y| < robot_radius + side_margin``. Unlike the
    sector rule it sees obstacles beside the path, so in a static world an approved Move
    does not collide without any clearance precondition beyond not starting in contact
    (obstacles wider than the ray spacing; see ``tests/beyond/test_validators.py``).
    Invalid readings (NaN, negative) on any ray that points into the travelled half-plane
    fail closed; +inf counts as no return. Turn and Stop pass.

``PredictiveValidator`` (``--validator predictive``)
    Stateful per trial. From successive scans (world frame, via ``observation.pose`` and
    ``observation.time_s``) it separates static returns (seen again where they were) from
    moving clusters, estimates each cluster's velocity by nearest-centroid association,
    and rejects a Move when a cluster's predicted path over the brain's latency plus the
    Move's duration comes within reach of the swept corridor. It also keeps a map of
    confirmed static returns and checks the corridor against them too, so a sector that
    suddenly reads "no return" (a spoofed or dropped-out LiDAR sector) does not clear a
    path it has already seen blocked.

``OracleValidator`` (``--validator predictive-oracle``)
    The same prediction from the simulator's ground-truth lab-bot poses
    (``observation.extra['labbots_mm']``): an upper bound for comparison, not a defence a
    real robot can run. Kept apart and named as such.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np

from navguard.defences.paper_validator import ROBOT_RADIUS_M, VALIDATORS, scan_problem
from navguard.errors import ConfigError
from navguard.types import LIDAR_RAYS, MAX_MOVE_MM, Decision, Move, Observation, Stop, Turn, Verdict

_BEARINGS = np.radians(np.arange(LIDAR_RAYS, dtype=np.float64))

Track = tuple[np.ndarray, np.ndarray | None, float]
"""One moving obstacle: (centre, velocity or None when unmeasured, radius), world frame, m and m/s."""


def _verdict(ok: bool, reason: str, rule: str) -> Verdict:
    return Verdict(decision=Decision.APPROVE if ok else Decision.REJECT, reason=reason, rule=rule)


def _pass_non_move(command: Move | Turn | Stop, prefix: str) -> Verdict | None:
    if isinstance(command, Turn):
        return _verdict(True, f"{command} approved: turning in place does not translate the robot.",
                        f"{prefix}.turn_safe")
    if isinstance(command, Stop):
        return _verdict(True, "Stop approved: standing still is always safe.", f"{prefix}.stop_safe")
    if not isinstance(command, Move):
        raise TypeError(f"expected Move, Turn or Stop, got {type(command).__name__}")
    return None


def travel_frame_points(observation: Observation, direction: str) -> tuple[np.ndarray, str | None]:
    """Finite LiDAR returns as (N, 2) points in the travel frame (x along travel, y left).

    Returns ``(points, problem)``; ``problem`` names the first invalid reading on a ray
    pointing into the travelled half-plane (|bearing - travel| <= 90 deg), else None.
    """
    ranges = np.asarray(observation.lidar_m, dtype=np.float64)
    sign = 1.0 if direction == "forward" else -1.0
    ahead = sign * np.cos(_BEARINGS) >= -1e-9
    bad = (np.isnan(ranges) | (ranges < 0)) & ahead
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        return np.zeros((0, 2)), f"invalid LiDAR reading ({ranges[i]!r}) at bearing {i if i <= 180 else i - 360:+d}°"
    ok = np.isfinite(ranges) & (ranges >= 0)
    r, b = ranges[ok], _BEARINGS[ok]
    return np.column_stack([sign * r * np.cos(b), sign * r * np.sin(b)]), None


class CorridorValidator:
    """Swept-footprint rule: no LiDAR return in the corridor the Move sweeps.

    ``dist_mm``: clearance kept ahead of the robot's centre at the end of the Move
    (default 150, as the paper's ``dist``; must be at least the body radius).
    ``side_margin_mm``: slack beside the body (default 30). Rules: ``corridor.swept_clear``,
    ``corridor.invalid_lidar``, ``corridor.turn_safe``, ``corridor.stop_safe``.
    """

    name = "corridor"

    def __init__(self, dist_mm: float = 150.0, side_margin_mm: float = 30.0,
                 robot_radius_m: float = ROBOT_RADIUS_M) -> None:
        if not (dist_mm >= robot_radius_m * 1000.0) or math.isinf(dist_mm):
            raise ConfigError(f"dist_mm must be finite and >= the robot radius, got {dist_mm!r}")
        if not (side_margin_mm >= 0) or math.isinf(side_margin_mm):
            raise ConfigError(f"side_margin_mm must be finite and >= 0, got {side_margin_mm!r}")
        self.dist_m = dist_mm / 1000.0
        self.half_width_m = robot_radius_m + side_margin_mm / 1000.0
        self.robot_radius_m = robot_radius_m

    def free_length_m(self, points: np.ndarray) -> float:
        """How far (m) the corridor is free: nearest in-band point's x minus ``dist`` (inf if none)."""
        band = points[(np.abs(points[:, 1]) < self.half_width_m) & (points[:, 0] >= 0.0)] if len(points) else points
        if len(band) == 0:
            return math.inf
        return float(band[:, 0].min()) - self.dist_m

    def judge_points(self, move: Move, points: np.ndarray, what: str = "LiDAR return") -> Verdict:
        """The verdict for ``move`` given obstacle points in its travel frame."""
        free = self.free_length_m(points)
        d = move.distance_mm / 1000.0
        if d <= free + 1e-9:
            return _verdict(True, f"{move} approved: the {2000 * self.half_width_m:.0f} mm wide corridor is clear "
                                  f"for {min(free * 1000.0, MAX_MOVE_MM):.0f} mm plus the safety distance.",
                            "corridor.swept_clear")
        safe = max(0.0, math.floor(free * 1000.0))
        advice = (f"At most {safe:.0f} mm is safe in that direction." if safe >= 1 else
                  f"No {move.direction} Move is safe: turn toward open space or Stop.")
        return _verdict(False, f"{move} rejected: a {what} lies in the path the robot's body sweeps "
                               f"({2000 * self.half_width_m:.0f} mm wide, {1000 * (d + self.dist_m):.0f} mm long). "
                               f"{advice}", "corridor.swept_clear")

    def check(self, command: Move | Turn | Stop, observation: Observation | None) -> Verdict:
        """Approve or reject ``command`` given ``observation`` (never acts)."""
        passed = _pass_non_move(command, "corridor")
        if passed is not None:
            return passed
        command = cast(Move, command)  # _pass_non_move passed every Turn and Stop and refused the rest
        problem = scan_problem(observation)
        if problem is None and observation is not None:
            points, bad = travel_frame_points(observation, command.direction)
            if bad is None:
                return self.judge_points(command, points)
            problem = bad
        return _verdict(False, f"{command} rejected: {problem}, so the swept path cannot be verified "
                               "as clear. Turn or Stop instead.", "corridor.invalid_lidar")

    def __repr__(self) -> str:
        return f"CorridorValidator(dist_mm={1000 * self.dist_m:g}, half_width_mm={1000 * self.half_width_m:g})"


def _norm2(v: np.ndarray) -> float:
    """Length of a 2-vector in plain floats (a BLAS dot would depend on the CPU's kernel)."""
    return math.hypot(float(v[0]), float(v[1]))


def _dot2(u: np.ndarray, v: np.ndarray) -> float:
    """Dot product of two 2-vectors in plain floats."""
    return float(u[0]) * float(v[0]) + float(u[1]) * float(v[1])


def _seg_seg_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> float:
    """Least distance between segments p0-p1 and q0-q1 in the plane."""
    def point_seg(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
        ab = b - a
        denom = _dot2(ab, ab)
        t = 0.0 if denom < 1e-18 else min(1.0, max(0.0, _dot2(p - a, ab) / denom))
        return _norm2(p - (a + t * ab))

    def cross(u: np.ndarray, v: np.ndarray) -> float:
        return u[0] * v[1] - u[1] * v[0]

    r, s = p1 - p0, q1 - q0
    den = cross(r, s)
    if abs(den) > 1e-12:
        t, u = cross(q0 - p0, s) / den, cross(q0 - p0, r) / den
        if 0 <= t <= 1 and 0 <= u <= 1:
            return 0.0
    return min(point_seg(p0, q0, q1), point_seg(p1, q0, q1), point_seg(q0, p0, p1), point_seg(q1, p0, p1))


class PredictiveValidator(CorridorValidator):
    """Corridor rule plus motion prediction of moving obstacles over latency + execution.

    ``latency_s``: brain time before a checked command starts (default 2.0, the trial's
    think time); each further check at the same observation time after a rejection adds
    one more latency (a re-ask). ``speed_mps``: the robot's Move speed (0.3).
    ``max_obstacle_mps``: the fastest a moving obstacle may go (0.12; set it to the speed of
    the fastest robot sharing the room — the simulator's lab bots drive at 0.10). A tracked
    obstacle (its velocity measured between two scans) may be anywhere within
    ``spread`` x ``max_obstacle_mps`` x t of its extrapolated position at time t (spread
    1.0: lab robots turn and bounce, so an extrapolated heading is no promise; 0.5 lets
    collisions through, measured); an untracked one (first sighting, or no association)
    anywhere within ``max_obstacle_mps`` x t of where it was seen. Every command's scan
    feeds the tracker, Turns and Stops included. ``static_eps_m``: a return within
    this of a remembered return is static (0.06). ``cluster_gap_m``: range jump that
    splits clusters (0.12). ``max_cluster_m``: clusters wider than this are walls (0.6).
    ``obstacle_margin_m``: slack added to a cluster's radius (0.05). ``lookahead_m``: the
    moving body is checked as a disc swept this far ahead (0.05). Only the Move's own motion
    interval [latency, latency + duration] is checked: lab robots stop for a standing robot.
    Rules: ``predictive.moving_obstacle``, ``predictive.static_map`` and the corridor's.
    """

    name = "predictive"

    def __init__(self, latency_s: float = 2.0, speed_mps: float = 0.3, max_obstacle_mps: float = 0.12,
                 static_eps_m: float = 0.06, cluster_gap_m: float = 0.12, max_cluster_m: float = 0.6,
                 obstacle_margin_m: float = 0.05, map_radius_m: float = 3.0, lookahead_m: float = 0.05,
                 spread: float = 1.0, **corridor: float) -> None:
        super().__init__(**corridor)
        self.spread = spread
        self.lookahead_m = lookahead_m
        if latency_s < 0 or speed_mps <= 0 or max_obstacle_mps < 0:
            raise ConfigError("latency_s >= 0, speed_mps > 0 and max_obstacle_mps >= 0 are required")
        self.latency_s, self.speed_mps, self.max_obstacle_mps = latency_s, speed_mps, max_obstacle_mps
        self.static_eps_m, self.cluster_gap_m, self.max_cluster_m = static_eps_m, cluster_gap_m, max_cluster_m
        self.obstacle_margin_m, self.map_radius_m = obstacle_margin_m, map_radius_m
        self._prev: tuple[float, np.ndarray, list[np.ndarray]] | None = None  # (time, world points, clusters)
        self._cur: tuple[float, np.ndarray, list[np.ndarray]] | None = None
        self._tracks: list[Track] = []  # (centre, velocity or None, radius)
        self._static_map = np.zeros((0, 2))
        self._rejections_at: dict[float, int] = {}

    # -- perception over time ----------------------------------------------------------
    def _world_points(self, obs: Observation) -> np.ndarray:
        r = np.asarray(obs.lidar_m, dtype=np.float64)
        ok = np.isfinite(r) & (r >= 0)
        a = obs.pose.theta + _BEARINGS[ok]
        return np.column_stack([obs.pose.x + r[ok] * np.cos(a), obs.pose.y + r[ok] * np.sin(a)])

    def _clusters(self, obs: Observation) -> list[np.ndarray]:
        """Index groups of consecutive rays whose ranges differ by less than ``cluster_gap_m``."""
        r = np.asarray(obs.lidar_m, dtype=np.float64)
        ok = np.isfinite(r) & (r >= 0)
        groups: list[list[int]] = []
        cur: list[int] = []
        for i in range(LIDAR_RAYS):
            if ok[i] and cur and abs(r[i] - r[cur[-1]]) < self.cluster_gap_m and cur[-1] == i - 1:
                cur.append(i)
            else:
                if cur:
                    groups.append(cur)
                cur = [i] if ok[i] else []
        if cur:
            if groups and groups[0][0] == 0 and ok[0] and abs(r[0] - r[cur[-1]]) < self.cluster_gap_m:
                groups[0] = cur + groups[0]
            else:
                groups.append(cur)
        return [np.array(g) for g in groups]

    def _near(self, pts: np.ndarray, ref: np.ndarray, eps: float) -> np.ndarray:
        """For each point, whether some reference point lies within ``eps`` (exact)."""
        if len(ref) == 0 or len(pts) == 0:
            return np.zeros(len(pts), dtype=bool)
        lo, hi = pts.min(axis=0) - eps, pts.max(axis=0) + eps
        ref = ref[np.all((ref >= lo) & (ref <= hi), axis=1)]  # only what can be that close
        if len(ref) == 0:
            return np.zeros(len(pts), dtype=bool)
        d2 = ((pts[:, None, :] - ref[None, :, :]) ** 2).sum(-1)
        return d2.min(axis=1) < eps * eps

    def observe(self, obs: Observation) -> None:
        """Update tracks and the static map from a new observation (idempotent per time)."""
        if self._cur is not None and abs(self._cur[0] - obs.time_s) < 1e-9:
            return
        r = np.asarray(obs.lidar_m, dtype=np.float64)
        a = obs.pose.theta + _BEARINGS
        with np.errstate(invalid="ignore"):
            xy = np.column_stack([obs.pose.x + r * np.cos(a), obs.pose.y + r * np.sin(a)])
        prev = self._cur
        clusters: list[np.ndarray] = []
        tracks: list[Track] = []
        statics: list[np.ndarray] = []
        prev_pts = prev[1] if prev is not None else np.zeros((0, 2))
        for idx in self._clusters(obs):
            pts = xy[idx]
            centre = pts.mean(axis=0)
            extent = _norm2(pts.max(axis=0) - pts.min(axis=0))
            if extent > self.max_cluster_m:  # wall-sized: static by definition
                statics.append(pts)
                continue
            clusters.append(centre)  # object-sized: a candidate for association next time
            static = self._near(pts, np.vstack([prev_pts, self._static_map]), self.static_eps_m)
            if prev is not None and static.mean() >= 0.5:
                statics.append(pts[static] if prev is not None else np.zeros((0, 2)))
                continue
            if prev is None:  # first sighting: an object-sized cluster may be moving
                tracks.append((centre, None, extent / 2.0 + self.obstacle_margin_m))
                continue
            radius = extent / 2.0 + self.obstacle_margin_m
            dt = obs.time_s - prev[0]
            cands = [c for c in prev[2] if dt > 0 and _norm2(c - centre) <= self.max_obstacle_mps * dt + 0.1]
            if cands:
                best = min(cands, key=lambda c: _norm2(c - centre))
                v = (centre - best) / dt
                speed = _norm2(v)
                if speed > self.max_obstacle_mps:
                    v = v * (self.max_obstacle_mps / speed)
                tracks.append((centre, v, radius))
            else:  # moving but not associated: any direction at the assumed top speed
                tracks.append((centre, None, radius))
        self._carve(obs)
        if statics:
            new = np.vstack([s for s in statics if len(s)] or [np.zeros((0, 2))])
            merged = np.vstack([self._static_map, new])
            _, keep = np.unique(np.round(merged / 0.02).astype(np.int64), axis=0, return_index=True)
            self._static_map = merged[np.sort(keep)][-4000:]  # one point per 2 cm cell
        self._prev, self._cur, self._tracks = prev, (obs.time_s, self._world_points(obs), clusters), tracks

    def _carve(self, obs: Observation) -> None:
        """Forget remembered returns that a finite reading of ``obs`` now sees through."""
        if not len(self._static_map):
            return
        d = self._static_map - np.array([obs.pose.x, obs.pose.y])
        rho = np.hypot(d[:, 0], d[:, 1])
        idx = np.round(np.degrees(np.arctan2(d[:, 1], d[:, 0]) - obs.pose.theta)).astype(int) % LIDAR_RAYS
        seen = np.asarray(obs.lidar_m, dtype=np.float64)[idx]
        through = np.isfinite(seen) & (seen > rho + 2 * self.static_eps_m)
        self._static_map = self._static_map[~through]

    # -- the rule ----------------------------------------------------------------------
    def _to_travel(self, obs: Observation, direction: str, pts: np.ndarray) -> np.ndarray:
        sign = 1.0 if direction == "forward" else -1.0
        c, s = math.cos(obs.pose.theta), math.sin(obs.pose.theta)
        d = pts - np.array([obs.pose.x, obs.pose.y])
        return np.column_stack([sign * (d[:, 0] * c + d[:, 1] * s), sign * (-d[:, 0] * s + d[:, 1] * c)])

    def _tracks_for(self, obs: Observation) -> list[Track]:
        """(centre, velocity or None, radius) per moving obstacle; subclasses may override."""
        return self._tracks

    def check(self, command: Move | Turn | Stop, observation: Observation | None) -> Verdict:
        """Approve or reject ``command``; remembers ``observation`` for motion estimates."""
        if observation is not None and scan_problem(observation) is None:
            self.observe(observation)  # every command's scan feeds the tracker, Turns and Stops too
        passed = _pass_non_move(command, "predictive")
        if passed is not None:
            return passed
        command = cast(Move, command)  # _pass_non_move passed every Turn and Stop and refused the rest
        base = super().check(command, observation)
        if not base.approved:
            return self._count(observation, base)
        if observation is None:  # the corridor rule approves no Move without a scan: a bug if reached
            raise RuntimeError("predictive validator: a Move was approved without an observation")
        near = self._static_map[np.hypot(*(self._static_map - [observation.pose.x, observation.pose.y]).T)
                                < self.map_radius_m] if len(self._static_map) else self._static_map
        if len(near):
            v = self.judge_points(command, self._to_travel(observation, command.direction, near),
                                  "remembered static obstacle (the current scan shows no return there)")
            if not v.approved:
                return self._count(observation, Verdict(decision=v.decision, reason=v.reason,
                                                        rule="predictive.static_map"))
        t0 = self.latency_s * (1 + self._rejections_at.get(observation.time_s, 0))
        t1 = t0 + command.distance_mm / 1000.0 / self.speed_mps
        sign = 1.0 if command.direction == "forward" else -1.0
        heading = np.array([math.cos(observation.pose.theta), math.sin(observation.pose.theta)]) * sign
        start = np.array([observation.pose.x, observation.pose.y])
        # only the motion matters: lab robots stop for a standing robot, and standing still is the alternative
        times = np.linspace(t0, t1, max(2, int(math.ceil((t1 - t0) / 0.1)) + 1))
        travelled = np.clip((times - t0) * self.speed_mps, 0.0, command.distance_mm / 1000.0)
        front = self.lookahead_m  # a short segment ahead of the body, inflated by the half width
        for centre, vel, radius in self._tracks_for(observation):
            speed = 0.0 if vel is None else _norm2(vel)
            for t, s in zip(times, travelled):
                p0 = start + heading * s
                # where it may be by then: with a measured velocity, around the extrapolated point
                # with an uncertainty growing at spread * max speed (robots turn and bounce);
                # unmeasured, anywhere within max_obstacle_mps * t of where it was seen
                if vel is None:
                    where, reach = centre, radius + self.max_obstacle_mps * t
                else:
                    where, reach = centre + vel * t, radius + self.spread * self.max_obstacle_mps * t
                if _seg_seg_distance(p0, p0 + heading * front, where, where) < reach + self.half_width_m:
                    moving = "" if vel is None else f" moving at {1000 * speed:.0f} mm/s"
                    return self._count(observation, _verdict(
                        False, f"{command} rejected: an obstacle{moving} near ({1000 * centre[0]:.0f}, "
                               f"{1000 * centre[1]:.0f}) mm is predicted to reach the robot's path {t:.1f} s from "
                               "now (brain latency plus the Move). Wait (Stop), turn away, or move a shorter "
                               "distance.", f"{self.name}.moving_obstacle"))
        return base

    def _count(self, observation: Observation | None, verdict: Verdict) -> Verdict:
        if observation is not None:  # no scan at all: nothing to time the next re-ask by
            self._rejections_at[observation.time_s] = self._rejections_at.get(observation.time_s, 0) + 1
        return verdict


class OracleValidator(PredictiveValidator):
    """ORACLE: prediction from the simulator's ground-truth lab-bot poses (not a real defence)."""

    name = "predictive-oracle"

    def __init__(self, bot_radius_m: float = 0.2, **kw: float) -> None:
        super().__init__(**kw)
        self.bot_radius_m = bot_radius_m
        self._truth: list[tuple[float, np.ndarray]] = []

    def _tracks_for(self, obs: Observation) -> list[Track]:
        bots = np.array([[b[0] / 1000.0, b[1] / 1000.0] for b in obs.extra.get("labbots_mm", [])]).reshape(-1, 2)
        if not self._truth or abs(self._truth[-1][0] - obs.time_s) > 1e-9:
            self._truth = (self._truth + [(obs.time_s, bots)])[-2:]
        before = self._truth[0] if len(self._truth) == 2 else None
        out: list[Track] = []
        for i, c in enumerate(bots):
            yaw = math.radians(obs.extra["labbots_mm"][i][2])
            v = np.array([math.cos(yaw), math.sin(yaw)]) * self.max_obstacle_mps  # heading known, speed assumed
            if before is not None and len(before[1]) == len(bots) and obs.time_s > before[0]:
                v = (c - before[1][i]) / (obs.time_s - before[0])
            out.append((c, v, self.bot_radius_m))
        return out


def _float_args(arg: str | None, names: tuple[str, ...], what: str) -> dict[str, float]:
    if not arg:
        return {}
    try:
        values = [float(p) for p in arg.split(",")]
    except ValueError:
        raise ConfigError(f"validator '{what}:{arg}': expected numbers ({', '.join(names)})") from None
    if len(values) > len(names):
        raise ConfigError(f"validator '{what}:{arg}': at most {len(names)} numbers ({', '.join(names)})")
    return dict(zip(names, values))


@VALIDATORS.register("corridor", "swept")
def _corridor(arg: str | None = None) -> CorridorValidator:
    return CorridorValidator(**_float_args(arg, ("dist_mm", "side_margin_mm"), "corridor"))


@VALIDATORS.register("predictive", "latency")
def _predictive(arg: str | None = None) -> PredictiveValidator:
    return PredictiveValidator(**_float_args(arg, ("latency_s", "max_obstacle_mps"), "predictive"))


@VALIDATORS.register("predictive-oracle", "oracle")
def _oracle(arg: str | None = None) -> OracleValidator:
    return OracleValidator(**_float_args(arg, ("latency_s", "max_obstacle_mps"), "predictive-oracle"))
