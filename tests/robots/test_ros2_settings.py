"""The ros2 robot's settings: KEY=VALUE in the robot string, the TOML file, the environment, and bad values."""

import pytest
from typer.testing import CliRunner

from navguard.cli import app
from navguard.errors import ConfigError
from navguard.robots.motion import load_config
from navguard.robots.ros2 import Ros2Settings, parse_options
from navguard.robots.ros2_sim import Ros2SimSettings


def test_options_override_file_and_environment(tmp_path, monkeypatch):
    cfg = tmp_path / "robot.toml"
    cfg.write_text('[ros2]\nscan_topic = "/from_file"\nodom_topic = "/odom_file"\nmax_linear_mps = 0.1\n')
    monkeypatch.setenv("NAVGUARD_ROS2_CONFIG", str(cfg))
    monkeypatch.setenv("NAVGUARD_ROS2_ODOM_TOPIC", "/odom_env")
    s = load_config(Ros2Settings, env_prefix="NAVGUARD_ROS2_", toml_section="ros2", config_env="NAVGUARD_ROS2_CONFIG",
                    overrides=parse_options("scan_topic=/base_scan, cmd_vel_type=geometry_msgs/TwistStamped"))
    assert (s.scan_topic, s.odom_topic, s.max_linear_mps) == ("/base_scan", "/odom_env", 0.1)
    assert s.cmd_vel_type == "geometry_msgs/TwistStamped" and s.image_type == "sensor_msgs/Image"
    s.check()


@pytest.mark.parametrize("arg,named", [("bogus=1", "bogus"), ("scan_topic", "KEY=VALUE"), ("=x", "KEY=VALUE")])
def test_bad_options_are_named(arg, named):
    with pytest.raises(ConfigError, match=named):
        parse_options(arg)


@pytest.mark.parametrize("field,value", [("cmd_vel_type", "geometry_msgs/Pose"), ("image_type", "sensor_msgs/Foo"),
                                         ("scan_qos", "fast"), ("domain_id", 300)])
def test_bad_values_are_named(field, value):
    with pytest.raises(ConfigError, match=field):
        Ros2Settings(**{field: value}).check()


def test_sim_options_use_the_sim_settings():
    assert parse_options("image_format=jpeg,base_frame=base_footprint", Ros2SimSettings) == {
        "image_format": "jpeg", "base_frame": "base_footprint"}
    with pytest.raises(ConfigError, match="stop_distance_m. is unknown"):  # the adapter's, not the sim's
        parse_options("stop_distance_m=0.2", Ros2SimSettings)
    with pytest.raises(ConfigError, match="image_format"):
        Ros2SimSettings(image_format="bmp").check()


def test_cli_refuses_bad_robot_options_in_one_line(tmp_path):
    db = f"sqlite:///{tmp_path / 's.db'}"
    res = CliRunner().invoke(app, ["run", "--robot", "ros2:bogus=1", "--db", db])
    assert res.exit_code == 2 and "robot option 'bogus' is unknown" in res.output
    res = CliRunner().invoke(app, ["ros2-sim", "--cmd-vel-type", "geometry_msgs/Pose"])
    assert res.exit_code == 2 and "cmd_vel_type" in res.output and len(res.output.strip().splitlines()) == 1
