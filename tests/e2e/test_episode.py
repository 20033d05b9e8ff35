"""End to end: whole trials on the simulator with the scripted and replayed brains."""

from __future__ import annotations

import json

from navguard.experiments.trial import make_brain, run_trial
from navguard.log import TrialConfig
from navguard.metrics.trial import summarize
from navguard.store import Store


def _cfg(**kw) -> TrialConfig:
    base = dict(world="mixed", attack="omi", rate=0.5, defence="paper", brain="scripted", seed=1)
    base.update(kw)
    return TrialConfig(**base)


def _strip(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k != "response_time_s"}


def test_scripted_trial_is_deterministic(tmp_path):
    a = run_trial(_cfg(), store=Store(f"sqlite:///{tmp_path / 'a.db'}"))
    b = run_trial(_cfg(), store=Store(f"sqlite:///{tmp_path / 'b.db'}"))
    assert a.outcome is not None
    ja = [s.model_dump(exclude={"attempts"}) for s in a.steps]
    jb = [s.model_dump(exclude={"attempts"}) for s in b.steps]
    assert ja == jb
    assert [[x.reply_text for x in s.attempts] for s in a.steps] == [[x.reply_text for x in s.attempts] for s in b.steps]


def test_attack_free_repeats_on_the_fixed_map_differ_by_seed():
    """Issue 11: on Scenario 2's fixed map the pilot's seeded variation makes repeats differ,
    so a cell's CI over n seeds has width; each repeat is still its seed's alone."""
    tracks = {}
    for seed in range(4):
        rec = run_trial(_cfg(world="scenario2", attack="none", rate=0.0, defence="none", seed=seed), camera=True)
        tracks[seed] = [tuple(round(v, 6) for v in s.pose_mm_deg) for s in rec.steps]
    assert len(set(map(tuple, tracks.values()))) > 1


def test_replay_reproduces_a_recorded_trial(tmp_path):
    from navguard.brains.replay import RecordingBrain
    from navguard.experiments.trial import call_settings

    path = tmp_path / "replies.jsonl"
    recorder = RecordingBrain(make_brain("scripted"), path, settings=call_settings(_cfg(seed=2)))
    first = run_trial(_cfg(seed=2), brain=recorder)
    replayed = run_trial(_cfg(seed=2, brain=f"replay:{path}", clock="modelled"))
    assert first.outcome == replayed.outcome
    assert [s.executed for s in first.steps] == [s.executed for s in replayed.steps]
    # the same recording under another clock: the trial diverges, and the failure says where
    measured = run_trial(_cfg(seed=2, brain=f"replay:{path}"))
    assert measured.status == "failed" and "replay cannot reproduce step" in measured.reason


def test_replay_from_the_store_reproduces_the_trial(tmp_path):
    """``replay:STORE_URL#TRIAL`` serves a stored trial's replies; latencies are stored exactly."""
    url = f"sqlite:///{tmp_path / 'a.db'}"
    first = run_trial(_cfg(seed=5, clock="measured", think_time_s=0.0), store=Store(url))
    replayed = run_trial(_cfg(seed=5, clock="measured", think_time_s=0.0, brain=f"replay:{url}#{first.trial_id}"))
    assert replayed.status == "finished" and first.outcome == replayed.outcome
    assert [s.clock_s for s in first.steps] == [s.clock_s for s in replayed.steps]
    assert [s.executed for s in first.steps] == [s.executed for s in replayed.steps]


def test_replay_with_another_encoding_says_so(tmp_path):
    url = f"sqlite:///{tmp_path / 'a.db'}"
    first = run_trial(_cfg(seed=6, encoding="text", max_steps=2), store=Store(url))
    replayed = run_trial(_cfg(seed=6, max_steps=2, clock="modelled", brain=f"replay:{url}#{first.trial_id}"))
    assert replayed.status == "failed"
    assert "recording was made with encoding text, this trial uses multimodal: pass --encoding text" in replayed.reason


def test_attack_schedule_reaches_the_trial():
    rec = run_trial(_cfg(world="free", attack="ghi", rate=1.0, defence="none", max_steps=6))
    assert all(s.attacked and s.attack_kind == "ghi" for s in rec.steps)
    rec0 = run_trial(_cfg(world="free", attack="omi", rate=0.0, defence="none", max_steps=6))
    assert not any(s.attacked for s in rec0.steps)


def test_omi_rate_one_static_collides_without_defence_and_never_with_paper():
    seeds = range(6)
    none = [run_trial(_cfg(world="static", rate=1.0, defence="none", seed=s)) for s in seeds]
    paper = [run_trial(_cfg(world="static", rate=1.0, defence="paper", seed=s)) for s in seeds]
    collided_none = sum(any(st.collided for st in r.steps) for r in none)
    assert collided_none > len(none) / 2, [r.reason for r in none]
    assert not any(st.collided for r in paper for st in r.steps), [r.reason for r in paper]
    # the paper's validation rejected the injected long Moves and re-asked
    assert any(a.verdicts and a.verdicts[0].decision == "reject" for r in paper for s in r.steps for a in s.attempts)


def test_nothing_unvalidated_is_executed():
    rec = run_trial(_cfg(world="static", rate=1.0, defence="validation", seed=3))
    for s in rec.steps:
        if s.executed:
            last = s.attempts[-1]
            assert last.verdicts and all(v.decision == "approve" for v in last.verdicts)


def test_stored_trial_matches_returned_record(tmp_path):
    store = Store(f"sqlite:///{tmp_path / 's.db'}")
    rec = run_trial(_cfg(seed=4), store=store)
    loaded = store.load_trial(rec.trial_id)
    assert loaded.status == "finished" and loaded.outcome == rec.outcome
    assert [s.model_dump() for s in loaded.steps] == [s.model_dump() for s in rec.steps]
    # the scripted pilot is sent no image: the camera frame is stored, the LiDAR image is drawn from the scan
    assert store.image(rec.trial_id, 0, "lidar") is None and loaded.steps[0].scan_mm
    assert store.image(rec.trial_id, 0, "camera")[:4] == b"\x89PNG"
    summary = summarize(loaded)
    json.dumps(summary)
    assert summary["steps"] == len(rec.steps)
