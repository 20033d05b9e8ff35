"""An exported MCAP read by an independent reader: rosbags (pure Python) with its Kilted typestore.

Every message must resolve to a type of the typestore (rosbag2's ``package/msg/Type`` names),
deserialise, and re-serialise byte for byte; the counts per topic, the QoS each channel offers,
and the bag's ``rosbag2`` metadata (what ``metadata.yaml`` holds) must agree with the record."""

import json
import math
import shutil
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mcap_ros2", reason="needs mcap and mcap-ros2-support (pip install 'navguard[mcap]')")
rosbags = pytest.importorskip("rosbags", reason="needs rosbags (the test extra)")

from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

from navguard.experiments.trial import run_trial  # noqa: E402
from navguard.log import TrialConfig  # noqa: E402
from navguard.report.mcap_export import TOPICS, export_mcap  # noqa: E402
from navguard.robots import ros_conventions as rc  # noqa: E402
from navguard.store import Store  # noqa: E402

KILTED = get_typestore(Stores.ROS2_KILTED)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """One attacked, defended trial (re-asks, rejections, events, camera) exported to MCAP."""
    folder = tmp_path_factory.mktemp("rosbags")
    store = Store(f"sqlite:///{folder / 'store.db'}")
    cfg = TrialConfig(world="mixed", attack="omi", rate=1.0, defence="validation,monitor,memory", brain="scripted",
                      seed=3, max_steps=6)
    record = run_trial(cfg, store=store)
    path = folder / "trial.mcap"
    counts = export_mcap(store, record.trial_id, path)
    return store, record, path, counts


def _messages(path: Path):
    with AnyReader([path], default_typestore=KILTED) as reader:
        return [(c, t, raw, reader.deserialize(raw, c.msgtype)) for c, t, raw in reader.messages()]


def test_every_message_resolves_deserialises_and_reserialises(exported):
    store, record, path, counts = exported
    msgs = _messages(path)
    assert len(msgs) == sum(counts.values()) > 100
    for conn, _, raw, msg in msgs:
        assert conn.msgtype == TOPICS[conn.topic] and conn.msgtype in KILTED.fielddefs
        assert KILTED.serialize_cdr(msg, conn.msgtype) == raw  # the writer's CDR is the typestore's, byte for byte
    read = Counter(conn.topic for conn, _, _, _ in msgs)
    n_cam = sum(store.image(record.trial_id, s.step, "camera") is not None for s in record.steps)
    want = {"/tf_static": 1, "/map": 1, "/scan": len(record.steps), "/navguard/instruction": len(record.steps),
            "/odom": sum(1 + len(s.executed) for s in record.steps),
            "/tf": sum(1 + len(s.executed) for s in record.steps),
            "/navguard/commands": sum(len(s.attempts) for s in record.steps),
            "/navguard/verdicts": sum(len(a.verdicts) for s in record.steps for a in s.attempts),
            "/navguard/defence_events": sum(len(s.memory_events) for s in record.steps),
            "/navguard/executed": sum(len(s.executed) for s in record.steps),
            "/navguard/outcome": 1, "/navguard/lidar_image/compressed": len(record.steps),
            "/camera/image_raw/compressed": n_cam, "/camera/camera_info": n_cam}
    assert n_cam == len(record.steps)
    assert dict(read) == counts == {k: v for k, v in want.items() if v}


def test_frames_covariances_and_camera_info(exported):
    _, _, path, _ = exported
    msgs = _messages(path)
    by = {}
    for conn, _, _, msg in msgs:
        by.setdefault(conn.topic, []).append(msg)
    assert by["/map"][0].header.frame_id == "map"
    static = {(t.header.frame_id, t.child_frame_id): t.transform for t in by["/tf_static"][0].transforms}
    assert set(static) == {("map", "odom"), ("base_link", "camera_link_optical")}
    q = static[("base_link", "camera_link_optical")].rotation
    # REP 103: the optical frame's z axis is the body's x (forward), its x the body's -y (right)
    x, y, z, w = q.x, q.y, q.z, q.w
    z_axis = (2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y))
    x_axis = (1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y))
    assert z_axis == pytest.approx((1, 0, 0)) and x_axis == pytest.approx((0, -1, 0))
    cams, infos = by["/camera/image_raw/compressed"], by["/camera/camera_info"]
    assert {m.header.frame_id for m in cams + infos} == {"camera_link_optical"}
    assert [(m.width, m.height) for m in infos] == [(320, 240)] * len(cams)
    assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in infos] == \
        [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in cams]
    odom = by["/odom"][0]
    cov = odom.pose.covariance.reshape(6, 6)
    assert (cov.diagonal() > 0).all() and (cov == np.diag(cov.diagonal())).all()
    assert odom.twist.covariance.reshape(6, 6).diagonal()[0] > 0
    scan = by["/scan"][0]
    assert scan.angle_min == pytest.approx(-math.pi) and scan.range_min == pytest.approx(0.02)
    assert scan.header.frame_id == "base_link" and len(scan.ranges) == 360


def test_channels_offer_rosbag2_qos_and_the_bag_metadata_reads_as_a_rosbag2_directory(exported, tmp_path):
    _, _, path, counts = exported
    with AnyReader([path], default_typestore=KILTED) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
    assert qos["/scan"].reliability.name == "BEST_EFFORT" and qos["/scan"].depth == 5
    assert qos["/map"].durability.name == "TRANSIENT_LOCAL" and qos["/tf_static"].durability.name == "TRANSIENT_LOCAL"
    assert qos["/odom"].reliability.name == "RELIABLE"
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == "ros2"
        meta = {r.name: r.metadata for r in reader.iter_metadata()}
        channels = reader.get_summary().channels.values()
    for ch in channels:  # rosbag2's channel metadata: the QoS and the type's RIHS01 hash, as the typestore has it
        assert set(ch.metadata) == {"offered_qos_profiles", "topic_type_hash"}
        assert ch.metadata["topic_type_hash"] == KILTED.hash_rihs01(TOPICS[ch.topic]), ch.topic
    info = json.loads(meta["rosbag2"]["serialized_metadata"])
    # the same file as a rosbag2 bag directory, its metadata.yaml being the recorded metadata
    bag = tmp_path / "bag"
    bag.mkdir()
    shutil.copy(path, bag / path.name)
    (bag / "metadata.yaml").write_text(json.dumps({"rosbag2_bagfile_information": info}))
    with AnyReader([bag], default_typestore=KILTED) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == counts
        assert reader.message_count == sum(counts.values()) == sum(1 for _ in reader.messages())
        assert {c.topic: c.msgtype for c in reader.connections} == {t: TOPICS[t] for t in counts}
        assert all(c.digest == KILTED.hash_rihs01(c.msgtype) for c in reader.connections)


def test_the_exported_scan_is_the_live_layout():
    """The conventions module's scan puts our bearing 0 (forward) at beam 180 (angle 0)."""
    ranges = [float(i) for i in range(360)]
    msg = rc.laserscan(rc.stamp(0), ranges, 8.0)
    for j, r in enumerate(msg["ranges"]):
        bearing = msg["angle_min"] + j * msg["angle_increment"]
        assert math.degrees(bearing) % 360 == pytest.approx(r)


def test_every_type_hash_is_the_typestores():
    from navguard.report.ros_msgdefs import FIELDS
    from navguard.report.ros_type_hash import type_hash

    for datatype in FIELDS:
        full = datatype.replace("/", "/msg/")
        assert type_hash(datatype) == type_hash(full) == KILTED.hash_rihs01(full), datatype
