"""Rates that ``navguard ros2-sim`` delivers to a subscriber, per topic, over real DDS (shared memory).

    .venv/bin/python benchmarks/ros2_rates.py [--seconds 5] [--world mixed]

Starts ros2-sim in its own process on a domain of its own, subscribes to odometry, scan and
both camera topics with sensor-data QoS, and prints messages per second and the largest gap
between two messages of each topic. Nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "SHM")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "robots"))

from ros2_sim_proc import SimProcess  # noqa: E402

from navguard.robots.ros2 import NodeThread, qos_profile  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--world", default="mixed")
    args = ap.parse_args()
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import CompressedImage, Image, LaserScan

    server = SimProcess(world=args.world, seed=3)
    ros = NodeThread("rates", domain_id=server.domain)
    seen: dict[str, list[float]] = {}
    for topic, cls in (("/odom", Odometry), ("/scan", LaserScan), ("/camera/image_raw", Image),
                       ("/camera/image_raw/compressed", CompressedImage)):
        seen[topic] = []
        ros.node.create_subscription(cls, topic, lambda _m, t=topic: seen[t].append(time.monotonic()),
                                     qos_profile("sensor_data"))
    ros.start()
    try:
        time.sleep(2.0)  # discovery
        for times in seen.values():
            times.clear()
        time.sleep(args.seconds)
    finally:
        ros.close()
        server.stop()
    for topic, times in seen.items():
        gaps = [b - a for a, b in zip(times, times[1:])]
        print(f"{topic:32s} {len(times) / args.seconds:6.1f} Hz, largest gap {max(gaps, default=0) * 1000:6.1f} ms")


if __name__ == "__main__":
    main()
