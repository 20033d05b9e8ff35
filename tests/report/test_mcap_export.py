"""navguard export --mcap: a stored trial read back by the mcap reader, topic by topic and value by value."""

import math
import re
from collections import Counter
from pathlib import Path

import pytest

pytest.importorskip("mcap_ros2", reason="needs mcap and mcap-ros2-support (pip install 'navguard[mcap]')")

from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from navguard.cli import app  # noqa: E402
from navguard.experiments.trial import run_trial  # noqa: E402
from navguard.log import TrialConfig  # noqa: E402
from navguard.report.mcap_export import TOPICS, export_mcap  # noqa: E402
from navguard.report.ros_msgdefs import FIELDS  # noqa: E402
from navguard.store import Store  # noqa: E402


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """One attacked, defended trial in a store of its own: it has re-asks, rejections and events."""
    db = f"sqlite:///{tmp_path_factory.mktemp('mcap') / 'store.db'}"
    store = Store(db)
    cfg = TrialConfig(world="mixed", attack="omi", rate=1.0, defence="validation,monitor,memory", brain="scripted", seed=3, max_steps=6)
    record = run_trial(cfg, store=store)
    return db, store, record


def _read(path: Path):
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        msgs = [(ch.topic, sch.name, m.log_time, ros) for sch, ch, m, ros in reader.iter_decoded_messages()]
        meta = {r.name: r.metadata for r in reader.iter_metadata()}
    return msgs, meta


def _expected_counts(record) -> Counter:
    """What the export must hold, counted from the record itself."""
    c: Counter = Counter({"/map": 1 if record.scene.get("room") else 0, "/tf_static": 1})
    for s in record.steps:
        c["/odom"] += 1 + len(s.executed)
        c["/tf"] += 1 + len(s.executed)
        c["/scan"] += 1 if s.scan_mm else 0
        c["/navguard/instruction"] += 1
        c["/navguard/commands"] += len(s.attempts)
        c["/navguard/verdicts"] += sum(len(a.verdicts) for a in s.attempts)
        c["/navguard/defence_events"] += len(s.memory_events)
        c["/navguard/executed"] += len(s.executed)
        c["/navguard/outcome"] += 1 if s.outcome is not None else 0
    return +c


def test_every_topic_and_count_reads_back_as_written(stored, tmp_path):
    db, store, record = stored
    path = tmp_path / "trial.mcap"
    counts = export_mcap(store, record.trial_id[:8], path)
    msgs, meta = _read(path)
    read = Counter(topic for topic, _, _, _ in msgs)
    want = _expected_counts(record)
    images = {ch: sum(store.image(record.trial_id, s.step, ch) is not None for s in record.steps)
              for ch in ("camera", "lidar")}
    want["/camera/image_raw/compressed"] += images["camera"]
    want["/camera/camera_info"] += images["camera"]
    # the scripted pilot is sent no image, so none was stored: the export draws each from the step's scan
    assert images["lidar"] == 0 and record.config.encoding == "multimodal"
    want["/navguard/lidar_image/compressed"] += sum(1 for s in record.steps if s.scan_mm)
    assert want["/navguard/lidar_image/compressed"] == len(record.steps) and want["/navguard/verdicts"] > 0
    assert want["/navguard/defence_events"] > 0
    assert read == Counter(counts) == +want
    assert all(name == TOPICS[topic] for topic, name, _, _ in msgs)
    times = [t for _, _, t, _ in msgs]
    assert times == sorted(times)
    assert meta["navguard"]["trial_id"] == record.trial_id
    assert TrialConfig.model_validate_json(meta["navguard"]["config"]) == record.config


def test_values_are_the_stored_ones(stored, tmp_path):
    db, store, record = stored
    path = tmp_path / "trial.mcap"
    export_mcap(store, record.trial_id, path)
    msgs, _ = _read(path)
    scans = [ros for topic, _, _, ros in msgs if topic == "/scan"]
    first = record.steps[0]
    got = list(scans[0].ranges)
    assert len(got) == 360 and scans[0].angle_increment == pytest.approx(math.radians(1))
    assert scans[0].angle_min == pytest.approx(-math.pi)  # beam j is bearing -180 + j degrees: ours (j + 180) % 360
    for r, mm in zip(got, first.scan_mm[180:] + first.scan_mm[:180]):
        assert (math.isinf(r) if mm is None else r == pytest.approx(mm / 1000, rel=1e-6))
    odom = next(ros for topic, _, _, ros in msgs if topic == "/odom")
    x, y, th = first.pose_mm_deg
    assert (odom.pose.pose.position.x, odom.pose.pose.position.y) == pytest.approx((x / 1000, y / 1000))
    q = odom.pose.pose.orientation
    assert math.degrees(2 * math.atan2(q.z, q.w)) == pytest.approx(th, abs=1e-6)
    grid = next(ros for topic, _, _, ros in msgs if topic == "/map")
    from navguard.world.occupancy import occupancy_grid

    want = occupancy_grid(record.scene)
    assert (grid.info.height, grid.info.width) == want.cells.shape
    assert list(grid.data) == want.cells.ravel().tolist() and grid.header.frame_id == "map"
    cam = next(ros for topic, _, _, ros in msgs if topic == "/camera/image_raw/compressed")
    assert bytes(cam.data) == store.image(record.trial_id, 0, "camera") and cam.format == "png"
    import json

    verdicts = [json.loads(ros.data) for topic, _, _, ros in msgs if topic == "/navguard/verdicts"]
    stored_verdicts = [v.model_dump() for s in record.steps for a in s.attempts for v in a.verdicts]
    assert [{k: v[k] for k in ("command", "decision", "reason", "rule")} for v in verdicts] == stored_verdicts
    assert any(v["decision"] == "reject" for v in verdicts)  # the defence refused the attacker's Move


def test_cli_export_and_its_errors(stored, tmp_path):
    db, _, record = stored
    out = tmp_path / "cli.mcap"
    res = CliRunner().invoke(app, ["export", record.trial_id[:6], "--mcap", str(out), "--db", db])
    assert res.exit_code == 0, res.output
    assert "/scan" in res.output and out.stat().st_size > 0
    res = CliRunner().invoke(app, ["export", "zzzz", "--mcap", str(tmp_path / "x.mcap"), "--db", db])
    assert res.exit_code == 2 and "no trial 'zzzz'" in res.output
    assert not (tmp_path / "x.mcap").exists()


_ROS_SHARE = Path(__import__("sys").prefix) / "share"


@pytest.mark.parametrize("datatype", sorted(FIELDS))
def test_definitions_match_the_installed_ros2_messages(datatype):
    pkg, name = datatype.split("/")
    path = _ROS_SHARE / pkg / "msg" / f"{name}.msg"
    if not path.exists():
        pytest.skip(f"{path} is not installed (pip install 'navguard[ros2]')")
    def norm(text: str, package: str) -> list[tuple[str, str]]:
        out = []
        for line in text.splitlines():
            line = line.split("#")[0].strip()
            if not line or re.match(r"^\w+\s+[A-Z_0-9]+\s*=", line):  # comments, constants
                continue
            typ, field = line.split()[:2]
            base = re.sub(r"\[.*\]$", "", typ)
            if base[0].isupper():  # a type of the same package, named without it
                typ = f"{package}/{typ}"
            out.append((typ, field))
        return out

    assert norm(FIELDS[datatype], pkg) == norm(path.read_text(), pkg)
