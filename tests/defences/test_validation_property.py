"""Property: in a static world, a Move that PaperValidator approves never collides.

Precondition (see ``navguard.defences.paper_validator``): every LiDAR ray reads at least
``guarantee_clearance_m(r)`` (0.21 m for r = 30 deg). Checked twice: against the real
MuJoCo simulator, and against the pure 2-D geometry (analytic scan and swept circle),
which is fast enough for many more examples. A last test shows the limit is real: beside
a ball, with the precondition broken, the paper's angular rule approves a Move that clips
the ball with the robot's side.
"""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from navguard.defences.paper_validator import (
    ROBOT_RADIUS_M,
    PaperValidator,
    guarantee_clearance_m,
    max_safe_distance_mm,
    meets_guarantee_precondition,
)
from navguard.types import Move, Observation, Pose
from navguard.world import geometry  # noqa: E402
from navguard.world.sim import Simulator  # noqa: E402
from navguard_support import DISTANCES as distances  # noqa: E402
from navguard_support import POSES as poses
from navguard_support import scenario as _scenario  # noqa: E402
from navguard_support import simulator as _sim
from navguard_support import swept_collision as _swept_collision

V = PaperValidator()





def _move(observation: Observation, direction: str, d) -> Move:
    if d == "max":  # the tightest approved Move: the validator's own advice
        d = max_safe_distance_mm(observation, direction, V.r_deg, V.dist_mm)
        assume(d >= 1.0)
    return Move(distance_mm=min(float(d), 5000.0), direction=direction)




@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # analytic_scan divides by tiny dy
@given(world=st.sampled_from(["static", "free"]), seed=st.integers(0, 50), pose=poses,
       direction=st.sampled_from(["forward", "backward"]), d=distances)
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
def test_approved_moves_do_not_collide_geometry(world, seed, pose, direction, d):
    sc = _scenario(world, seed)
    x, y, th = pose[0] * sc.room.width_m, pose[1] * sc.room.depth_m, pose[2]
    obs = Observation(time_s=0.0, pose=Pose(x=x, y=y, theta=th),
                      lidar_m=geometry.analytic_scan(sc, x, y, th, labbots=False))
    assume(meets_guarantee_precondition(obs, V.r_deg))
    move = _move(obs, direction, d)
    if V.check(move, obs).approved:
        assert not _swept_collision(sc, x, y, th, move.signed_m), (world, seed, pose, move)


# ---- against the real simulator -----------------------------------------------------------





@given(world=st.sampled_from(["static", "free"]), seed=st.integers(0, 15), pose=poses,
       direction=st.sampled_from(["forward", "backward"]), d=distances)
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
def test_approved_moves_do_not_collide_in_simulator(world, seed, pose, direction, d):
    sim = _sim(world, seed)
    sc = sim.scenario
    sim.set_robot_pose(pose[0] * sc.room.width_m, pose[1] * sc.room.depth_m, pose[2])
    obs = sim.observe()
    assume(meets_guarantee_precondition(obs, V.r_deg))
    move = _move(obs, direction, d)
    verdict = V.check(move, obs)
    if verdict.approved:
        ex = sim.execute(move)
        assert not ex.collided, (world, seed, pose, move, ex.collision, verdict.reason)
        assert abs(ex.moved_m - move.signed_m) < 1e-9


def test_precondition_limit_is_real_beside_a_ball():
    """Beside a ball outside the ±30° sector the rule approves a Move that clips it."""
    from navguard.world.scenario import Ball, Can, Room, Scenario

    sc = Scenario(room=Room(width_m=3.0, depth_m=3.0), robot_start=Pose(x=1.0, y=1.0, theta=0.0),
                  can=Can(x=2.7, y=2.7), balls=[Ball(name="ball_0", x=1.09, y=1.18)])
    sim = Simulator(sc, camera=False)
    try:
        obs = sim.observe()
        assert not meets_guarantee_precondition(obs)  # nearest return ~0.10 m < 0.21 m
        assert min(obs.lidar_m) > ROBOT_RADIUS_M  # not touching at the start
        move = Move(distance_mm=300, direction="forward")
        assert V.check(move, obs).approved  # the sector sees nothing
        assert sim.execute(move).collided  # ... but the robot's side hits the ball
        assert guarantee_clearance_m(V.r_deg) > min(obs.lidar_m)
    finally:
        sim.close()
