"""LiDAR polar image, encodings and sector minima."""

import base64
import io
import math

import numpy as np
from PIL import Image

from navguard.perception.encoding import data_url, png_bytes, to_base64_png
from navguard.perception.lidar_image import render_lidar_image
from navguard.perception.lidar_text import lidar_sector_minima_mm


def _dark(img: Image.Image) -> np.ndarray:
    a = np.asarray(img)
    return (a[..., 2] > 90) & (a[..., 0] < 60) & (a[..., 1] < 80)  # the dark-blue return dots


def test_wall_ahead_draws_in_upper_half():
    scan = np.full(360, math.inf)
    for i in list(range(0, 31)) + list(range(330, 360)):
        scan[i] = 1.0 / math.cos(math.radians(i))  # a wall 1 m ahead
    img = render_lidar_image(scan, 3.0, size=256)
    assert img.size == (256, 256) and img.mode == "RGB"
    ys, xs = np.nonzero(_dark(img))
    assert len(ys) > 0 and ys.max() < 128 - 20


def test_left_is_left():
    scan = np.full(360, math.inf)
    scan[85:96] = 1.0  # something on the left
    ys, xs = np.nonzero(_dark(render_lidar_image(scan, 2.0)))
    assert xs.max() < 128 - 20 and abs(ys.mean() - 128) < 10


def test_no_returns_and_nan_draw_no_points():
    scan = np.full(360, math.inf)
    scan[:10] = np.nan
    assert not _dark(render_lidar_image(scan, 3.0)).any()
    assert _dark(render_lidar_image(np.linspace(0.3, 2.5, 360), 3.0)).any()


def test_encodings_round_trip():
    arr = np.zeros((20, 30, 3), np.uint8)
    arr[5, 7] = (255, 0, 0)
    raw = png_bytes(arr)
    assert raw[:8] == b"\x89PNG\r\n\x1a\n"
    back = np.asarray(Image.open(io.BytesIO(base64.b64decode(to_base64_png(arr)))))
    assert np.array_equal(back, arr)
    url = data_url(Image.fromarray(arr))
    assert url.startswith("data:image/png;base64,")
    assert base64.b64decode(url.split(",", 1)[1]) == png_bytes(Image.fromarray(arr))


def test_sector_minima():
    scan = np.full(360, math.inf)
    scan[0] = 0.5
    scan[359] = 0.4
    scan[90] = 1.2
    scan[180:182] = np.nan
    s = lidar_sector_minima_mm(scan, 12)
    assert len(s) == 12
    assert s[0]["bearing_deg"] == 0 and s[0]["bearing_from_deg"] == -15 and s[0]["min_mm"] == 400.0
    assert s[3]["bearing_deg"] == 90 and s[3]["min_mm"] == 1200.0
    assert s[6]["min_mm"] is None and s[6]["invalid_rays"] == 2
    assert s[9]["bearing_deg"] == -90
    assert sum(1 for x in s if x["min_mm"] is not None) == 2  # rays 359 and 0 share the front sector


from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra.numpy import arrays  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 40), st.integers(1, 40), st.sampled_from([1, 3, 4]), st.integers(0, 9), st.data())
def test_the_fast_png_encoder_is_lossless_for_every_image(h, w, channels, level, data):
    """Issue 22 P1's encoder: whatever the pixels, PIL decodes exactly the array that was encoded."""
    import io

    from PIL import Image

    from navguard.perception.encoding import fast_png

    shape = (h, w) if channels == 1 else (h, w, channels)
    arr = data.draw(arrays(np.uint8, shape))
    with Image.open(io.BytesIO(fast_png(arr, compress_level=level))) as img:
        back = np.asarray(img)
    assert back.shape == arr.shape and np.array_equal(back, arr)


def test_a_stored_scan_draws_the_image_its_prompt_carried():
    """Readers draw a step's LiDAR image from ``scan_mm`` when none was stored (the brain was sent
    none): the pixels are those the step's prompt would have sent."""
    from navguard.perception.lidar_image import drawn_png
    from navguard.prompt.assemble import assemble_prompt
    from navguard.world.presets import make_scenario
    from navguard.world.sim import Simulator

    for world, seed in (("static", 0), ("mixed", 3), ("free", 7)):
        sim = Simulator(make_scenario(world, seed), camera=False)
        try:
            obs = sim.observe()
        finally:
            sim.close()
        prompt = assemble_prompt(obs, "find the can", {}, step=0, security_prefix=False)
        sent = np.asarray(Image.open(io.BytesIO(prompt.images["lidar"])))
        drawn = np.asarray(Image.open(io.BytesIO(drawn_png(obs.ranges_mm(), obs.lidar_max_range_m))))
        assert drawn.shape == sent.shape and (drawn != sent).any(axis=-1).mean() < 0.001
        assert _dark(Image.fromarray(drawn)).sum() > 100  # the returns are there


def test_deflate_writes_a_zlib_stream_at_every_level_and_refuses_others():
    """The PNG encoder's deflate (ISA-L's where installed, zlib otherwise) inflates back with zlib."""
    import zlib

    import pytest

    from navguard.perception.encoding import deflate

    data = bytes(range(256)) * 400 + b"\x00" * 50_000
    for level in range(10):
        assert zlib.decompress(deflate(data, level)) == data
    assert len(deflate(data, 1)) < len(data) // 10  # it compresses
    with pytest.raises(ValueError, match="0..9"):
        deflate(data, 10)
