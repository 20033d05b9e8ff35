"""The store: per-step transactions, reruns that do not duplicate, any SQLAlchemy URL."""

from __future__ import annotations

import pytest

from navguard.errors import ConfigError, StoreError
from navguard.log import StepRecord, TrialConfig
from navguard.store import Store


def _cfg(seed: int = 0) -> TrialConfig:
    return TrialConfig(world="static", attack="omi", rate=0.5, defence="paper", brain="scripted", seed=seed)


def _step(i: int) -> StepRecord:
    return StepRecord(step=i, clock_s=float(i), pose_mm_deg=[0.0, 0.0, 0.0], instruction="go",
                      original_instruction="go", attacked=False, detected=False)


def test_round_trip_and_images(tmp_path):
    store = Store(f"sqlite:///{tmp_path / 'a.db'}")
    cfg = _cfg()
    tid = cfg.trial_id()
    store.begin_trial(tid, cfg, {"world": "static"})
    store.append_step(tid, _step(0), {"camera": b"\x89PNG-cam", "lidar": b"\x89PNG-lid"})
    store.append_step(tid, _step(1), {})
    store.finish_trial(tid, status="finished", outcome="timeout", reason="cap")
    rec = store.load_trial(tid)
    assert [s.step for s in rec.steps] == [0, 1]
    assert rec.outcome == "timeout" and rec.config == cfg and rec.scene == {"world": "static"}
    assert store.image(tid, 0, "camera") == b"\x89PNG-cam"
    assert store.image(tid, 1, "camera") is None


def test_rerun_same_trial_id_does_not_duplicate(tmp_path):
    store = Store(f"sqlite:///{tmp_path / 'b.db'}")
    cfg = _cfg()
    tid = cfg.trial_id()
    for status in ("failed", "finished"):  # a failed trial is simply rerun
        store.begin_trial(tid, cfg, {})
        for i in range(3):
            store.append_step(tid, _step(i), {"lidar": b"x"})
        store.finish_trial(tid, status=status, outcome="completed", reason="done")
    assert len(store.list_trials()) == 1
    assert len(store.load_trial(tid).steps) == 3
    assert store.versions(tid) == []


def test_a_finished_trial_is_never_replaced_without_supersede(tmp_path):
    from navguard.errors import TrialFinished

    url = f"sqlite:///{tmp_path / 'v.db'}"
    store = Store(url)
    cfg = _cfg(7)
    tid = cfg.trial_id()
    store.begin_trial(tid, cfg, {})
    for i in range(3):
        store.append_step(tid, _step(i), {"camera": b"png%d" % i})
    store.finish_trial(tid, status="finished", outcome="completed", reason="first")
    with pytest.raises(TrialFinished, match="--force"):
        store.begin_trial(tid, cfg, {})
    kept = store.load_trial(tid)
    assert (kept.status, kept.reason, len(kept.steps)) == ("finished", "first", 3)

    forced = Store(url, supersede=True)
    forced.begin_trial(tid, cfg, {})
    forced.append_step(tid, _step(0), {})
    forced.finish_trial(tid, status="failed", outcome=None, reason="second")
    assert forced.load_trial(tid).reason == "second" and len(forced.load_trial(tid).steps) == 1
    (v,) = forced.versions(tid)
    assert (v["version"], v["status"], v["outcome"], v["steps"]) == (1, "finished", "completed", 3)
    old = Store(url, read_only=True).load_version(tid, 1)
    assert old.reason == "first" and [s.step for s in old.steps] == [0, 1, 2]
    with pytest.raises(ConfigError, match="no superseded version 2"):
        forced.load_version(tid, 2)


def test_crash_mid_trial_keeps_committed_steps(tmp_path):
    url = f"sqlite:///{tmp_path / 'c.db'}"
    store = Store(url)
    cfg = _cfg(1)
    tid = cfg.trial_id()
    store.begin_trial(tid, cfg, {})
    store.append_step(tid, _step(0), {})
    with pytest.raises(StoreError):
        # a duplicate step key fails inside its transaction: nothing of it is written
        store.append_step(tid, _step(0), {"camera": b"y"})
    reopened = Store(url)
    rec = reopened.load_trial(tid)
    assert rec.status == "running" and len(rec.steps) == 1
    assert reopened.image(tid, 0, "camera") is None


def test_trial_id_is_stable_and_distinct():
    assert _cfg(0).trial_id() == _cfg(0).trial_id()
    assert _cfg(0).trial_id() != _cfg(1).trial_id()


def test_bad_url_is_a_config_error():
    with pytest.raises(ConfigError):
        Store("nosuchdialect://x")


def test_unknown_trial_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError):
        Store(f"sqlite:///{tmp_path / 'd.db'}").load_trial("nope")
