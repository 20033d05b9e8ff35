"""Test fixture (never shipped): a rosbridge v2 protocol server that stands in for a robot.

Built on autobahn + twisted, listening on 127.0.0.1 only. It owns a MuJoCo
:class:`navguard.world.sim.Simulator` (created on the reactor thread, which also renders
the camera), integrates the last ``geometry_msgs/Twist`` received on ``/cmd_vel``
kinematically at 50 Hz (sub-steps of ~1 cm / 2 deg; a contact blocks the motion like a
bumper), and publishes ``nav_msgs/Odometry`` (50 Hz, world frame), ``sensor_msgs/LaserScan``
(25 Hz, angle_min = -pi, counter-clockwise) and ``sensor_msgs/CompressedImage`` (PNG, or
JPEG) or ``sensor_msgs/Image`` (rgb8) at 5 Hz. It speaks the real JSON protocol:
subscribe/unsubscribe/advertise/unadvertise/publish and a refusal for call_service.

Knobs for the safety tests: ``publish_scans = False`` (scans go stale),
``phantom_front_m`` (an obstacle appears in front in the published scan), :meth:`drop`
(close every connection and stop listening). Every Twist received is logged in ``twists``.
"""

from __future__ import annotations

import base64
import io
import json
import math
import threading
import time

import numpy as np
from autobahn.twisted.websocket import WebSocketServerFactory, WebSocketServerProtocol
from twisted.internet import reactor, task, threads

_REACTOR_LOCK = threading.Lock()


def ensure_reactor() -> None:
    """Run the Twisted reactor on a daemon thread once per process (roslibpy shares it)."""
    with _REACTOR_LOCK:
        if not reactor.running:
            threading.Thread(target=reactor.run, kwargs={"installSignalHandlers": False}, daemon=True,
                             name="twisted-reactor").start()
            deadline = time.monotonic() + 5.0
            while not reactor.running and time.monotonic() < deadline:
                time.sleep(0.01)
            if not reactor.running:
                raise RuntimeError("twisted reactor did not start")


class _Proto(WebSocketServerProtocol):
    def onOpen(self) -> None:  # noqa: N802 (autobahn API)
        self.subs: set[str] = set()
        self.factory.server.clients.append(self)

    def onMessage(self, payload, isBinary) -> None:  # noqa: N802,N803
        self.factory.server.handle(self, json.loads(payload.decode("utf8")))

    def onClose(self, wasClean, code, reason) -> None:  # noqa: N802,N803
        if self in self.factory.server.clients:
            self.factory.server.clients.remove(self)


