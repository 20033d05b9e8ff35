"""The shared ROS 2 conventions without ROS: a scan survives the trip through a LaserScan and back
through the robot's own reader (for every scan), and covariances and QoS are well formed."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from navguard.robots import ros_conventions as rc
from navguard.robots.conversions import laserscan_to_360

RANGE_MAX = 8.0
ray = st.one_of(st.none(), st.floats(min_value=rc.SCAN_RANGE_MIN_M, max_value=RANGE_MAX))


@settings(max_examples=60, deadline=None)
@given(st.lists(ray, min_size=360, max_size=360))
def test_a_scan_round_trips_through_the_laserscan_and_the_robots_reader(scan):
    msg = rc.laserscan(rc.stamp(1_500_000_000), scan, RANGE_MAX)
    assert msg["angle_min"] == -math.pi and len(msg["ranges"]) == 360
    back = laserscan_to_360(msg)
    want = np.array([math.inf if r is None else r for r in scan])
    assert np.array_equal(back, want)  # no ray lost, moved or turned into an invalid reading


@given(st.integers(min_value=0, max_value=2**63 - 1))
def test_stamps_split_nanoseconds_exactly(ns):
    s = rc.stamp(ns)
    assert s["sec"] * 1_000_000_000 + s["nanosec"] == ns and 0 <= s["nanosec"] < 1_000_000_000


def test_covariances_are_diagonal_and_positive():
    for cov in (rc.POSE_COVARIANCE, rc.TWIST_COVARIANCE):
        m = np.array(cov).reshape(6, 6)
        assert (m == np.diag(np.diag(m))).all() and (np.diag(m) > 0).all()
    assert rc.POSE_COVARIANCE[0] == rc.PLANAR_VARIANCE and rc.POSE_COVARIANCE[14] == rc.UNMEASURED


def test_qos_and_topic_names():
    assert rc.camera_info_topic("/camera/image_raw") == "/camera/camera_info"
    assert rc.camera_info_topic("/robot/front/image_raw/") == "/robot/front/camera_info"
    assert rc.offered_qos("/scan")[0]["reliability"] == "best_effort"
    assert rc.offered_qos("/navguard/outcome")[0]["reliability"] == "reliable"  # any other topic
    assert rc.offered_qos("/tf_static")[0]["durability"] == "transient_local"
