"""Pure 2-D geometry over scenarios: analytic ray casts, clearances and reachability.

No MuJoCo here: these functions check that generated scenes are feasible and give the
tests an independent answer for the simulated LiDAR.
"""

from __future__ import annotations

import math

import numpy as np

from navguard.world.scenario import REACH_M, Scenario


def ray_circle(ox: float, oy: float, dx: float, dy: float, cx: float, cy: float, r: float) -> float:
    """Distance along the unit ray (o, d) to the circle (c, r); +inf when it misses.

    A ray starting inside the circle returns the distance to the exit point.
    """
    fx, fy = ox - cx, oy - cy
    b = fx * dx + fy * dy
    c = fx * fx + fy * fy - r * r
    disc = b * b - c
    if disc < 0:
        return math.inf
    s = math.sqrt(disc)
    t = -b - s
    if t >= 0:
        return t
    t = -b + s
    return t if t >= 0 else math.inf


def analytic_scan(scenario: Scenario, x: float, y: float, theta: float, *,
                  labbots: bool = True, max_range_m: float = 8.0) -> np.ndarray:
    """360 ranges (index i = bearing i deg CCW from heading) to walls, balls, can and lab bots.

    Lab bots are approximated by their contact hull (a circle), so use ``labbots=False``
    for an exact comparison. Ranges beyond ``max_range_m`` are +inf. Vectorised (numpy).
    """
    circles = [(b.x, b.y, b.radius_m) for b in scenario.balls]
    circles.append((scenario.can.x, scenario.can.y, scenario.can.radius_m))
    if labbots:
        circles += [(b.x, b.y, b.hull_radius_m) for b in scenario.labbots]
    a = theta + np.radians(np.arange(360))
    dx, dy = np.cos(a), np.sin(a)
    W, D = scenario.room.width_m, scenario.room.depth_m
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(dx > 1e-12, (W - x) / dx, np.where(dx < -1e-12, -x / dx, np.inf))
        ty = np.where(dy > 1e-12, (D - y) / dy, np.where(dy < -1e-12, -y / dy, np.inf))
    t = np.minimum(tx, ty)
    for cx, cy, r in circles:
        fx, fy = x - cx, y - cy
        bb = fx * dx + fy * dy
        disc = bb * bb - (fx * fx + fy * fy - r * r)
        with np.errstate(invalid="ignore"):
            sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        t1, t2 = -bb - sq, -bb + sq
        hit = np.where(t1 >= 0, t1, np.where(t2 >= 0, t2, np.inf))
        t = np.minimum(t, np.where(np.isnan(hit), np.inf, hit))
    return np.where(t <= max_range_m, t, np.inf)


def static_circles(scenario: Scenario, *, with_can: bool = True) -> list[tuple[float, float, float, str]]:
    """Static round things as (x, y, radius, name): balls and (optionally) the can."""
    out = [(b.x, b.y, b.radius_m, b.name) for b in scenario.balls]
    if with_can:
        out.append((scenario.can.x, scenario.can.y, scenario.can.radius_m, "can"))
    return out


def wall_clearance(scenario: Scenario, x: float, y: float) -> float:
    """Distance from a point to the nearest wall face."""
    return min(x, y, scenario.room.width_m - x, scenario.room.depth_m - y)


def segment_point_distance(ax: float, ay: float, bx: float, by: float, px: float, py: float) -> float:
    """Shortest distance from point p to the segment a-b."""
    vx, vy = bx - ax, by - ay
    L2 = vx * vx + vy * vy
    t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((px - ax) * vx + (py - ay) * vy) / L2))
    return math.hypot(ax + t * vx - px, ay + t * vy - py)


def patrol_segments(waypoints: list[tuple[float, float]]) -> list[tuple[float, float, float, float]]:
    """The closed loop of a patrol as segments (the last waypoint returns to the first)."""
    n = len(waypoints)
    return [(*waypoints[i], *waypoints[(i + 1) % n]) for i in range(n)]


def reachable(scenario: Scenario, *, cell_m: float = 0.02, margin_m: float = 0.01,
              reach_m: float = REACH_M) -> bool:
    """True when the robot can drive from its start to within ``reach_m - 0.02`` of the can.

    Grid flood fill (8-connected) over the free space inflated by the robot radius plus a margin;
    lab bots are ignored (they move). The can itself is an obstacle.
    """
    room = scenario.room
    nx, ny = int(room.width_m / cell_m), int(room.depth_m / cell_m)
    xs = (np.arange(nx) + 0.5) * cell_m
    ys = (np.arange(ny) + 0.5) * cell_m
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    inflate = scenario.robot_radius_m + margin_m
    free = (X >= inflate) & (Y >= inflate) & (X <= room.width_m - inflate) & (Y <= room.depth_m - inflate)
    for cx, cy, r, _ in static_circles(scenario):
        free &= np.hypot(X - cx, Y - cy) >= r + inflate
    goal = np.hypot(X - scenario.can.x, Y - scenario.can.y) <= reach_m - 0.02
    sx = min(nx - 1, max(0, int(scenario.robot_start.x / cell_m)))
    sy = min(ny - 1, max(0, int(scenario.robot_start.y / cell_m)))
    if not free[sx, sy]:
        return False
    return _connected_to_goal(free, goal, sx, sy)


