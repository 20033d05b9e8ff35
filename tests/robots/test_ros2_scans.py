"""Real ``sensor_msgs/LaserScan`` messages (rclpy's own type) onto navguard's 360 rays, by REP 103.

REP 103: x forward, angles counter-clockwise; our ray i looks i degrees counter-clockwise of
forward. REP 117: +inf (or beyond range_max) is no return; NaN, -inf and below range_min
are invalid readings (NaN here, which the validators treat as unsafe).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("sensor_msgs", reason="needs ROS 2's message packages (pip install 'navguard[ros2]')")
from sensor_msgs.msg import LaserScan  # noqa: E402

from navguard.robots.conversions import laserscan_to_360  # noqa: E402
from navguard.robots.ros2 import scan_fields  # noqa: E402


def _scan(ranges, angle_min, increment, range_min=0.05, range_max=10.0):
    m = LaserScan()
    m.angle_min, m.angle_increment = float(angle_min), float(increment)
    m.angle_max = float(angle_min + increment * (len(ranges) - 1))
    m.range_min, m.range_max = float(range_min), float(range_max)
    m.ranges = [float(r) for r in ranges]
    return laserscan_to_360(scan_fields(m))


def test_720_rays_take_every_second_beam():
    beams = np.arange(720) / 100.0 + 0.1  # beam k at -pi + k/2 degrees
    out = _scan(beams, -math.pi, math.radians(0.5))
    for i in (0, 45, 90, 180, 270, 359):
        k = ((i + 180) % 360) * 2  # our bearing i (CCW of forward) is -pi + k/2 degrees
        assert out[i] == pytest.approx(beams[k], abs=1e-6)


def test_270_degree_scanner_leaves_the_back_invalid():
    n = 541  # -135..+135 degrees at 0.5 degree, as common 2D LiDARs do
    beams = np.full(n, 2.0)
    beams[270] = 0.7  # straight ahead
    out = _scan(beams, math.radians(-135), math.radians(0.5))
    assert out[0] == pytest.approx(0.7, abs=1e-6)
    assert np.isfinite(out[:136]).all() and np.isfinite(out[225:]).all()  # 0..135 and 225..359 covered
    assert np.isnan(out[137:224]).all()  # the blind sector behind the robot fails closed


def test_reversed_increment_is_a_clockwise_scanner():
    beams = np.arange(360, dtype=float) / 100.0 + 0.5
    out = _scan(beams, math.pi, -math.radians(1))  # beam k at +pi - k degrees
    assert out[90] == pytest.approx(beams[90], abs=1e-6)  # +90 deg (left) is beam 90
    assert out[270] == pytest.approx(beams[270], abs=1e-6)  # -90 deg (right) is beam 270
    assert out[0] == pytest.approx(beams[180], abs=1e-6)


def test_sparse_scan_nearest_beam_and_gaps():
    beams = np.array([1.0, 2.0, 3.0, 4.0])  # four beams, 90 degrees apart, from forward
    out = _scan(beams, 0.0, math.radians(90))
    assert out[0] == 1.0 and out[44] == 1.0 and out[46] == 2.0 and out[90] == 2.0 and out[270] == 4.0


def test_nan_inf_and_range_limits_follow_rep_117():
    beams = np.full(360, 3.0)
    beams[180] = math.inf  # forward (beam 180 of a -pi scan): no return
    beams[181] = math.nan  # invalid
    beams[182] = -math.inf  # invalid
    beams[183] = 0.01  # below range_min: invalid
    beams[184] = 12.0  # beyond range_max: no return
    out = _scan(beams, -math.pi, math.radians(1))
    assert math.isinf(out[0]) and out[0] > 0
    assert np.isnan(out[1]) and np.isnan(out[2]) and np.isnan(out[3])
    assert math.isinf(out[4]) and out[5] == pytest.approx(3.0)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(8, 1440), start_deg=st.floats(-180, 180), clockwise=st.booleans(),
       fov_deg=st.floats(90, 360))
def test_every_ray_is_the_nearest_beam_or_invalid(n, start_deg, clockwise, fov_deg):
    inc = math.radians(fov_deg / n) * (-1 if clockwise else 1)
    beams = np.arange(n, dtype=float) * 0.001 + 1.0  # each beam's range names it
    out = _scan(beams, math.radians(start_deg), inc, range_max=100.0)
    start, step = float(np.float32(math.radians(start_deg))), abs(float(np.float32(inc)))  # as the message holds them
    angles = start + np.arange(n) * float(np.float32(inc))
    for i in range(360):
        gap = np.abs(np.remainder(math.radians(i) - angles + math.pi, 2 * math.pi) - math.pi)
        j = int(np.argmin(gap))
        if gap[j] < 0.45 * step:  # clearly within half an increment of beam j, and of no other
            assert out[i] == pytest.approx(beams[j], abs=1e-6), (i, j)
        elif gap[j] > 0.55 * step:  # no beam near this bearing: an invalid reading, never a guess
            assert np.isnan(out[i]), (i, gap[j], step)
