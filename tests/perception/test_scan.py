"""The one scan geometry (perception/scan.py): sectors agree whichever way they are named, and a
scan rotated by a turn and back is the same scan."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from navguard.perception.scan import ROBOT_RADIUS_M, rotate_scan, sector_indices, sector_minima_mm, travel_sector
from navguard.types import LIDAR_RAYS, Observation, Pose


def test_travel_sectors_by_name_and_sign_are_one():
    assert np.array_equal(travel_sector("forward", 30), travel_sector(1, 30))
    assert np.array_equal(travel_sector("backward", 30), travel_sector(-1, 30))
    assert np.array_equal(travel_sector("backward", 30), sector_indices(180, 30))
    assert set(travel_sector("forward", 30).tolist()) == set(range(31)) | set(range(330, 360))
    assert ROBOT_RADIUS_M == 0.09


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(0.05, 8.0), min_size=LIDAR_RAYS, max_size=LIDAR_RAYS), st.integers(-180, 180))
def test_whole_degree_rotation_is_reversible_and_keeps_minima(ranges, angle):
    obs = Observation(time_s=0.0, pose=Pose(x=0.0, y=0.0, theta=0.0), lidar_m=np.array(ranges))
    back = rotate_scan(rotate_scan(obs, angle), -angle)
    assert np.array_equal(back.lidar_m, obs.lidar_m)
    assert min(v for v in sector_minima_mm(obs.lidar_m).values() if v is not None) == \
        round(min(ranges) * 1000.0, 1)