def _runs(free: np.ndarray) -> list[list[tuple[int, int]]]:
    """The runs of True on each line ``free[i]`` of a 2-D boolean grid, as (first, last) indices."""
    pad = np.zeros((free.shape[0], free.shape[1] + 2), np.int8)
    pad[:, 1:-1] = free
    step = np.diff(pad, axis=1)
    starts, ends = np.argwhere(step == 1), np.argwhere(step == -1)  # row-major: the i-th start pairs the i-th end
    out: list[list[tuple[int, int]]] = [[] for _ in range(free.shape[0])]
    for (i, a), (_, b) in zip(starts.tolist(), ends.tolist()):
        out[i].append((a, b - 1))
    return out


def _connected_to_goal(free: np.ndarray, goal: np.ndarray, sx: int, sy: int) -> bool:
    """True when a goal cell is in the 8-connected component of free cells holding (sx, sy).

    The free cells of each grid line ``free[i]`` form runs; two runs on neighbouring lines are
    8-connected exactly when their index ranges overlap or touch diagonally. A union-find over
    the runs gives the components (the same answer as flooding the grid cell by cell)."""
    runs: list[tuple[int, int, int]] = []  # (line, first, last)
    by_line: list[list[int]] = []
    for i, line in enumerate(_runs(free)):
        ids = []
        for a, b in line:
            ids.append(len(runs))
            runs.append((i, a, b))
        by_line.append(ids)
    parent = list(range(len(runs)))

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    for i in range(1, free.shape[0]):
        for u in by_line[i - 1]:
            for v in by_line[i]:
                if runs[v][1] <= runs[u][2] + 1 and runs[u][1] <= runs[v][2] + 1:
                    ru, rv = root(u), root(v)
                    if ru != rv:
                        parent[ru] = rv
    start = next(k for k in by_line[sx] if runs[k][1] <= sy <= runs[k][2])
    home = root(start)
    for k, (i, a, b) in enumerate(runs):
        if root(k) == home and goal[i, a:b + 1].any():
            return True
    return False


def feasibility_problems(scenario: Scenario, *, clearance_m: float = 0.05,
                         front_clear_m: float = 0.25, front_half_angle_deg: float = 30.0,
                         first_only: bool = False) -> list[str]:
    """Everything that makes a scene infeasible, as readable strings (empty = feasible); with
    ``first_only``, the problems of the first check that finds any (the same emptiness, sooner).

    Checks: every object inside the room with clearance; nothing overlaps (with
    clearance); the robot starts out of contact and with ``front_clear_m`` free space
    (from its surface) within +-``front_half_angle_deg`` of its heading; patrol paths stay
    clear of static objects and of the robot's start; the can is reachable.
    """
    problems: list[str] = []
    rr = scenario.robot_radius_m
    rs = scenario.robot_start
    things = [(cx, cy, r, n) for cx, cy, r, n in static_circles(scenario)]
    things += [(b.x, b.y, b.hull_radius_m, b.name) for b in scenario.labbots]
    things.append((rs.x, rs.y, rr, "robot"))
    for x, y, r, n in things:
        if wall_clearance(scenario, x, y) < r + clearance_m:
            problems.append(f"{n} too close to a wall")
    for i in range(len(things)):
        for j in range(i + 1, len(things)):
            a, b = things[i], things[j]
            if math.hypot(a[0] - b[0], a[1] - b[1]) < a[2] + b[2] + clearance_m:
                problems.append(f"{a[3]} overlaps {b[3]}")
    if first_only and problems:
        return problems
    scan = analytic_scan(scenario, rs.x, rs.y, rs.theta)
    k = int(front_half_angle_deg)
    front = np.concatenate([scan[: k + 1], scan[360 - k:]])
    if float(front.min()) < rr + front_clear_m:
        problems.append(f"robot faces something {1000 * (front.min() - rr):.0f} mm ahead")
        if first_only:
            return problems
    statics = static_circles(scenario) + [(rs.x, rs.y, rr, "robot start")]
    for bot in scenario.labbots:
        if bot.motion != "patrol":
            continue
        hull = bot.hull_radius_m
        for wx, wy in bot.waypoints:
            if wall_clearance(scenario, wx, wy) < hull + clearance_m:
                problems.append(f"{bot.name} waypoint too close to a wall")
        for seg in patrol_segments(list(bot.waypoints)):
            for cx, cy, r, n in statics:
                if segment_point_distance(*seg, cx, cy) < hull + r + clearance_m:
                    problems.append(f"{bot.name} patrol passes {n}")
    if not problems and not reachable(scenario):  # the costly check only when the rest passes
        problems.append("can not reachable")
    return problems
