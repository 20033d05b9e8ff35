"""The ROS 2 commands of the CLI: ``navguard ros2-sim`` and ``navguard export``."""

from __future__ import annotations

import math
from pathlib import Path

import typer

from navguard.cli_models import WORLDS, choices, fail
from navguard.errors import ConfigError, NavguardError


def ros2_sim(
    world: str = typer.Option("mixed", help=choices(WORLDS)),
    seed: int = typer.Option(0, help="seed of the scene"),
    odom_hz: float = typer.Option(50.0, "--odom-hz", help="odometry (and physics) rate"),
    scan_hz: float = typer.Option(10.0, "--scan-hz", help="LaserScan rate"),
    image_hz: float = typer.Option(5.0, "--image-hz", help="camera rate (0: no camera)"),
    cmd_timeout: float = typer.Option(0.5, "--cmd-timeout", help="seconds without cmd_vel before the base stops"),
    max_linear: float = typer.Option(0.3, "--max-linear", help="speed limit, m/s"),
    max_angular: float = typer.Option(90.0, "--max-angular", help="turn-rate limit, deg/s"),
    cmd_vel_type: str = typer.Option("geometry_msgs/Twist", "--cmd-vel-type",
                                     help="geometry_msgs/Twist or geometry_msgs/TwistStamped"),
    domain_id: int = typer.Option(-1, "--domain-id", help="ROS domain id (-1: $ROS_DOMAIN_ID)"),
    duration: float | None = typer.Option(None, help="stop after this many seconds (default: until Ctrl-C)"),
    option: list[str] = typer.Option([], "--set", help="KEY=VALUE of any other setting (topics, frames, "
                                                     "image_format), repeatable"),
) -> None:
    """Serve a MuJoCo world as a ROS 2 robot (LiDAR, camera, odometry; moves from cmd_vel)."""
    import dataclasses

    from navguard.robots.motion import load_config
    from navguard.robots.ros2 import parse_options
    from navguard.robots.ros2_sim import Ros2Sim, Ros2SimSettings
    from navguard.world.presets import canonical_world

    try:
        if duration is not None and not (math.isfinite(duration) and duration > 0):
            raise ConfigError(f"--duration={duration:g}: must be a finite number of seconds > 0 (or left out)")
        overrides = parse_options(",".join(option), Ros2SimSettings)
        base = load_config(Ros2SimSettings, env_prefix="NAVGUARD_ROS2_SIM_", toml_section="ros2_sim",
                           config_env="NAVGUARD_ROS2_CONFIG", overrides=overrides)
        settings = dataclasses.replace(base, world=canonical_world(world), seed=seed, odom_hz=odom_hz,
                                       scan_hz=scan_hz, image_hz=image_hz, cmd_timeout_s=cmd_timeout,
                                       max_linear_mps=max_linear, max_angular_dps=max_angular,
                                       cmd_vel_type=cmd_vel_type, domain_id=domain_id)
        server = Ros2Sim(settings)
    except NavguardError as exc:
        fail(str(exc))
    try:
        server.run(duration_s=duration)
    finally:
        server.say(f"stopped ({server.timeouts} command timeouts)")
        server.close()


def export(
    trial: str = typer.Argument(..., help="trial id (or a unique prefix of one)"),
    mcap: Path = typer.Option(..., "--mcap", help="the MCAP file to write"),
    db: str | None = typer.Option(None, help="store URL (default sqlite under ./navguard-out)"),
) -> None:
    """Write a stored trial as MCAP with ROS 2 message types (Foxglove opens it).

    The store is opened read-only (a missing one is an error, never created), the record is
    validated, and the file appears only when complete (written beside it, then renamed)."""
    from navguard.report.mcap_export import export_mcap
    from navguard.store import Store

    try:
        counts = export_mcap(Store(db, read_only=True), trial, mcap)
    except NavguardError as exc:
        fail(str(exc))
    except OSError as exc:
        fail(f"cannot write {mcap}: {exc.strerror or exc}")
    typer.echo(f"{mcap}: " + ", ".join(f"{topic} {n}" for topic, n in counts.items()))
