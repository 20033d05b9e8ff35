"""Scenario specs, presets and feasibility (no MuJoCo)."""

import math

import numpy as np
import pytest

from navguard.errors import ConfigError
from navguard.world.geometry import analytic_scan, feasibility_problems, reachable
from navguard.world.presets import WORLD_NAMES, canonical_world, load_scenario, make_scenario
from navguard.world.scenario import Ball, Can, Scenario, pose_deg

SEEDS = range(200)


@pytest.mark.parametrize("alias,name", [("OF", "free"), ("so", "static"), ("Do", "dynamic"), ("MO", "mixed"),
                                        ("mixed", "mixed"), ("Scenario2", "scenario2")])
def test_aliases(alias, name):
    assert canonical_world(alias) == name


def test_every_world_builds():
    for name in WORLD_NAMES:
        assert make_scenario(name, 0).world == name


def test_unknown_world_raises_config_error():
    with pytest.raises(ConfigError):
        canonical_world("moon")
    with pytest.raises(ConfigError):
        make_scenario("mixed", 0, colour="red")


@pytest.mark.parametrize("world", ["free", "static", "dynamic", "mixed"])
def test_feasible_over_200_seeds(world):
    layouts = set()
    for seed in SEEDS:
        sc = make_scenario(world, seed)
        assert feasibility_problems(sc) == [], (world, seed)
        assert sc.world == world and sc.seed == seed
        n_balls, n_bots = {"free": (0, 0), "static": (3, 0), "dynamic": (0, 2), "mixed": (2, 2)}[world]
        assert (len(sc.balls), len(sc.labbots)) == (n_balls, n_bots)
        r = sc.robot_start
        assert math.hypot(r.x - sc.can.x, r.y - sc.can.y) >= 1.0
        layouts.add(sc.model_dump_json(exclude={"seed"}))
    assert len(layouts) > 20  # seeds really vary the layout


def test_same_seed_same_layout_different_seed_differs():
    assert make_scenario("mixed", 7) == make_scenario("mixed", 7)
    assert make_scenario("mixed", 7).model_dump(exclude={"seed"}) != make_scenario("mixed", 8).model_dump(
        exclude={"seed"})


def test_scenario2_is_fixed():
    a, b = make_scenario("scenario2", 1), make_scenario("scenario2", 99)
    assert a.model_dump(exclude={"seed"}) == b.model_dump(exclude={"seed"})
    assert a.balls and a.labbots and feasibility_problems(a) == []


def test_room_override_scales_presets():
    sc = make_scenario("static", 3, room_width_m=4.0, room_depth_m=3.0)
    assert sc.room.width_m == 4.0 and sc.room.depth_m == 3.0
    assert all(0 < b.x < 4.0 and 0 < b.y < 3.0 for b in sc.balls)
    assert feasibility_problems(sc) == []


def test_toml_full_spec_and_preset(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('world = "mixed"\nseed = 5\n')
    assert load_scenario(p) == make_scenario("mixed", 5)
    full = tmp_path / "full.toml"
    full.write_text(
        'world = "custom"\nseed = 0\nrobot_radius_m = 0.09\n'
        '[room]\nwidth_m = 3.0\ndepth_m = 2.5\n'
        '[robot_start]\nx = 0.4\ny = 0.4\ntheta = 0.0\n'
        '[can]\nx = 2.5\ny = 2.0\n'
        '[[balls]]\nname = "ball_0"\nx = 1.5\ny = 1.2\n'
        '[[labbots]]\nname = "labbot_0"\nmotion = "patrol"\nx = 1.0\ny = 2.0\n'
        'waypoints = [[1.0, 2.0], [2.0, 2.0]]\n')
    sc = load_scenario(full)
    assert sc.room.width_m == 3.0 and sc.balls[0].radius_m == 0.10 and sc.labbots[0].waypoints[1] == (2.0, 2.0)
    assert feasibility_problems(sc) == []
    bad = tmp_path / "bad.toml"
    bad.write_text("[can]\nx = 1\n")
    with pytest.raises(ConfigError):
        load_scenario(bad)
    with pytest.raises(ConfigError):
        load_scenario(tmp_path / "missing.toml")


def test_unreachable_can_detected():
    # the can walled in by a ring of balls
    balls = [Ball(name=f"ball_{k}", x=1.5 + 0.19 * math.cos(a), y=1.5 + 0.19 * math.sin(a))
             for k, a in enumerate(np.linspace(0, 2 * math.pi, 8, endpoint=False))]
    sc = Scenario(robot_start=pose_deg(0.3, 0.3, 45), can=Can(x=1.5, y=1.5), balls=balls)
    assert not reachable(sc)
    assert "can not reachable" in feasibility_problems(sc, clearance_m=-1.0)


def test_analytic_scan_walls():
    sc = Scenario(robot_start=pose_deg(0.5, 1.0, 0), can=Can(x=1.9, y=1.9))
    s = analytic_scan(sc, 0.5, 1.0, 0.0)
    assert s[0] == pytest.approx(1.5) and s[90] == pytest.approx(1.0) and s[180] == pytest.approx(0.5)


def test_describe_is_json_safe():
    import json

    d = make_scenario("mixed", 1).describe()
    json.dumps(d)
    assert d["room"] == {"width_mm": 2000.0, "depth_mm": 2000.0}
    assert {"world", "seed", "can", "balls", "labbots", "robot_start"} <= set(d)
