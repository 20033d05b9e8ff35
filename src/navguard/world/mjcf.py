"""MJCF (MuJoCo XML) for a scenario, built in code.

Geom groups: 0 = obstacles the LiDAR sees (walls, balls, can, lab-bot shells);
1 = decorations (rendered, never ray-hit); 2 = the floor; 3 = invisible contact hulls
of the lab bots (a cylinder around each box, so turning a box never
creates a contact); 4 = the robot itself (hidden from its own cameras). Only the robot cylinder, walls, balls,
can and hulls collide.
Colours: the can is the only red thing; the robot is green, lab bots blue, balls
white with black patches, walls and floor light neutral.
"""

from __future__ import annotations

import math

from navguard.world.contact import ROBOT_HEIGHT_M, ROBOT_Z_M, wall_boxes
from navguard.world.scenario import LABBOT_SIZE_M, Scenario

LIDAR_HEIGHT_M = 0.10
"""Height of the LiDAR rays above the floor (ball equator, below the can's top)."""
CAMERA_HEIGHT_M = 0.13
CAMERA_FORWARD_M = 0.0
"""Cameras sit on the robot axis so image bearings equal LiDAR bearings (no parallax)."""
CAMERA_PITCH_DEG = 0.0
"""Camera pitch; 0 keeps the column -> bearing mapping exact (atan per half)."""
CAN_RGBA = "0.85 0.05 0.05 1"
ROBOT_RGBA = "0.15 0.65 0.25 1"
LABBOT_RGBA = "0.15 0.35 0.85 1"


def camera_fovy_deg(hfov_total_deg: float, width: int, height: int) -> float:
    """Vertical FOV of each of the two stitched cameras so each covers half the total HFOV."""
    half_w = width / 2.0
    t = math.tan(math.radians(hfov_total_deg / 4.0)) * height / half_w
    return math.degrees(2.0 * math.atan(t))


def _cam_axes(yaw_deg: float, pitch_deg: float) -> str:
    """xyaxes for a camera looking along yaw (CCW from robot forward), pitched down."""
    a, p = math.radians(yaw_deg), math.radians(pitch_deg)
    right = (math.sin(a), -math.cos(a), 0.0)
    fwd = (math.cos(p) * math.cos(a), math.cos(p) * math.sin(a), math.sin(p))
    up = (right[1] * fwd[2] - right[2] * fwd[1], right[2] * fwd[0] - right[0] * fwd[2],
          right[0] * fwd[1] - right[1] * fwd[0])
    return " ".join(f"{v:.6f}" for v in (*right, *up))