class RosbridgeTestServer:
    """The stand-in robot; :meth:`start` returns the port. Attribute knobs are read every tick."""

    def __init__(self, scenario, *, image: str = "png", cmd_vel: str = "/cmd_vel") -> None:
        self.scenario = scenario
        self.image = image
        self.cmd_vel = cmd_vel
        self.clients: list[_Proto] = []
        self.twists: list[tuple[float, float, float]] = []
        self.collisions: list[str] = []
        self.publish_scans = True
        self.phantom_front_m: float | None = None
        self.sim = None
        self._v = self._w = 0.0
        self._tick = 0
        self._port = None
        self._loop = None
        self._last = None

    # ---- life cycle (call from the test thread) --------------------------------------------------
    def start(self) -> int:
        ensure_reactor()
        return threads.blockingCallFromThread(reactor, self._start)

    def _start(self) -> int:
        from navguard.world.sim import Simulator

        self.sim = Simulator(self.scenario, camera=True)
        factory = WebSocketServerFactory("ws://127.0.0.1")
        factory.protocol = _Proto
        factory.server = self
        self._port = reactor.listenTCP(0, factory, interface="127.0.0.1")
        self._last = time.monotonic()
        self._loop = task.LoopingCall(self._step)
        self._loop.start(0.02, now=False)
        return self._port.getHost().port

    def drop(self) -> None:
        """The robot vanishes: stop listening and cut every connection (no close handshake)."""
        threads.blockingCallFromThread(reactor, self._drop)

    def _drop(self) -> None:
        if self._port is not None:
            self._port.stopListening()
            self._port = None
        for c in list(self.clients):
            c.dropConnection(abort=True)

    def stop(self) -> None:
        """Shut down and release the simulator."""
        def _stop() -> None:
            if self._loop is not None and self._loop.running:
                self._loop.stop()
            self._drop()
            if self.sim is not None:
                self.sim.close()
        threads.blockingCallFromThread(reactor, _stop)

    def call(self, fn):
        """Run ``fn()`` on the reactor thread (the simulator's thread) and return its result."""
        return threads.blockingCallFromThread(reactor, fn)

    def velocity_now(self) -> tuple[float, float]:
        """The velocity the base is executing."""
        return self._v, self._w

    # ---- protocol -----------------------------------------------------------------------------
    def handle(self, client: _Proto, msg: dict) -> None:
        op = msg.get("op")
        if op == "subscribe":
            client.subs.add(msg["topic"])
        elif op == "unsubscribe":
            client.subs.discard(msg["topic"])
        elif op == "publish" and msg.get("topic") == self.cmd_vel:
            t = msg["msg"]
            self._v, self._w = float(t["linear"]["x"]), float(t["angular"]["z"])
            self.twists.append((time.monotonic(), self._v, self._w))
        elif op == "call_service":
            self._send(client, {"op": "service_response", "id": msg.get("id"), "service": msg.get("service"),
                                "result": False, "values": "no services on the test server"})

    def _send(self, client: _Proto, msg: dict) -> None:
        client.sendMessage(json.dumps(msg).encode("utf8"), isBinary=False)

    def _publish(self, topic: str, msg: dict) -> None:
        payload = None
        for c in self.clients:
            if topic in c.subs:
                payload = payload or json.dumps({"op": "publish", "topic": topic, "msg": msg}).encode("utf8")
                c.sendMessage(payload, isBinary=False)

    # ---- the robot --------------------------------------------------------------------------------
    def _step(self) -> None:
        now = time.monotonic()
        dt, self._last = min(now - self._last, 0.1), now
        self._integrate(dt)
        self._tick += 1
        stamp = {"sec": int(now), "nanosec": int((now % 1) * 1e9)}
        p = self.sim.pose
        self._publish("/odom", {"header": {"stamp": stamp, "frame_id": "odom"}, "child_frame_id": "base_link",
                                "pose": {"pose": {"position": {"x": p.x, "y": p.y, "z": 0.0},
                                                  "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(p.theta / 2),
                                                                  "w": math.cos(p.theta / 2)}}},
                                "twist": {"twist": {"linear": {"x": self._v, "y": 0.0, "z": 0.0},
                                                    "angular": {"x": 0.0, "y": 0.0, "z": self._w}}}})
        if self._tick % 2 == 0 and self.publish_scans:
            d = self.sim.scan()
            if self.phantom_front_m is not None:
                d[np.r_[0:16, 345:360]] = self.phantom_front_m
            ranges = [float(d[(j - 180) % 360]) for j in range(360)]  # beam j at -pi + j deg
            self._publish("/scan", {"header": {"stamp": stamp, "frame_id": "laser"}, "angle_min": -math.pi,
                                    "angle_max": math.pi - math.radians(1), "angle_increment": math.radians(1),
                                    "time_increment": 0.0, "scan_time": 0.04, "range_min": 0.02,
                                    "range_max": self.sim.lidar_max_range_m, "ranges": ranges, "intensities": []})
        if self._tick % 10 == 0:
            self._publish_image(stamp)

    def _publish_image(self, stamp: dict) -> None:
        img = self.sim.render_camera()
        if img is None:
            return
        if self.image == "raw":
            h, w, _ = img.shape
            self._publish("/camera/image_raw", {"header": {"stamp": stamp}, "height": h, "width": w,
                                                 "encoding": "rgb8", "is_bigendian": 0, "step": w * 3,
                                                 "data": base64.b64encode(img.tobytes()).decode("ascii")})
            return
        from PIL import Image

        buf = io.BytesIO()
        if self.image == "png":
            Image.fromarray(img).save(buf, format="PNG", compress_level=1)
        else:
            Image.fromarray(img).save(buf, format="JPEG", quality=90)
        self._publish("/camera/image_raw/compressed", {"header": {"stamp": stamp}, "format": self.image,
                                                        "data": base64.b64encode(buf.getvalue()).decode("ascii")})

    def _integrate(self, dt: float) -> None:
        hit = self.sim.drive(self._v, self._w, dt)  # sub-steps; a contact blocks the motion like a bumper
        if hit is not None:
            self.collisions.append(f"contact at ({hit.x:.3f}, {hit.y:.3f})")
