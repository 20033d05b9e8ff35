"""One set of ROS 2 conventions, live and exported: what ``navguard ros2-sim`` publishes on real DDS
and what ``navguard export --mcap`` writes for a trial of the same world and seed agree field by field
(scan layout and ranges, frames, camera_info, static transforms, covariances, offered QoS)."""

import math
import time

import pytest

pytest.importorskip("rclpy", reason="needs ROS 2's rclpy (pip install 'navguard[ros2]')")
pytest.importorskip("mcap_ros2", reason="needs mcap and mcap-ros2-support (pip install 'navguard[mcap]')")
pytest.importorskip("rosbags", reason="needs rosbags (the test extra)")

from ros2_sim_proc import SimProcess  # noqa: E402

from navguard.robots.ros2 import NodeThread, qos_profile  # noqa: E402

WORLD, SEED = "static", 2
"""A world without moving parts: the live robot, standing at its start, sees what the trial's step 0 saw."""
TOPICS = {"/scan": ("sensor_msgs.msg", "LaserScan", "sensor_data"),
          "/camera/camera_info": ("sensor_msgs.msg", "CameraInfo", "sensor_data"),
          "/camera/image_raw/compressed": ("sensor_msgs.msg", "CompressedImage", "sensor_data"),
          "/odom": ("nav_msgs.msg", "Odometry", "reliable"),
          "/map": ("nav_msgs.msg", "OccupancyGrid", "latched")}
try:
    import tf2_msgs.msg  # noqa: F401 - ros2-sim publishes /tf and /tf_static only where it is installed

    TOPICS["/tf_static"] = ("tf2_msgs.msg", "TFMessage", "latched")
except ImportError:
    pass


@pytest.fixture(scope="module")
def live():
    """The first message of each topic from ros2-sim, and each topic's offered QoS as DDS reports it."""
    import importlib

    sim = SimProcess(world=WORLD, seed=SEED)
    ros = NodeThread("conventions_probe", domain_id=sim.domain)
    got: dict = {}
    try:
        for topic, (module, name, qos) in TOPICS.items():
            cls = getattr(importlib.import_module(module), name)
            ros.node.create_subscription(cls, topic, lambda m, t=topic: got.setdefault(t, m), qos_profile(qos))
        ros.start()
        deadline = time.monotonic() + 30
        while len(got) < len(TOPICS) and time.monotonic() < deadline:
            time.sleep(0.05)
        offered = {t: ros.node.get_publishers_info_by_topic(t)[0].qos_profile for t in TOPICS}
    finally:
        ros.close()
        sim.stop()
    assert set(got) == set(TOPICS), f"no message on {set(TOPICS) - set(got)}"
    return got, offered


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """A trial of the same world and seed exported to MCAP, read back with rosbags: first message per topic."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from navguard.experiments.trial import run_trial
    from navguard.log import TrialConfig
    from navguard.report.mcap_export import export_mcap
    from navguard.store import Store

    folder = tmp_path_factory.mktemp("conventions")
    store = Store(f"sqlite:///{folder / 'store.db'}")
    record = run_trial(TrialConfig(world=WORLD, seed=SEED, attack="none", rate=0.0, defence="none", brain="scripted",
                                   max_steps=1), store=store)
    path = folder / "t.mcap"
    export_mcap(store, record.trial_id, path)
    first: dict = {}
    qos: dict = {}
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_KILTED)) as reader:
        for conn, _, raw in reader.messages():
            first.setdefault(conn.topic, reader.deserialize(raw, conn.msgtype))
            qos[conn.topic] = conn.ext.offered_qos_profiles[0]
    return first, qos


def test_the_scan_is_one_convention_live_and_exported(live, exported):
    ls, xs = live[0]["/scan"], exported[0]["/scan"]
    for f in ("angle_min", "angle_max", "angle_increment", "time_increment", "range_min", "range_max"):
        assert getattr(xs, f) == pytest.approx(getattr(ls, f), abs=1e-6), f
    assert xs.header.frame_id == ls.header.frame_id == "base_link"
    assert ls.angle_min == pytest.approx(-math.pi) and ls.range_min == pytest.approx(0.02)
    assert len(xs.ranges) == len(ls.ranges) == 360 and len(xs.intensities) == len(ls.intensities) == 0
    for j, (a, b) in enumerate(zip(xs.ranges, ls.ranges)):  # the same rays, beam by beam
        assert (math.isinf(a) and math.isinf(b)) or a == pytest.approx(b, abs=2e-3), f"beam {j}: {a} vs {b}"


def test_frames_camera_info_and_covariances_agree(live, exported):
    lv, ex = live[0], exported[0]
    assert lv["/map"].header.frame_id == ex["/map"].header.frame_id == "map"
    li, xi = lv["/camera/camera_info"], ex["/camera/camera_info"]
    assert (li.width, li.height, li.header.frame_id) == (xi.width, xi.height, xi.header.frame_id) == \
        (320, 240, "camera_link_optical")
    assert list(li.k) == list(xi.k) and li.distortion_model == xi.distortion_model
    assert lv["/camera/image_raw/compressed"].header.frame_id == "camera_link_optical"
    assert list(lv["/odom"].pose.covariance) == pytest.approx(list(ex["/odom"].pose.covariance))
    assert list(lv["/odom"].twist.covariance) == pytest.approx(list(ex["/odom"].twist.covariance))
    assert min(lv["/odom"].pose.covariance[i * 7] for i in range(6)) > 0


def test_static_transforms_agree(live, exported):
    """map -> odom and base_link -> camera_link_optical, live on /tf_static (latched) and exported."""
    if "/tf_static" not in TOPICS:
        pytest.skip("tf2_msgs is not installed: ros2-sim publishes no /tf_static")
    lv, ex = live[0], exported[0]
    static = {}
    for name, msg in (("live", lv["/tf_static"]), ("export", ex["/tf_static"])):
        static[name] = {(t.header.frame_id, t.child_frame_id): (
            t.transform.translation.x, t.transform.translation.y, t.transform.translation.z,
            t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w)
            for t in msg.transforms}
    assert set(static["live"]) == set(static["export"]) == {("map", "odom"), ("base_link", "camera_link_optical")}
    for key, value in static["live"].items():
        assert static["export"][key] == pytest.approx(value)


def test_the_export_records_the_qos_the_live_publishers_offer(live, exported):
    offered, recorded = live[1], exported[1]
    for topic in TOPICS:
        o, r = offered[topic], recorded[topic]
        assert o.reliability.name.lower() == r.reliability.name.lower(), topic
        assert o.durability.name.lower() == r.durability.name.lower(), topic
    assert recorded["/scan"].reliability.name == "BEST_EFFORT" and recorded["/map"].durability.name == "TRANSIENT_LOCAL"


def test_the_live_static_transforms_are_built_from_the_conventions():
    """ros2-sim's /tf_static messages (built without tf2_msgs here) carry the conventions' fields."""
    from navguard.robots import ros_conventions as rc
    from navguard.robots.ros2_sim import _transform

    fields = rc.static_transforms({"sec": 3, "nanosec": 4})
    msgs = [_transform(t) for t in fields["transforms"]]
    assert [(m.header.frame_id, m.child_frame_id) for m in msgs] == [("map", "odom"), ("base_link", "camera_link_optical")]
    cam = msgs[1].transform
    assert (cam.translation.z, cam.rotation.x, cam.rotation.w) == pytest.approx((0.13, -0.5, 0.5))
    assert (msgs[0].header.stamp.sec, msgs[0].header.stamp.nanosec) == (3, 4)
