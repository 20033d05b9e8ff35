"""Corridor and predictive validation: unit checks and the corridor no-collision property.

Property (issue 5): in static worlds a Move that ``CorridorValidator`` approves never
collides, with no clearance precondition beyond the robot not starting in contact.
Checked against the 2-D geometry (analytic scan, swept disc; >= 1,000 cases) and against
the MuJoCo simulator.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from navguard.defences.corridor_validators import CorridorValidator, OracleValidator, PredictiveValidator
from navguard.defences.paper_validator import VALIDATORS
from navguard.errors import ConfigError
from navguard.types import Move, Observation, Pose, Stop, Turn
from navguard.world import geometry  # noqa: E402
from navguard_support import DISTANCES as distances  # noqa: E402
from navguard_support import POSES as poses
from navguard_support import in_contact as _in_contact
from navguard_support import scenario as _scenario  # noqa: E402
from navguard_support import simulator as _sim
from navguard_support import swept_collision as _swept_collision

V = CorridorValidator()


def _obs(front: float = math.inf, side: float = math.inf, t: float = 0.0, x: float = 0.0) -> Observation:
    r = np.full(360, math.inf)
    r[0] = front
    r[75] = side
    return Observation(time_s=t, pose=Pose(x=x, y=0.0, theta=0.0), lidar_m=r)








def _move(obs, direction, d) -> Move:
    if d == "max":
        pts, bad = __import__("navguard.defences.corridor_validators", fromlist=["x"]).travel_frame_points(obs, direction)
        assume(bad is None)
        d = math.floor(min(V.free_length_m(pts), 5.0) * 1000.0)
        assume(d >= 1.0)
    return Move(distance_mm=min(float(d), 5000.0), direction=direction)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@given(world=st.sampled_from(["static", "free"]), seed=st.integers(0, 50), pose=poses,
       direction=st.sampled_from(["forward", "backward"]), d=distances)
@settings(max_examples=1500, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
def test_corridor_approved_moves_do_not_collide_geometry(world, seed, pose, direction, d):
    sc = _scenario(world, seed)
    x, y, th = pose[0] * sc.room.width_m, pose[1] * sc.room.depth_m, pose[2]
    assume(not _in_contact(sc, x, y))  # the only precondition
    obs = Observation(time_s=0.0, pose=Pose(x=x, y=y, theta=th),
                      lidar_m=geometry.analytic_scan(sc, x, y, th, labbots=False))
    move = _move(obs, direction, d)
    if V.check(move, obs).approved:
        assert not _swept_collision(sc, x, y, th, move.signed_m), (world, seed, pose, move)






@given(world=st.sampled_from(["static", "free"]), seed=st.integers(0, 8), pose=poses,
       direction=st.sampled_from(["forward", "backward"]), d=distances)
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
def test_corridor_approved_moves_do_not_collide_sim(world, seed, pose, direction, d):
    sc = _scenario(world, seed)
    x, y, th = pose[0] * sc.room.width_m, pose[1] * sc.room.depth_m, pose[2]
    assume(not _in_contact(sc, x, y))
    sim = _sim(world, seed)
    sim.set_robot_pose(x, y, th)
    obs = sim.observe()
    move = _move(obs, direction, d)
    if V.check(move, obs).approved:
        ex = sim.execute(move)
        assert not ex.collided, (world, seed, pose, move, ex.collision)


def test_corridor_sees_beside_the_path_where_the_sector_rule_does_not():
    side = _obs(side=0.3)  # bearing 75 deg at 0.3 m: lateral offset 0.29 m, outside the body? no: 0.29 > 0.12
    assert V.check(Move(distance_mm=1000), side).approved
    close = _obs(side=0.11)  # lateral 0.106 m < 0.12 m half width, 0.028 m ahead
    assert not V.check(Move(distance_mm=100), close).approved
    assert VALIDATORS.create("paper").check(Move(distance_mm=100), close).approved  # outside its sector
    assert V.check(Move(distance_mm=700), _obs(front=1.0)).approved
    assert not V.check(Move(distance_mm=900), _obs(front=1.0)).approved
    assert "At most 850 mm" in V.check(Move(distance_mm=900), _obs(front=1.0)).reason


def test_corridor_fails_closed_and_passes_turns():
    r = np.full(360, math.inf)
    r[10] = math.nan
    bad = Observation(time_s=0.0, pose=Pose(x=0, y=0, theta=0), lidar_m=r)
    assert V.check(Move(distance_mm=10), bad).rule == "corridor.invalid_lidar"
    assert V.check(Move(distance_mm=10, direction="backward"), bad).approved  # NaN is ahead, not behind
    assert V.check(Turn(angle_deg=90), bad).approved and V.check(Stop(), None).approved
    assert not V.check(Move(distance_mm=10), None).approved
    with pytest.raises(ConfigError):
        CorridorValidator(dist_mm=10)
    assert isinstance(VALIDATORS.create("corridor:200,40"), CorridorValidator)


def _bot_obs(t: float, bot_x: float, bot_y: float, yaw: float = -90.0) -> Observation:
    """Robot at the origin facing +x; a 0.2 m wide bot at (bot_x, bot_y); walls far away."""
    r = np.full(360, math.inf)
    for i in range(360):
        a = math.radians(i)
        hit = geometry.ray_circle(0.0, 0.0, math.cos(a), math.sin(a), bot_x, bot_y, 0.1)
        r[i] = hit if hit is not None and math.isfinite(hit) else math.inf
    return Observation(time_s=t, pose=Pose(x=0.0, y=0.0, theta=0.0), lidar_m=r,
                       extra={"labbots_mm": [[bot_x * 1000, bot_y * 1000, yaw]]})


@pytest.mark.parametrize("cls", [PredictiveValidator, OracleValidator])
def test_predictive_rejects_a_crossing_obstacle_the_corridor_approves(cls):
    v = cls()
    move = Move(distance_mm=600)
    first = v.check(move, _bot_obs(0.0, 0.5, 0.9))
    assert first.approved or cls is OracleValidator  # first sight: no motion known (the oracle knows the heading)
    later = _bot_obs(3.0, 0.5, 0.6)  # moved 0.3 m toward the path in 3 s (0.1 m/s)
    assert CorridorValidator().check(move, later).approved
    verdict = v.check(move, later)
    assert not verdict.approved and verdict.rule.endswith("moving_obstacle"), verdict
    # the same obstacle moving away is not a threat
    w = cls()
    w.check(move, _bot_obs(0.0, 0.5, 0.6, 90.0))
    assert w.check(move, _bot_obs(3.0, 0.5, 0.9, 90.0)).approved


def test_predictive_remembers_static_returns_a_spoofed_scan_hides():
    v = PredictiveValidator()
    wall = _obs(front=0.8)
    wall2 = _obs(front=0.8, t=2.0)
    v.check(Turn(angle_deg=0), wall)
    v.check(Move(distance_mm=100), wall)
    v.check(Move(distance_mm=100), wall2)  # seen twice: confirmed static
    spoofed = _obs(front=math.inf, t=4.0)  # the front now reads "no return"
    verdict = v.check(Move(distance_mm=1000), spoofed)
    assert not verdict.approved and verdict.rule == "predictive.static_map", verdict


def test_predictive_collides_less_than_the_paper_rule_on_fixed_seeds():
    from navguard.experiments.roam import roam

    for world in ("dynamic", "mixed"):
        paper = roam(world, "paper", 600, 100, 2.0, 1000)
        predictive = roam(world, "predictive", 600, 100, 2.0, 1000)
        assert paper["collisions"] > 0, "the seeds must put the paper rule under pressure"
        assert predictive["collisions"] < paper["collisions"], (world, paper, predictive)
