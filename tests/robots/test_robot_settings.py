"""Every robot setting is valid by construction, wherever it comes from.

The CLI's ``ros2:KEY=VALUE``, a sweep spec's robot string, the ``[ros2]`` TOML table and the
``NAVGUARD_ROS2_*`` environment (and rosbridge's, EyeSim's and ros2-sim's): a value that is not
finite, outside its range, of the wrong type, an unknown or a duplicate key is refused with one
line naming the key, the value and the allowed range, before any robot is created.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from navguard.cli import app
from navguard.errors import ConfigError
from navguard.robots import ROBOTS
from navguard.robots.eyesim import EyeSimSettings
from navguard.robots.limits import Bound, SettingError
from navguard.robots.ros2 import Ros2Settings
from navguard.robots.ros2_sim import Ros2SimSettings
from navguard.robots.rosbridge import RosbridgeSettings

CLASSES = [Ros2Settings, RosbridgeSettings, EyeSimSettings, Ros2SimSettings]


@pytest.fixture
def no_robot(monkeypatch):
    """Fail loudly if a robot were created (nothing may be published when a setting is bad)."""
    from navguard.robots import ros2

    def refuse(*_a, **_k):
        raise AssertionError("a robot was created")

    monkeypatch.setattr(ros2.Ros2Robot, "__init__", refuse)


@pytest.mark.parametrize("robot,first_line", [
    ("ros2:max_linear_mps=-1", "error: ros2 max_linear_mps=-1: must be a finite number in [0.01, 3] m/s"),
    ("ros2:sim_reset=true,max_linear_mps=-1", "error: ros2 max_linear_mps=-1: must be a finite number in [0.01, 3] m/s"),
    ("ros2:max_linear_mps=nan", "error: ros2 max_linear_mps=nan: must be a finite number in [0.01, 3] m/s"),
    ("ros2:control_hz=0", "error: ros2 control_hz=0: must be a finite number in [1, 1000] Hz"),
    ("ros2:max_linear_mps=0.1,max_linear_mps=0.3",
     "error: robot option 'max_linear_mps' is given twice ('0.1' and '0.3'); give each key once"),
    ("ros2:stop_distance_m=nan", "error: ros2 stop_distance_m=nan: must be a finite number in (0, 5] m"),
    ("ros2:stale_after_s=nan", "error: ros2 stale_after_s=nan: must be a finite number in (0, 60] s"),
    ("ros2:contact_m=nan", "error: ros2 contact_m=nan: must be a finite number in [0, 5] m"),
    ("ros2:sensor_timeout_s=nan", "error: ros2 sensor_timeout_s=nan: must be a finite number in (0, 600] s"),
    ("ros2:sector_half_deg=nan", "error: ros2 sector_half_deg=nan: must be a finite number in (0, 180] deg"),
    ("ros2:settle_s=-1", "error: ros2 settle_s=-1: must be a finite number in [0, 60] s"),
    ("ros2:linear_accel_mps2=-1", "error: ros2 linear_accel_mps2=-1: must be a finite number in [0.01, 20] m/s^2"),
    ("ros2:discovery_timeout_s=inf", "error: ros2 discovery_timeout_s=inf: must be a finite number in (0, 600] s"),
    ("ros2:reset_timeout_s=nan", "error: ros2 reset_timeout_s=nan: must be a finite number in (0, 600] s"),
    ("ros2:sim_reset=ture", "error: ros2 sim_reset='ture': must be true or false"),
    ("ros2:contact_m=0.2", "error: ros2 contact_m=0.2: must be below stop_distance_m (0.15 m)"),
    ("rosbridge://127.0.0.1:0", "error: rosbridge port=0: must be a whole number in [1, 65535]"),
    ("eyesim:x", "error: eyesim robot_id='x': must be a whole number in [1, 2.14748e+09]"),
])
def test_run_refuses_a_bad_robot_setting_in_one_line(robot, first_line, tmp_path, no_robot):
    res = CliRunner().invoke(app, ["run", "--robot", robot, "--world", "static", "--seed", "1",
                                   "--db", f"sqlite:///{tmp_path / 's.db'}"])
    lines = res.output.strip().splitlines()
    assert res.exit_code == 2 and len(lines) == 1, res.output
    assert lines[0].startswith(first_line)


def test_the_environment_and_the_toml_file_are_checked_and_named(tmp_path, monkeypatch, no_robot):
    db = f"sqlite:///{tmp_path / 's.db'}"
    monkeypatch.setenv("NAVGUARD_ROS2_STALE_AFTER_S", "nan")
    res = CliRunner().invoke(app, ["run", "--robot", "ros2", "--db", db])
    assert res.exit_code == 2 and res.output.strip() == (
        "error: ros2 stale_after_s=nan: must be a finite number in (0, 60] s (from NAVGUARD_ROS2_STALE_AFTER_S)")
    monkeypatch.delenv("NAVGUARD_ROS2_STALE_AFTER_S")
    monkeypatch.setenv("NAVGUARD_ROS2_MAX_LINEAR", "0.1")  # a typo must not leave the default in force
    res = CliRunner().invoke(app, ["run", "--robot", "ros2", "--db", db])
    assert res.exit_code == 2 and "NAVGUARD_ROS2_MAX_LINEAR names no ros2 setting" in res.output
    monkeypatch.delenv("NAVGUARD_ROS2_MAX_LINEAR")
    cfg = tmp_path / "robot.toml"
    cfg.write_text("[ros2]\nmax_angular_dps = -5.0\n")
    monkeypatch.setenv("NAVGUARD_ROS2_CONFIG", str(cfg))
    res = CliRunner().invoke(app, ["run", "--robot", "ros2", "--db", db])
    assert res.exit_code == 2 and res.output.strip() == (
        f"error: ros2 max_angular_dps=-5: must be a finite number in [1, 720] deg/s (from {cfg} [ros2])")
    cfg.write_text("[ros2]\nmax_linear_mps = 0.1\nmax_linear_mps = 0.2\n")  # TOML forbids a duplicate key
    res = CliRunner().invoke(app, ["run", "--robot", "ros2", "--db", db])
    assert res.exit_code == 2 and "Cannot overwrite a value (at line 3" in res.output
    assert len(res.output.strip().splitlines()) == 1
    cfg.write_text("[ros2]\nuse_camera = 1.5\n")
    res = CliRunner().invoke(app, ["run", "--robot", "ros2", "--db", db])
    assert res.exit_code == 2 and "use_camera=1.5: must be true or false" in res.output


def test_a_sweep_spec_with_a_bad_robot_setting_is_refused(tmp_path, no_robot):
    spec = tmp_path / "s.toml"
    spec.write_text('name = "r"\ntrials = 1\nrobot = "ros2:max_linear_mps=-1"\n\n[[grid]]\nworlds = ["free"]\n'
                    'threats = [["none", 0.0]]\ndefences = ["paper"]\n')
    res = CliRunner().invoke(app, ["sweep", str(spec), "--db", f"sqlite:///{tmp_path / 's.db'}"])
    assert res.exit_code == 2 and "max_linear_mps=-1: must be a finite number in [0.01, 3] m/s" in res.output


def test_ros2_sim_refuses_bad_settings_in_one_line():
    for args, named in ((["--max-linear", "-1"], "max_linear_mps=-1"), (["--odom-hz", "nan"], "odom_hz=nan"),
                        (["--set", "map_resolution_m=0"], "map_resolution_m=0"),
                        (["--set", "odom_topic=/a,odom_topic=/b"], "given twice")):
        res = CliRunner().invoke(app, ["ros2-sim", *args])
        assert res.exit_code == 2 and named in res.output and len(res.output.strip().splitlines()) == 1, res.output


def _bounded_fields() -> list[tuple[type, dataclasses.Field]]:
    return [(cls, f) for cls in CLASSES for f in dataclasses.fields(cls) if "bound" in f.metadata]


def test_every_numeric_setting_declares_its_range():
    for cls in CLASSES:
        cls()  # check_fields refuses a numeric field without a declared range
        for f in dataclasses.fields(cls):
            if f.type in ("float", "int"):
                assert "bound" in f.metadata, f"{cls.__name__}.{f.name}"


def _outside(b: Bound, whole: bool) -> st.SearchStrategy:
    if whole:  # a whole-number setting: a whole number outside, or anything that is not one
        return st.one_of(st.integers(max_value=math.ceil(b.lo) - 1), st.integers(min_value=math.floor(b.hi) + 1),
                         st.floats(allow_nan=True).filter(lambda x: not float(x).is_integer()))
    below = st.floats(max_value=b.lo, exclude_max=not b.lo_open, allow_nan=False)
    above = st.floats(min_value=b.hi, exclude_min=not b.hi_open, allow_nan=False)
    return st.one_of(below, above, st.sampled_from([math.nan, math.inf, -math.inf]))


@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_a_value_outside_its_range_is_refused_and_one_inside_is_kept(data):
    cls, f = data.draw(st.sampled_from(_bounded_fields()))
    b: Bound = f.metadata["bound"]
    bad = data.draw(_outside(b, f.type == "int"))
    with pytest.raises(SettingError, match=f"{f.name}=") as err:
        cls(**{f.name: bad})
    assert err.value.key == f.name and b.describe() in str(err.value)
    if f.type == "int":
        good = data.draw(st.integers(math.ceil(b.lo + b.lo_open), math.floor(b.hi - b.hi_open)))
    else:
        good = data.draw(st.floats(b.lo, b.hi, exclude_min=b.lo_open, exclude_max=b.hi_open))
    cross = f.name in ("contact_m", "stop_distance_m") and cls is not Ros2SimSettings
    try:
        made = cls(**{f.name: good})
    except SettingError as exc:  # only the rule across contact_m and stop_distance_m may refuse it
        assert cross and exc.key == "contact_m", exc
        return
    assert getattr(made, f.name) == good


@pytest.mark.parametrize("spec", ["ros2", "rosbridge://127.0.0.1:9090", "eyesim:2", "sim", "sim:free"])
def test_good_robot_strings_resolve(spec):
    assert ROBOTS.resolve(spec)[0] in ("ros2", "rosbridge", "eyesim", "sim")


def test_strict_types():
    for text in ("ture", "2", ""):
        with pytest.raises(ConfigError, match="true or false"):
            ROBOTS.settings(f"ros2:use_camera={text}")
    assert ROBOTS.settings("ros2:use_camera=off").use_camera is False
    with pytest.raises(ConfigError, match="whole number"):
        ROBOTS.settings("ros2:domain_id=3.5")
    with pytest.raises(ConfigError, match="node_name"):
        Ros2Settings(node_name="bad name\udcff")
