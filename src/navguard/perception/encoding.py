"""Image encodings for prompts and artefacts: PNG bytes, base64, data URLs."""

from __future__ import annotations

import base64
import io
import struct
import zlib
from types import ModuleType

import numpy as np
from PIL import Image

_isal: ModuleType | None
try:  # ISA-L's deflate: the same zlib stream, about five times as fast as zlib at level 1 on the frames here
    from isal import isal_zlib as _isal
except ImportError:  # pragma: no cover - a platform without its wheel: zlib writes the same format
    _isal = None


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


def deflate(data: bytes | memoryview, level: int = 1) -> bytes:
    """``data`` as one zlib stream: zlib ``level`` 0 (stored) to 9; levels 1 to 3 go to ISA-L's
    deflate at its levels 1 to 3 where the ``isal`` package is installed (any zlib reader inflates
    both; ISA-L's streams are a little larger)."""
    if not 0 <= level <= 9:
        raise ValueError(f"compression level must be 0..9, got {level}")
    if _isal is not None and 1 <= level <= 3:
        return bytes(_isal.compress(data, level))
    return zlib.compress(data, level)


def fast_png(arr: np.ndarray, *, compress_level: int = 1) -> bytes:
    """An 8-bit RGB (or grey) array as PNG bytes: every row unfiltered, one zlib stream (:func:`deflate`).

    Lossless like any PNG; on the camera frames here about twenty times as fast as PIL's encoder
    (which tries a filter per row, and deflates with zlib) and about as small, because rendered
    frames have long flat runs."""
    a = np.ascontiguousarray(arr)
    h, w = a.shape[:2]
    channels = 1 if a.ndim == 2 else a.shape[2]
    colour = {1: 0, 3: 2, 4: 6}[channels]
    rows = np.empty((h, 1 + w * channels), np.uint8)
    rows[:, 0] = 0  # filter type None
    rows[:, 1:] = a.reshape(h, w * channels)
    return (b"\x89PNG\r\n\x1a\n" + _chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, colour, 0, 0, 0))
            + _chunk(b"IDAT", deflate(rows.reshape(-1).data, compress_level)) + _chunk(b"IEND", b""))


def png_bytes(img: Image.Image | np.ndarray, *, compress_level: int = 1) -> bytes:
    """The image as PNG bytes (lossless; level 1: about twice as fast as 3, a little larger).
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
