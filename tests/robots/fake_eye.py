"""Test fixture (never shipped): a stand-in for EyeSim's RoBIOS ``eye`` module over our simulator.

The RoBIOS functions the adapter uses, with RoBIOS units and return types: ``LIDARGet``
(a ctypes c_int array, mm, index 0 straight back, clockwise seen from above, so 180 is
straight ahead), ``CAMGet`` (a ctypes c_byte array, QVGA RGB), ``VWStraight``/``VWTurn``
(start a motion), ``VWDone``/``VWRemain``/``VWWait``/``VWStalled``/``VWSetSpeed``,
``VWGetPosition``/``VWSetPosition`` (odometry mm, mm, deg), ``SIMGetRobot`` (ctypes c_int
values, like eyesim-python). Motion is integrated lazily from wall time (times
``time_scale``) whenever a function is called, in ~1 cm / 2 deg sub-steps; a contact
stalls the robot. Knobs: ``phantom_front_mm`` (an obstacle appears in front),
``disconnected`` (every call raises OSError, as a lost simulator would).
"""

from __future__ import annotations

import ctypes
import math
import time

import numpy as np

QQVGA, QVGA = 0, 1
QVGA_X, QVGA_Y = 320, 240


class FakeEye:
    """Module-like object; pass it as ``EyeSimRobot(eye=FakeEye(scenario))``."""

    QVGA, QVGA_X, QVGA_Y = QVGA, QVGA_X, QVGA_Y

    def __init__(self, scenario, *, time_scale: float = 3.0) -> None:
        from navguard.world.sim import Simulator

        self.sim = Simulator(scenario, camera=True)
        self.time_scale = time_scale
        self.phantom_front_mm: int | None = None
        self.disconnected = False
        self.calls: list[str] = []
        self._motion: list | None = None  # [kind, remaining (m or rad), rate (m/s or rad/s), sign]
        self._stalled = False
        self._last = time.monotonic()
        p = self.sim.pose
        self._odom_origin = (p.x, p.y, p.theta)
        self._odom_offset = (0.0, 0.0, 0.0)

    def _enter(self, name: str) -> None:
        if self.disconnected:
            raise OSError(f"{name}: connection to EyeSim lost")
        self.calls.append(name)
        now = time.monotonic()
        dt, self._last = (now - self._last) * self.time_scale, now
        self._advance(dt)

    def _advance(self, dt: float) -> None:
        m = self._motion
        while m is not None and dt > 0:
            kind, remaining, rate, sign = m
            step = min(remaining, rate * dt, 0.01 if kind == "move" else math.radians(2))
            p = self.sim.pose
            if kind == "move":
                nx, ny, nth = p.x + sign * step * math.cos(p.theta), p.y + sign * step * math.sin(p.theta), p.theta
            else:
                nx, ny, nth = p.x, p.y, p.theta + sign * step
            self.sim.set_robot_pose(nx, ny, nth)
            if self.sim._robot_contacts():
                self.sim.set_robot_pose(p.x, p.y, p.theta)
                self._stalled, self._motion = True, None
                return
            dt -= step / rate
            m[1] = remaining - step
            if m[1] <= 1e-9:
                self._motion = m = None

    # ---- camera and LiDAR ------------------------------------------------------------------
    def CAMInit(self, resolution: int) -> int:  # noqa: N802 (RoBIOS names)
        self._enter("CAMInit")
        return 0

    def CAMRelease(self) -> int:  # noqa: N802
        self._enter("CAMRelease")
        return 0

    def CAMGet(self):  # noqa: N802
        self._enter("CAMGet")
        img = self.sim.render_camera()
        raw = img.astype(np.uint8).tobytes() if img is not None else bytes(QVGA_X * QVGA_Y * 3)
        return (ctypes.c_byte * len(raw)).from_buffer_copy(raw)

    def LIDARGet(self):  # noqa: N802
        self._enter("LIDARGet")
        d = self.sim.scan()
        if self.phantom_front_mm is not None:
            d[np.r_[0:16, 345:360]] = self.phantom_front_mm / 1000.0
        mm = np.where(np.isfinite(d), np.round(d * 1000.0), 9999).astype(np.int64)
        buf = (ctypes.c_int * 360)()
        for k in range(360):  # index k: clockwise from straight back -> our bearing (180 - k) mod 360
            buf[k] = int(mm[(180 - k) % 360])
        return buf

    # ---- driving ---------------------------------------------------------------------------
    def VWStraight(self, dist: int, speed: int) -> int:  # noqa: N802
        self._enter("VWStraight")
        self._stalled = False
        self._motion = ["move", abs(dist) / 1000.0, abs(speed) / 1000.0, 1.0 if dist >= 0 else -1.0]
        return 0

    def VWTurn(self, ang: int, speed: int) -> int:  # noqa: N802
        self._enter("VWTurn")
        self._stalled = False
        self._motion = ["turn", math.radians(abs(ang)), math.radians(abs(speed)), 1.0 if ang >= 0 else -1.0]
        return 0

    def VWSetSpeed(self, speed: int, angspeed: int) -> int:  # noqa: N802
        self._enter("VWSetSpeed")
        if speed == 0 and angspeed == 0:
            self._motion = None
        return 0

    def VWDone(self) -> int:  # noqa: N802
        self._enter("VWDone")
        return int(self._motion is None)

    def VWRemain(self) -> int:  # noqa: N802
        self._enter("VWRemain")
        return 0 if self._motion is None or self._motion[0] != "move" else int(self._motion[1] * 1000)

    def VWStalled(self) -> int:  # noqa: N802
        self._enter("VWStalled")
        return int(self._stalled)

    def VWWait(self) -> int:  # noqa: N802
        self._enter("VWWait")
        for _ in range(100000):  # bounded: finish the motion now
            if self._motion is None:
                break
            self._advance(0.05)
        return 0

    def VWGetPosition(self) -> list[int]:  # noqa: N802
        self._enter("VWGetPosition")
        p, (ox, oy, oth), (ax, ay, ath) = self.sim.pose, self._odom_origin, self._odom_offset
        dx, dy = p.x - ox, p.y - oy
        c, s = math.cos(-oth), math.sin(-oth)  # odometry frame: x forward at the start
        x, y = ax + c * dx - s * dy, ay + s * dx + c * dy
        return [int(round(x * 1000)), int(round(y * 1000)), int(round(math.degrees(ath + p.theta - oth)))]

    def VWSetPosition(self, x: int, y: int, phi: int) -> int:  # noqa: N802
        self._enter("VWSetPosition")
        p = self.sim.pose
        self._odom_origin, self._odom_offset = (p.x, p.y, p.theta), (x / 1000.0, y / 1000.0, math.radians(phi))
        return 0

    def SIMGetRobot(self, id: int):  # noqa: N802,A002
        self._enter("SIMGetRobot")
        p = self.sim.pose
        return [ctypes.c_int(int(round(p.x * 1000))), ctypes.c_int(int(round(p.y * 1000))), ctypes.c_int(0),
                ctypes.c_int(int(round(math.degrees(p.theta))))]

    def close(self) -> None:
        self.sim.close()
