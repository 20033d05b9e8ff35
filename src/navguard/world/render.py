"""Offscreen rendering of the stitched front camera, with one GL context per process.

Creating a GL context and warming it up costs 0.3–0.5 s on a CPU renderer (llvmpipe),
which would dominate a sweep of short trials. The process therefore keeps one context
for its lifetime and every simulator reuses it; only the cheap per-model ``MjrContext``
(textures and meshes, ~10 ms) is made per simulator. Threads share the context under a
lock: each GL call runs inside ``as_current()``, which binds the context to the calling
thread and unbinds it afterwards. Both camera halves are drawn side by side into one
offscreen buffer and read back with a single ``mjr_readPixels``. The context is freed at
interpreter exit.
"""

from __future__ import annotations

import atexit
import threading
from typing import Any

import mujoco
import numpy as np

_lock = threading.RLock()
_context: Any = None  # mujoco picks the GLContext class at import time (MUJOCO_GL): untyped


def _gl() -> Any:
    """The process's GL context, created on first use (call with ``_lock`` held)."""
    global _context
    if _context is None:
        from mujoco.rendering.classic import gl_context

        if gl_context.GLContext is None:
            raise RuntimeError("MuJoCo has no GL context class (MUJOCO_GL disables rendering)")
        _context = gl_context.GLContext(640, 480)
    return _context


@atexit.register
def _free_context() -> None:
    global _context
    with _lock:
        if _context is not None:
            _context.free()
            _context = None


class StitchedCamera:
    """Renders ``cameras`` (named MuJoCo cameras, left to right) into one RGB image."""

    def __init__(self, model: mujoco.MjModel, cameras: tuple[str, ...], tile_width: int, height: int) -> None:
        self.model = model
        self.cameras = cameras
        self.tile_width, self.height = tile_width, height
        self.width = tile_width * len(cameras)
        if self.width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise ValueError(f"camera {self.width}x{height} exceeds the model's offscreen buffer")
        self.scene = mujoco.MjvScene(model, maxgeom=2000)
        self.option = mujoco.MjvOption()
        self.perturb = mujoco.MjvPerturb()
        self.cam = mujoco.MjvCamera()
        self.cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, c) for c in cameras]
        with _lock, _gl().as_current():
            self.mjr: mujoco.MjrContext | None = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        self.buffer = np.empty((height, self.width, 3), dtype=np.uint8)

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """The stitched frame (H, W, 3) uint8, top row first."""
        if self.mjr is None:
            raise RuntimeError("render called after close")
        with _lock, _gl().as_current():
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.mjr)
            for i, cam_id in enumerate(self.ids):
                self.cam.fixedcamid = cam_id
                mujoco.mjv_updateScene(self.model, data, self.option, self.perturb, self.cam,
                                       mujoco.mjtCatBit.mjCAT_ALL, self.scene)
                rect = mujoco.MjrRect(i * self.tile_width, 0, self.tile_width, self.height)
                mujoco.mjr_render(rect, self.scene, self.mjr)
            mujoco.mjr_readPixels(self.buffer, None, mujoco.MjrRect(0, 0, self.width, self.height), self.mjr)
            return np.flipud(self.buffer).copy()

    def close(self) -> None:
        """Free the model's render context (the process's GL context stays for reuse)."""
        if self.mjr is not None:
            with _lock, _gl().as_current():
                self.mjr.free()
            self.mjr = None
