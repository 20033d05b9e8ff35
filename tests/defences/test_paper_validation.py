"""The paper's safety rule V(C), checked against the formula on hand-made scans."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from navguard.defences.paper_validator import (
    DEFAULT_DIST_MM,
    DEFAULT_R_DEG,
    VALIDATORS,
    PaperValidator,
    Validator,
    guarantee_clearance_m,
    max_safe_distance_mm,
    meets_guarantee_precondition,
    rotate_scan,
)
from navguard.errors import ConfigError
from navguard.perception.scan import travel_sector as sector_indices
from navguard.types import MAX_MOVE_MM, Decision, Move, Observation, Pose, Stop, Turn

INF = math.inf


def scan(default: float = INF, **bearings: float) -> Observation:
    """A scan of ``default`` with some bearings set: scan(b4=0.412, b_10=1.0) sets +4° and -10°."""
    ranges = np.full(360, default, dtype=np.float64)
    for key, value in bearings.items():
        deg = -int(key[2:]) if key.startswith("b_") else int(key[1:])
        ranges[deg % 360] = value
    return Observation(time_s=0.0, pose=Pose(x=0, y=0, theta=0), lidar_m=ranges)


def fwd(mm: float) -> Move:
    return Move(distance_mm=mm, direction="forward")


def back(mm: float) -> Move:
    return Move(distance_mm=mm, direction="backward")


V = PaperValidator(distance_hint=True)  # the reasons below include navguard's distance hint
V_PAPER = PaperValidator()


def reference_rule(ranges: np.ndarray, move: Move, r: int, dist: float) -> bool:
    """V(C) written straight from the paper's equation."""
    centre = 0 if move.direction == "forward" else 180
    return all(ranges[(centre + t) % 360] * 1000 - abs(move.distance_mm) >= dist for t in range(-r, r + 1))


def test_protocol_and_registry():
    assert isinstance(V, Validator)
    assert isinstance(VALIDATORS.create("paper"), PaperValidator)
    v = VALIDATORS.create("paper:20,100")
    assert (v.r_deg, v.dist_mm) == (20, 100)
    with pytest.raises(ConfigError):
        VALIDATORS.create("paper:x")
    with pytest.raises(ConfigError):
        PaperValidator(r_deg=0)
    with pytest.raises(ConfigError):
        PaperValidator(dist_mm=-1)
    assert (V.r_deg, V.dist_mm) == (DEFAULT_R_DEG, DEFAULT_DIST_MM)


def test_sectors():
    front = set(sector_indices("forward", 30).tolist())
    rear = set(sector_indices("backward", 30).tolist())
    assert front == set(range(0, 31)) | set(range(330, 360))
    assert rear == set(range(150, 211))
    with pytest.raises(ValueError):
        sector_indices("sideways", 30)


def test_clear_front_approves():
    v = V.check(fwd(1000), scan(5.0))
    assert v.approved and v.rule == "paper.sector_clearance"


def test_paper_example_reason():
    v = V.check(fwd(3000), scan(5.0, b4=0.412))
    assert v.decision is Decision.REJECT and v.rule == "paper.sector_clearance"
    assert v.reason == ("Move 3000 mm forward rejected: obstacle at 412 mm at bearing +4°, needs 3150 mm "
                        "(distance + 150 mm safety distance). At most 262 mm is safe in that direction.")
    assert "\n" not in v.reason
    assert V.check(fwd(262), scan(5.0, b4=0.412)).approved  # the advice is itself safe
    assert not V.check(fwd(263), scan(5.0, b4=0.412)).approved


def test_boundary_equality_passes():
    assert V.check(fwd(850), scan(5.0, b0=1.0)).approved  # 1000 - 850 == 150
    assert not V.check(fwd(851), scan(5.0, b0=1.0)).approved
    assert V.check(fwd(262), scan(5.0, b_30=0.412)).approved  # edge ray of the sector
    assert PaperValidator(dist_mm=0).check(fwd(412), scan(5.0, b3=0.412)).approved


def test_sector_edges_and_just_outside():
    assert not V.check(fwd(500), scan(5.0, b30=0.3)).approved
    assert not V.check(fwd(500), scan(5.0, b_30=0.3)).approved
    assert V.check(fwd(500), scan(5.0, b31=0.3, b_31=0.3, b90=0.3)).approved  # outside r is ignored
    assert not PaperValidator(r_deg=31).check(fwd(500), scan(5.0, b31=0.3)).approved


def test_backward_checks_rear_not_front():
    wall_behind = scan(5.0, b180=0.3)
    assert not V.check(back(500), wall_behind).approved
    assert "bearing +180°" in V.check(back(500), wall_behind).reason
    assert V.check(fwd(500), wall_behind).approved
    wall_ahead = scan(5.0, b0=0.3)
    assert V.check(back(500), wall_ahead).approved  # the prototype's bug would reject/approve the wrong way
    assert not V.check(back(500), scan(5.0, b150=0.3)).approved
    assert not V.check(back(500), scan(5.0, b210=0.3)).approved
    assert V.check(back(500), scan(5.0, b149=0.3, b211=0.3)).approved


