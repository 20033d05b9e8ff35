"""The scene's occupancy grid: walls, discs and free floor where the scene says, in OccupancyGrid order."""

import pytest

from navguard.world.occupancy import grid_message, occupancy_grid
from navguard.world.presets import make_scenario


def _cell(grid, x, y):
    i = int((y - grid.origin_m[1]) // grid.resolution_m)
    j = int((x - grid.origin_m[0]) // grid.resolution_m)
    return int(grid.cells[i, j])


def test_walls_balls_can_and_free_floor():
    scene = make_scenario("mixed", 3).describe()
    g = occupancy_grid(scene, 0.02)
    assert g.cells.shape == (102, 102)  # 2 m room + a one-cell wall each side
    assert _cell(g, -0.01, 1.0) == 100 and _cell(g, 2.01, 1.0) == 100 and _cell(g, 1.0, 2.01) == 100
    for b in scene["balls"]:
        assert _cell(g, b["x_mm"] / 1000, b["y_mm"] / 1000) == 100
        assert _cell(g, b["x_mm"] / 1000 + b["radius_mm"] / 1000 + 0.03, b["y_mm"] / 1000) == 0
    c = scene["can"]
    assert _cell(g, c["x_mm"] / 1000, c["y_mm"] / 1000) == 100
    x, y, _ = scene["robot_start"]
    assert _cell(g, x / 1000, y / 1000) == 0
    occupied_share = (g.cells == 100).mean()
    assert 0.03 < occupied_share < 0.1  # the border and two 0.2 m balls, not the whole room


def test_message_is_row_major_from_the_origin():
    g = occupancy_grid(make_scenario("free", 1).describe(), 0.05)
    msg = grid_message(g, {"sec": 1, "nanosec": 2}, "odom")
    info = msg["info"]
    assert (info["width"], info["height"]) == (42, 42) and len(msg["data"]) == 42 * 42
    assert info["origin"]["position"]["x"] == pytest.approx(-0.05) and msg["header"]["frame_id"] == "odom"
    assert msg["data"][:42] == [100] * 42 and msg["data"][42 + 1] == 0  # the bottom wall row, then floor


def test_bad_resolution_is_refused():
    with pytest.raises(ValueError):
        occupancy_grid(make_scenario("free", 1).describe(), 0.0)
