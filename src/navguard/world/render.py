"""Offscreen rendering of the stitched front camera, with one GL context per process.

Creating a GL context and warming it up costs 0.3–0.5 s on a CPU renderer (llvmpipe),
which would dominate a sweep of short trials. The process therefore keeps one context
for its lifetime and every simulator reuses it; only the cheap per-model ``MjrContext``
(textures and meshes, ~10 ms) is made per simulator. Threads share the context under a
lock: each GL call runs inside ``as_current()``, which binds the context to the calling
thread and unbinds it afterwards. Both camera halves are drawn side by side into one
offscreen buffer and read back with a single ``mjr_readPixels``. The context is freed at
interpreter exit.

A closed camera keeps its ``MjrContext`` (40-50 ms to make on llvmpipe) in a small pool, keyed
by :func:`render_signature`: everything in the model but where its geoms stand. The next camera
on a model of the same signature (another seed of the same world: the can and the balls
elsewhere) takes it instead of making one; what a context holds (textures, materials, the
shapes' display lists, the offscreen buffer) is made from the parts of the model in the key.
"""

from __future__ import annotations

import atexit
import hashlib
import threading
from typing import Any

import numpy as np

from navguard.world._gl import configure_gl

configure_gl()
import mujoco  # noqa: E402  (MUJOCO_GL must be set first)

_lock = threading.RLock()
_context: Any = None  # mujoco picks the GLContext class at import time (MUJOCO_GL): untyped
_pool: dict[str, list[mujoco.MjrContext]] = {}
POOL_PER_SIGNATURE = 2
"""Spare render contexts kept per model signature (more are freed on close)."""
_POSITIONAL = frozenset({"geom_pos", "bvh_aabb", "bvh_nodeid"})
"""Model arrays that say where geoms stand (and the ray-cast tree over them): no render context reads them."""
_array_names: list[str] = []


def render_signature(model: mujoco.MjModel) -> str:
    """A digest of every array of ``model`` but the geoms' positions, and of its visual settings."""
    if not _array_names:
        _array_names.extend(k for k in sorted(dir(model)) if not k.startswith("_") and k not in _POSITIONAL
                            and isinstance(getattr(model, k), np.ndarray))
    h = hashlib.sha1()
    for name in _array_names:
        h.update(name.encode())
        h.update(np.ascontiguousarray(getattr(model, name)).tobytes())
    g, q = model.vis.global_, model.vis.quality
    h.update(repr((g.offwidth, g.offheight, q.shadowsize, q.offsamples, q.numslices, q.numstacks,
                   q.numquads)).encode())
    return h.hexdigest()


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
            with _context.as_current():
                for spares in _pool.values():
                    for mjr in spares:
                        mjr.free()
            _pool.clear()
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
        self.signature = render_signature(model)
        with _lock:
            spares = _pool.get(self.signature)
            self.mjr: mujoco.MjrContext | None = spares.pop() if spares else None
            if self.mjr is None:
                with _gl().as_current():
                    self.mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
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
        """Hand the model's render context to the pool, or free it when the pool has enough of its
        signature (the process's GL context stays for reuse)."""
        if self.mjr is not None:
            with _lock:
                spares = _pool.setdefault(self.signature, [])
                if len(spares) < POOL_PER_SIGNATURE:
                    spares.append(self.mjr)
                else:
                    with _gl().as_current():
                        self.mjr.free()
            self.mjr = None