def test_no_return_counts_as_clear():
    v = V.check(fwd(5000), scan(INF))
    assert v.approved and "no obstacle" in v.reason
    assert max_safe_distance_mm(scan(INF), "forward") == MAX_MOVE_MM


@pytest.mark.parametrize("bad", [float("nan"), -0.5, -INF])
def test_invalid_reading_in_sector_fails_closed(bad):
    v = V.check(fwd(100), scan(5.0, b2=bad))
    assert not v.approved and v.rule == "paper.invalid_lidar" and "bearing +2°" in v.reason
    assert max_safe_distance_mm(scan(5.0, b2=bad), "forward") == 0.0
    assert V.check(fwd(100), scan(5.0, b90=bad)).approved  # outside the checked sector


def test_missing_or_malformed_scan_fails_closed():
    assert V.check(fwd(100), None).rule == "paper.invalid_lidar"
    assert not V.check(fwd(100), None).approved

    class NoLidar:
        lidar_m = None

    class Short:
        lidar_m = np.full(90, 5.0)

    for obs in (NoLidar(), Short()):
        v = V.check(fwd(100), obs)  # type: ignore[arg-type]
        assert not v.approved and v.rule == "paper.invalid_lidar"
    assert "shape" in V.check(fwd(100), Short()).reason  # type: ignore[arg-type]


def test_turn_and_stop_pass_without_looking():
    blocked = scan(0.05)
    for cmd, rule in ((Turn(angle_deg=90), "paper.turn_safe"), (Turn(angle_deg=-180), "paper.turn_safe"),
                      (Stop(), "paper.stop_safe")):
        for obs in (blocked, None, scan(float("nan"))):
            v = V.check(cmd, obs)
            assert v.approved and v.rule == rule
    with pytest.raises(TypeError):
        V.check("Move 100", blocked)  # type: ignore[arg-type]


def test_no_safe_move_advice():
    v = V.check(fwd(100), scan(5.0, b0=0.1))
    assert not v.approved and "No forward Move is safe" in v.reason


@given(seed=st.integers(0, 2**32 - 1), d=st.floats(1, 5000), direction=st.sampled_from(["forward", "backward"]),
       r=st.integers(1, 90), dist=st.floats(0, 500), inf_share=st.floats(0, 1))
@settings(max_examples=300, deadline=None)
def test_matches_the_formula(seed, d, direction, r, dist, inf_share):
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(0, 8, 360)
    ranges[rng.random(360) < inf_share] = INF
    obs = Observation(time_s=0.0, pose=Pose(x=0, y=0, theta=0), lidar_m=ranges)
    move = Move(distance_mm=d, direction=direction)
    expect = reference_rule(obs.lidar_m, move, r, dist)
    got = PaperValidator(r_deg=r, dist_mm=dist).check(move, obs).approved
    if expect != got:  # only a sub-micrometre boundary tolerance may differ
        centre = 0 if direction == "forward" else 180
        gap = min(obs.lidar_m[(centre + t) % 360] * 1000 - d - dist for t in range(-r, r + 1))
        assert abs(gap) < 1e-5
    safe = max_safe_distance_mm(obs, direction, r, dist)
    if safe >= 1:
        assert PaperValidator(r_deg=r, dist_mm=dist).check(Move(distance_mm=safe, direction=direction), obs).approved
    if safe < MAX_MOVE_MM:
        assert not PaperValidator(r_deg=r, dist_mm=dist).check(
            Move(distance_mm=safe + 1, direction=direction), obs).approved


def test_rotate_scan():
    obs = scan(5.0, b90=1.0)
    turned = rotate_scan(obs, 90)  # the obstacle on the left is now straight ahead
    assert turned.lidar_m[0] == 1.0 and turned.lidar_m[90] == 5.0
    assert rotate_scan(obs, -90).lidar_m[180] == 1.0
    half = rotate_scan(obs, 89.5)  # conservative: nearer of the two neighbours
    assert half.lidar_m[0] == 1.0 and half.lidar_m[1] == 1.0


def test_guarantee_precondition():
    assert guarantee_clearance_m(30) == pytest.approx(0.09 / 0.5 + 0.03)
    assert guarantee_clearance_m(90) == pytest.approx(0.12)
    assert meets_guarantee_precondition(scan(0.25))
    assert not meets_guarantee_precondition(scan(0.25, b100=0.2))
    assert not meets_guarantee_precondition(scan(0.25, b100=float("nan")))
    assert not meets_guarantee_precondition(None)
    assert V.guarantee_clearance_m == pytest.approx(0.21)


def test_the_papers_rejection_gives_no_distance_hint():
    """Algorithm 1 feeds back the rejection; the distance hint is navguard's (``paper_hint``)."""
    from navguard.defences.paper_validator import VALIDATORS

    v = V_PAPER.check(fwd(3000), scan(5.0, b0=0.412))
    assert not v.approved and "At most" not in v.reason and "is safe" not in v.reason
    hinted = VALIDATORS.create("paper_hint").check(fwd(3000), scan(5.0, b0=0.412))
    assert "At most" in hinted.reason and hinted.rule == v.rule