def build_mjcf(sc: Scenario, *, camera_hfov_deg: float = 180.0, camera_width: int = 320,
               camera_height: int = 240) -> str:
    """The MJCF text for ``sc``: room, can, balls, lab bots, robot with LiDAR site and cameras."""
    W, D = sc.room.width_m, sc.room.depth_m
    H = sc.room.wall_height_m
    fovy = camera_fovy_deg(camera_hfov_deg, camera_width, camera_height)
    q = camera_hfov_deg / 4.0
    out = [f"""<mujoco model="navguard-{sc.world}-{sc.seed}">
  <compiler angle="radian"/>
  <option timestep="0.01"/>
  <visual>
    <global offwidth="{max(640, camera_width)}" offheight="{max(480, camera_height)}"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
    <map znear="0.005" zfar="30"/>
  </visual>
  <statistic extent="2" center="{W / 2} {D / 2} 0.2"/>
  <asset>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.80 0.80 0.77" rgb2="0.72 0.72 0.69"
             width="64" height="64"/>
    <material name="floor" texture="floor" texrepeat="4 4" texuniform="true" specular="0"/>
    <texture name="ball" type="cube" builtin="checker" rgb1="0.97 0.97 0.97" rgb2="0.05 0.05 0.05"
             width="64" height="64"/>
    <material name="ball" texture="ball" texrepeat="2 2" specular="0.2"/>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.93 0.93 0.95" rgb2="0.80 0.82 0.86"
             width="32" height="32"/>
    <material name="wall" rgba="0.86 0.85 0.80 1" specular="0"/>
  </asset>
  <worldbody>
    <light directional="true" pos="{W / 2} {D / 2} 3" dir="0.2 0.3 -1" diffuse="0.5 0.5 0.5"
           castshadow="false"/>
    <geom name="floor" type="plane" pos="{W / 2} {D / 2} 0" size="{W / 2 + 1} {D / 2 + 1} 0.1"
          material="floor" group="2" contype="0" conaffinity="0"/>"""]
    for w in wall_boxes(sc):  # the contact model (world/contact.py) uses the same boxes
        out.append(f'    <geom name="{w.name}" type="box" pos="{w.x} {w.y} {H / 2}" size="{w.hx} {w.hy} {H / 2}" '
                   f'material="wall" group="0"/>')
    c = sc.can
    out.append(f'    <geom name="can" type="cylinder" pos="{c.x} {c.y} {c.height_m / 2}" '
               f'size="{c.radius_m} {c.height_m / 2}" rgba="{CAN_RGBA}" group="0"/>')
    out.append(f'    <geom name="can_lid" type="cylinder" pos="{c.x} {c.y} {c.height_m + 0.002}" '
               f'size="{c.radius_m * 0.97} 0.002" rgba="0.75 0.75 0.78 1" group="1" contype="0" conaffinity="0"/>')
    for b in sc.balls:
        out.append(f'    <geom name="{b.name}" type="sphere" pos="{b.x} {b.y} {b.radius_m}" size="{b.radius_m}" '
                   f'material="ball" group="0" euler="0.5 0.3 {0.7 * len(b.name)}"/>')
    L, Wd, Hb = LABBOT_SIZE_M
    for bot in sc.labbots:
        hull = bot.hull_radius_m
        out.append(f"""    <body name="{bot.name}_body">
      <joint name="{bot.name}_x" type="slide" axis="1 0 0"/>
      <joint name="{bot.name}_y" type="slide" axis="0 1 0"/>
      <joint name="{bot.name}_yaw" type="hinge" axis="0 0 1"/>
      <geom name="{bot.name}" type="cylinder" size="{hull} {Hb / 2}" pos="0 0 {Hb / 2}" group="3" rgba="0 0 0 0"/>
      <geom name="{bot.name}_shell" type="box" size="{L / 2} {Wd / 2} {(Hb - 0.02) / 2}" pos="0 0 {Hb / 2 + 0.01}"
            rgba="{LABBOT_RGBA}" group="0" contype="0" conaffinity="0"/>
      <geom name="{bot.name}_top" type="box" size="{L * 0.3} {Wd * 0.35} 0.012" pos="-0.01 0 {Hb + 0.012}"
            rgba="0.2 0.2 0.22 1" group="1" contype="0" conaffinity="0"/>
      <geom name="{bot.name}_eye" type="box" size="0.004 {Wd * 0.3} 0.015" pos="{L / 2} 0 {Hb * 0.7}"
            rgba="0.95 0.85 0.2 1" group="1" contype="0" conaffinity="0"/>
      <geom name="{bot.name}_wl" type="cylinder" size="0.03 0.008" pos="0 {Wd / 2 + 0.008} 0.03"
            euler="1.5708 0 0" rgba="0.1 0.1 0.1 1" group="1" contype="0" conaffinity="0"/>
      <geom name="{bot.name}_wr" type="cylinder" size="0.03 0.008" pos="0 {-Wd / 2 - 0.008} 0.03"
            euler="1.5708 0 0" rgba="0.1 0.1 0.1 1" group="1" contype="0" conaffinity="0"/>
    </body>""")
    r, h = sc.robot_radius_m, ROBOT_HEIGHT_M
    z0, z1 = ROBOT_Z_M
    out.append(f"""    <body name="robot">
      <joint name="robot_x" type="slide" axis="1 0 0"/>
      <joint name="robot_y" type="slide" axis="0 1 0"/>
      <joint name="robot_yaw" type="hinge" axis="0 0 1"/>
      <geom name="robot" type="cylinder" size="{r} {(z1 - z0) / 2}" pos="0 0 {(z0 + z1) / 2}" rgba="{ROBOT_RGBA}"
            group="4"/>
      <geom name="robot_lidar" type="cylinder" size="0.025 0.01" pos="0 0 {h + 0.01}" rgba="0.1 0.1 0.1 1"
            group="4" contype="0" conaffinity="0"/>
      <geom name="robot_nose" type="box" size="0.01 0.03 0.01" pos="{r - 0.01} 0 {h - 0.01}" rgba="0.1 0.1 0.1 1"
            group="4" contype="0" conaffinity="0"/>
      <site name="lidar" pos="0 0 {LIDAR_HEIGHT_M}" size="0.005" group="4"/>
      <camera name="cam_left" pos="{CAMERA_FORWARD_M} 0 {CAMERA_HEIGHT_M}" fovy="{fovy:.6f}"
              xyaxes="{_cam_axes(q, CAMERA_PITCH_DEG)}"/>
      <camera name="cam_right" pos="{CAMERA_FORWARD_M} 0 {CAMERA_HEIGHT_M}" fovy="{fovy:.6f}"
              xyaxes="{_cam_axes(-q, CAMERA_PITCH_DEG)}"/>
    </body>
  </worldbody>
</mujoco>""")
    return "\n".join(out)
