"""Image encodings for prompts and artefacts: PNG bytes, base64, data URLs."""

from __future__ import annotations

import base64
import io
import struct
import zlib

import numpy as np
from PIL import Image


def _as_image(img: Image.Image | np.ndarray) -> Image.Image:
    if isinstance(img, Image.Image):
        return img
    arr = np.asarray(img)
    if arr.dtype != np.uint8:
        raise ValueError(f"image arrays must be uint8, got {arr.dtype}")
    if arr.ndim not in (2, 3):
        raise ValueError(f"image arrays must be (H, W) or (H, W, C), got {arr.shape}")
    return Image.fromarray(arr)


def _chunk(tag: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)


def fast_png(arr: np.ndarray, *, compress_level: int = 1) -> bytes:
    """An 8-bit RGB (or grey) array as PNG bytes: every row unfiltered, one zlib stream.

    Lossless like any PNG; on the camera frames here about four times as fast as PIL's encoder
    (which tries a filter per row) and no larger, because rendered frames have long flat runs."""
    a = np.ascontiguousarray(arr)
    h, w = a.shape[:2]
    channels = 1 if a.ndim == 2 else a.shape[2]
    colour = {1: 0, 3: 2, 4: 6}[channels]
    rows = np.empty((h, 1 + w * channels), np.uint8)
    rows[:, 0] = 0  # filter type None
    rows[:, 1:] = a.reshape(h, w * channels)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, colour, 0, 0, 0))
            + _chunk(b"IDAT", zlib.compress(rows.tobytes(), compress_level)) + _chunk(b"IEND", b""))


def png_bytes(img: Image.Image | np.ndarray, *, compress_level: int = 1) -> bytes:
    """The image as PNG bytes (lossless; zlib level 1: about twice as fast as 3, a little larger).
    A uint8 array of 1, 3 or 4 channels goes through :func:`fast_png`."""
    if isinstance(img, np.ndarray) and img.dtype == np.uint8 and (img.ndim == 2 or (img.ndim == 3
                                                                                 and img.shape[2] in (1, 3, 4))):
        return fast_png(img if img.ndim == 2 or img.shape[2] != 1 else img[:, :, 0], compress_level=compress_level)
    return pil_png(img, compress_level=compress_level)


def pil_png(img: Image.Image | np.ndarray, *, compress_level: int = 1) -> bytes:
    """The image as PIL's PNG encoder writes it (the bytes of prompts keyed by version 1 keys)."""
    buf = io.BytesIO()
    _as_image(img).save(buf, format="PNG", compress_level=compress_level)
    return buf.getvalue()


def to_base64_png(img: Image.Image | np.ndarray) -> str:
    """The image as base64-encoded PNG text (no data-URL prefix)."""
    return base64.b64encode(png_bytes(img)).decode("ascii")


def data_url(img: Image.Image | np.ndarray) -> str:
    """The image as a ``data:image/png;base64,...`` URL (what chat APIs accept)."""
    return "data:image/png;base64," + to_base64_png(img)
