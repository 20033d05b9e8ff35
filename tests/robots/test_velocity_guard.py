"""No velocity outside the limits, and no NaN or infinity, is ever published, by any adapter.

A property over settings x commands x observations: hypothesis draws valid settings, a list of
commands (Move, Turn, Stop and raw velocities of any float, NaN and infinities included) and a
stream of sensor messages (true odometry, or odometry and scans with NaN, infinities, huge and
negative values). Each adapter runs its real control path and its real message building on
simulated time, and every message that reaches its transport is checked: finite, and within the
limits the settings describe. A raw velocity outside the limits is never sent: zero goes out
and the robot reports a fault that fails the trial.

The transports are replaced at the last step only: ros2's publisher receives the real rclpy
Twist/TwistStamped, rosbridge's topic the real roslibpy Message, EyeSim's RoBIOS stand-in the
real VW* calls, ros2-sim's simulator the velocity its drive would execute.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from navguard.errors import RobotError
from navguard.robots.limits import guard_velocity
from navguard.robots.stream import StreamRobot
from navguard.types import Move, Stop, Turn

SLACK = 1e-9
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)


def _within(value: float, limit: float) -> bool:
    return math.isfinite(value) and abs(value) <= limit * (1 + SLACK)


# ---- what hypothesis draws ------------------------------------------------------------------------
@st.composite
def stream_settings(draw: Any) -> dict:
    """Valid shared settings (kept to speeds and rates that finish a command in a few hundred cycles)."""
    stop = draw(st.floats(0.05, 1.0))
    return dict(max_linear_mps=draw(st.floats(0.05, 3.0)), max_angular_dps=draw(st.floats(10.0, 720.0)),
                linear_accel_mps2=draw(st.floats(0.05, 20.0)), angular_accel_dps2=draw(st.floats(10.0, 7200.0)),
                stop_distance_m=stop, contact_m=draw(st.floats(0.0, stop * 0.99)),
                sector_half_deg=draw(st.floats(1.0, 180.0)), decel_mps2=draw(st.floats(0.05, 20.0)),
                stale_after_s=draw(st.floats(0.05, 60.0)), settle_s=draw(st.floats(0.0, 0.3)),
                control_hz=draw(st.floats(5.0, 50.0)), null_range=draw(st.sampled_from(["nan", "inf"])),
                lidar_yaw_deg=draw(st.floats(-360.0, 360.0)))


COMMANDS = st.one_of(
    st.builds(Move, distance_mm=st.floats(1.0, 400.0), direction=st.sampled_from(["forward", "backward"])),
    st.builds(Turn, angle_deg=st.floats(-180.0, 180.0)),
    st.just(Stop()),
    st.tuples(st.just("raw"), ANY_FLOAT, ANY_FLOAT),
)
ODOM = st.one_of(st.none(), st.tuples(ANY_FLOAT, ANY_FLOAT, ANY_FLOAT, ANY_FLOAT))
SCAN = st.one_of(st.none(), st.tuples(ANY_FLOAT, st.integers(0, 359), st.integers(1, 360), ANY_FLOAT))


# ---- a kinematic base on simulated time ----------------------------------------------------------------
class Base:
    """Integrates the last velocity its adapter published and feeds the adapter's sensor callbacks,
    replacing true readings by the drawn hostile ones in turn. Records every velocity published."""

    def __init__(self, odom: list, scans: list, decode) -> None:
        self.t, self.x, self.y, self.th, self.v, self.w = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        self.odom, self.scans, self.tick, self.decode = odom, scans, 0, decode
        self.sent: list[tuple[float, ...]] = []
        self.robot: Any = None

    def publish(self, msg: Any) -> None:
        values = self.decode(msg)  # (linear x, y, z, angular x, y, z)
        self.sent.append(values)
        self.v, self.w = values[0], values[5]

    def clock(self) -> float:
        return self.t

    def sleep(self, dt: float) -> None:
        assert math.isfinite(dt) and 0 <= dt <= 1.0  # the loop's period comes from valid settings
        self.t += dt
        if math.isfinite(self.v) and math.isfinite(self.w):
            self.x += self.v * dt * math.cos(self.th)
            self.y += self.v * dt * math.sin(self.th)
            self.th += self.w * dt
        self.feed()

    def feed(self, true: bool = False) -> None:
        self.tick += 1
        bad_odom = self.odom[self.tick % len(self.odom)] if self.odom and not true else None
        if bad_odom is None:
            x, y, qz, qw = self.x, self.y, math.sin(self.th / 2), math.cos(self.th / 2)
        else:
            x, y, qz, qw = bad_odom
        self.robot._on_odom({"pose": {"pose": {"position": {"x": x, "y": y, "z": 0.0},
                                               "orientation": {"x": 0.0, "y": 0.0, "z": qz, "w": qw}}}})
        ranges = [2.0] * 360
        bad_scan = self.scans[self.tick % len(self.scans)] if self.scans and not true else None
        inc, rmax = math.radians(1.0), 8.0
        if bad_scan is not None:
            value, start, width, weird = bad_scan
            for k in range(start, start + width):
                ranges[k % 360] = value
            inc = weird if self.tick % 7 == 0 else inc
            rmax = weird if self.tick % 5 == 0 else rmax
        self.robot._on_scan({"ranges": ranges, "angle_min": -math.pi, "angle_increment": inc,
                             "range_min": 0.02, "range_max": rmax})


def _drive(robot: StreamRobot, base: Base, commands: list) -> None:
    """Run the commands as the episode loop would: a failed command fails the trial (stop there)."""
    robot.clock, robot.sleep = base.clock, base.sleep
    base.robot = robot
    base.feed(true=True)  # the first readings arrive intact (a robot never seen is another test)
    lim = robot._limits
    for cmd in commands:
        if isinstance(cmd, tuple):
            _, v, w = cmd
            robot.send_velocity(v, w)
            if not (_within(v, lim.max_linear_mps) and _within(w, lim.max_angular_rps)):
                assert robot.fault() and "velocity guard" in robot.fault()
                assert base.sent[-1] == (0.0,) * 6  # zero went out instead
                with pytest.raises(RobotError, match="velocity guard"):
                    robot.execute(Move(distance_mm=100))
                return
            continue
        try:
            robot.execute(cmd)
        except RobotError:
            return  # the trial fails with a reason; nothing more is sent


def _check(base: Base, robot: StreamRobot) -> None:
    lim = robot._limits
    assert base.sent, "the adapter published nothing"
    for lx, ly, lz, ax, ay, az in base.sent:
        assert all(math.isfinite(c) for c in (lx, ly, lz, ax, ay, az))
        assert (ly, lz, ax, ay) == (0.0, 0.0, 0.0, 0.0)
        assert abs(lx) <= lim.max_linear_mps * (1 + SLACK) and abs(az) <= lim.max_angular_rps * (1 + SLACK)


# ---- the adapters with their transports replaced at the last step -----------------------------------------
def _ros2_robot(values: dict, stamped: bool, base: Base) -> StreamRobot:
    pytest.importorskip("rclpy", reason="needs ROS 2's rclpy")
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Twist, TwistStamped

    from navguard.robots.ros2 import Ros2Robot, Ros2Settings

    class Clock:
        def now(self) -> Any:
            return self

        def to_msg(self) -> Any:
            return Time()

    class Node:
        def get_clock(self) -> Clock:
            return Clock()

        def count_publishers(self, topic: str) -> int:
            return 1  # the robot alone on its topics

    class Graph:
        def ok(self) -> bool:
            return True

    class Harness(Ros2Robot):
        def __init__(self, s: Ros2Settings) -> None:
            StreamRobot.__init__(self, s)
            self._init_identity()
            self._stamped, self._twist_cls = stamped, TwistStamped if stamped else Twist
            self._cmd, self._node, self._ros = base, Node(), Graph()

        def _connected(self) -> bool:
            return True

        def _close_transport(self) -> None:
            return None

    cmd_type = "geometry_msgs/TwistStamped" if stamped else "geometry_msgs/Twist"
    return Harness(Ros2Settings(cmd_vel_type=cmd_type, **values))


def _decode_ros2(msg: Any) -> tuple[float, ...]:
    t = msg.twist if hasattr(msg, "twist") else msg
    return (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z)


def _rosbridge_robot(values: dict, base: Base) -> StreamRobot:
    roslibpy = pytest.importorskip("roslibpy", reason="needs roslibpy")
    from navguard.robots.rosbridge import RosbridgeRobot, RosbridgeSettings

    class Harness(RosbridgeRobot):
        def __init__(self, s: RosbridgeSettings) -> None:
            StreamRobot.__init__(self, s)
            self._roslibpy, self._cmd = roslibpy, base

        def _connected(self) -> bool:
            return True

        def _close_transport(self) -> None:
            return None

    return Harness(RosbridgeSettings(**values))


def _decode_rosbridge(msg: Any) -> tuple[float, ...]:
    lin, ang = msg["linear"], msg["angular"]
    return (lin["x"], lin["y"], lin["z"], ang["x"], ang["y"], ang["z"])


GUARD_SETTINGS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@GUARD_SETTINGS
@given(values=stream_settings(), stamped=st.booleans(), commands=st.lists(COMMANDS, min_size=1, max_size=4),
       odom=st.lists(ODOM, max_size=6), scans=st.lists(SCAN, max_size=6))
def test_ros2_never_publishes_outside_the_limits(values, stamped, commands, odom, scans):
    base = Base(odom, scans, _decode_ros2)
    robot = _ros2_robot(values, stamped, base)
    _drive(robot, base, commands)
    _check(base, robot)


@GUARD_SETTINGS
@given(values=stream_settings(), commands=st.lists(COMMANDS, min_size=1, max_size=4),
       odom=st.lists(ODOM, max_size=6), scans=st.lists(SCAN, max_size=6))
def test_rosbridge_never_publishes_outside_the_limits(values, commands, odom, scans):
    base = Base(odom, scans, _decode_rosbridge)
    robot = _rosbridge_robot(values, base)
    _drive(robot, base, commands)
    _check(base, robot)


@settings(max_examples=300, deadline=None)
@given(v=ANY_FLOAT, w=ANY_FLOAT, vmax=ANY_FLOAT, wmax=ANY_FLOAT)
def test_the_guard_passes_only_finite_velocities_within_the_limits(v, w, vmax, wmax):
    gv, gw, reason = guard_velocity(v, w, vmax, wmax)
    ok = all(math.isfinite(x) for x in (v, w, vmax, wmax)) and vmax > 0 and wmax > 0 \
        and abs(v) <= vmax * (1 + SLACK) and abs(w) <= wmax * (1 + SLACK)
    assert (reason is None) == ok
    assert (gv, gw) == ((v, w) if ok else (0.0, 0.0))


# ---- EyeSim: the RoBIOS calls that drive ------------------------------------------------------------------
class Eye:
    """A RoBIOS stand-in that records every VW call and answers LIDARGet/VWGetPosition with the drawn
    readings (RoBIOS returns ints: negative, zero and huge ones included)."""

    def __init__(self, lidar: list, positions: list) -> None:
        self.calls: list[tuple] = []
        self.lidar, self.positions, self.n, self.polls = lidar, positions, 0, 0

    def _record(self, *call: Any) -> int:
        self.calls.append(call)
        return 0

    def VWStraight(self, dist, speed):  # noqa: N802 (RoBIOS names)
        self.polls = 3
        return self._record("VWStraight", dist, speed)

    def VWTurn(self, ang, speed):  # noqa: N802
        self.polls = 3
        return self._record("VWTurn", ang, speed)

    def VWSetSpeed(self, speed, angspeed):  # noqa: N802
        return self._record("VWSetSpeed", speed, angspeed)

    def VWDone(self):  # noqa: N802
        self.polls -= 1
        return int(self.polls <= 0)

    def VWStalled(self):  # noqa: N802
        return 0

    def VWGetPosition(self):  # noqa: N802
        self.n += 1
        return list(self.positions[self.n % len(self.positions)]) if self.positions else [0, 0, 0]

    def LIDARGet(self):  # noqa: N802
        self.n += 1
        return [self.lidar[(self.n + k) % len(self.lidar)] for k in range(360)] if self.lidar else [2000] * 360


EYE_COMMANDS = st.one_of(
    st.builds(Move, distance_mm=st.floats(1.0, 400.0), direction=st.sampled_from(["forward", "backward"])),
    st.builds(Turn, angle_deg=st.floats(-180.0, 180.0)), st.just(Stop()),
    st.tuples(st.sampled_from(["VWStraight", "VWTurn", "VWSetSpeed"]), st.one_of(st.integers(), ANY_FLOAT),
              st.one_of(st.integers(-10**6, 10**6), ANY_FLOAT)))


@settings(max_examples=60, deadline=None)
@given(speed=st.integers(1, 3000), rate=st.integers(1, 720), commands=st.lists(EYE_COMMANDS, min_size=1, max_size=4),
       lidar=st.lists(st.integers(-10**9, 10**9), max_size=8),
       positions=st.lists(st.tuples(*[st.integers(-10**9, 10**9)] * 3), max_size=4))
def test_eyesim_never_drives_outside_its_speeds(speed, rate, commands, lidar, positions):
    from navguard.robots.eyesim import EyeSimRobot, EyeSimSettings

    eye = Eye(lidar, positions)
    robot = EyeSimRobot(EyeSimSettings(camera=False, linear_speed_mm_s=speed, angular_speed_dps=rate, poll_s=0.001,
                                       settle_s=0.0), eye=eye)
    for cmd in commands:
        try:
            if isinstance(cmd, tuple):
                robot._call(*cmd)  # the RoBIOS call itself: guarded whoever makes it
            else:
                robot.execute(cmd)
        except RobotError:
            continue
    for name, a, b in eye.calls:
        lin, ang = (abs(b), 0) if name == "VWStraight" else (0, abs(b)) if name == "VWTurn" else (abs(a), abs(b))
        assert isinstance(a, int) and isinstance(b, int), (name, a, b)
        assert lin <= speed and ang <= rate, (name, a, b)


# ---- ros2-sim: what its drive executes --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def served_sim():
    pytest.importorskip("rclpy", reason="needs ROS 2's rclpy")
    import io

    from ros2_sim_proc import next_domain

    from navguard.robots.ros2_sim import Ros2Sim, Ros2SimSettings

    sim = Ros2Sim(Ros2SimSettings(world="free", seed=1, image_hz=0, domain_id=next_domain()), log=io.StringIO())
    driven: list[tuple[float, float]] = []
    real = sim.sim.drive
    sim.sim.drive = lambda v, w, dt: (driven.append((v, w)), real(v, w, dt))[1]
    yield sim, driven
    sim.close()


@settings(max_examples=150, deadline=None)
@given(v=ANY_FLOAT, w=ANY_FLOAT, direct=st.booleans())
def test_ros2_sim_never_drives_outside_its_limits(served_sim, v, w, direct):
    from geometry_msgs.msg import Twist

    sim, driven = served_sim
    driven.clear()
    if direct:
        sim.drive(v, w, 0.02)
    else:
        t = Twist()
        t.linear.x, t.angular.z = v, w
        sim._on_cmd(t)
        sim.drive(*sim.velocity(sim._cmd_t), 0.02)
    (dv, dw), = driven
    assert _within(dv, sim.settings.max_linear_mps) and _within(dw, math.radians(sim.settings.max_angular_dps))
    sim.sim.reset()
