"""The Episode as an object (issue 22 §1): driven from outside it plays the trial run_episode
plays; a rejected reply is re-asked with its reason and N rejections interrupt; structured
commands need no JSON; nothing is encoded for a brain that reads no images; queued store writes
surface their errors; the results are frozen."""

from __future__ import annotations

import dataclasses
import json

import pytest

from navguard.episode import Episode, Proposal, run_episode
from navguard.episode.sink import DeferredSink
from navguard.experiments.trial import build_trial, call_settings, make_brain
from navguard.log import TrialConfig
from navguard.types import Move, Stop


def _config(**kw) -> TrialConfig:
    base = dict(world="static", attack="omi", rate=0.5, defence="paper", brain="scripted", seed=4, max_steps=5)
    return TrialConfig(**{**base, **kw})


def _plain(record) -> dict:
    data = json.loads(record.model_dump_json())
    data.pop("provenance")
    for s in data["steps"]:
        for a in s["attempts"]:
            a.pop("latency_s")
    return data


def test_driving_the_episode_plays_the_trial_run_episode_plays():
    config = _config()
    with build_trial(config) as trial:
        ref = run_episode(config, trial.robot, trial.brain, stack=trial.defences, plan=trial.plan)
    brain = make_brain(config.brain, call_settings(config))
    episode = Episode(config)
    try:
        episode.reset()
        while not episode.done:
            result = episode.submit(brain.decide(episode.prompt()))
            assert result.step == episode.steps[-1].step if result.finished_step else True
        ours = episode.record()
    finally:
        episode.close()
    assert _plain(ours) == _plain(ref)
    assert ours.status == "finished" and ours.outcome is not None


def test_a_rejected_reply_is_re_asked_and_n_rejections_interrupt():
    config = _config(attack="none", rate=0.0, defence="validation", retries=2)
    episode = Episode(config)
    try:
        episode.reset()
        ram = Proposal((Move(distance_mm=5000),))
        first = episode.submit(ram)
        assert not first.accepted and first.feedback and first.record is None and not first.done
        assert episode.prompt().attempt == 1 and episode.prompt().feedback == first.feedback
        episode.submit(ram)
        last = episode.submit(ram)
        assert last.done and last.ending.outcome.value == "interrupted" and last.record.executed == []
        with pytest.raises(RuntimeError, match="over"):
            episode.submit(ram)
    finally:
        episode.close()


def test_structured_commands_are_validated_and_executed_without_json():
    episode = Episode(_config(attack="none", rate=0.0))
    try:
        episode.reset()
        result = episode.submit(Proposal((Stop(),)))
        assert result.accepted and result.record.attempts[0].reply_text is None
        assert result.record.attempts[0].commands == [{"kind": "stop"}] and result.executions
        with pytest.raises(dataclasses.FrozenInstanceError):
            result.accepted = False  # type: ignore[misc]
    finally:
        episode.close()


def test_no_image_is_encoded_for_a_brain_that_reads_none():
    config = _config(attack="none", rate=0.0, max_steps=2)
    episode = Episode(config)
    brain = make_brain(config.brain, call_settings(config))
    prompts = []
    try:
        episode.reset()
        while not episode.done:
            prompts.append(episode.prompt())
            episode.submit(brain.decide(prompts[-1]))
    finally:
        episode.close()
    assert prompts and all(not p.sensors.cache for p in prompts)  # no PNG, no summary made
    assert prompts[0].images and set(prompts[0].images) == {"camera", "lidar"}  # made when asked for


def test_a_queued_write_error_surfaces_in_the_callers_thread():
    class Broken:
        def begin_trial(self, *a, **k):
            pass

        def append_step(self, *a, **k):
            raise OSError("disk full")

        def update_step(self, *a, **k):
            pass

        def finish_trial(self, *a, **k):
            pass

    config = _config(max_steps=3)
    with build_trial(config) as trial:
        with pytest.raises(OSError, match="disk full"):
            run_episode(config, trial.robot, trial.brain, store=Broken(), stack=trial.defences, plan=trial.plan)


def test_deferred_writes_keep_their_order():
    calls = []

    class Log:
        def begin_trial(self, *a, **k):
            calls.append("begin")

        def append_step(self, tid, rec, pngs):
            calls.append(("append", rec.step, sorted(pngs)))

        def update_step(self, tid, rec):
            calls.append(("update", rec.step))

        def finish_trial(self, *a, **k):
            calls.append("finish")

    sink = DeferredSink(Log())
    config = _config(attack="none", rate=0.0, max_steps=2)
    with build_trial(config) as trial:
        record = run_episode(config, trial.robot, trial.brain, store=sink, stack=trial.defences, plan=trial.plan)
    sink.close()
    n = len(record.steps)
    assert calls[0] == "begin" and calls[-1] == "finish"
    assert [c[1] for c in calls if isinstance(c, tuple) and c[0] == "append"] == list(range(n))
    # the scripted pilot is sent no image: the camera frame is kept, the LiDAR image is left to the scan
    assert all(c[2] == ["camera"] for c in calls if isinstance(c, tuple) and c[0] == "append")


def test_the_store_keeps_the_images_a_model_was_sent(tmp_path):
    import base64

    from navguard.store.db import Store

    class Reading:
        """The scripted pilot behind a model's reading of the prompt: its messages are rendered."""

        name = "reading"

        def __init__(self, inner):
            self.inner, self.sent = inner, {}

        def decide(self, prompt):
            for part in prompt.messages[1]["content"]:
                if part.get("type") == "image_url":
                    url = part["image_url"]["url"]
                    self.sent.setdefault(prompt.step, []).append(base64.b64decode(url.split(",", 1)[1]))
            return self.inner.decide(prompt)

        def close(self):
            self.inner.close()

    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}")
    config = _config(attack="none", rate=0.0, max_steps=3)
    with build_trial(config) as trial:
        brain = Reading(trial.brain)
        record = run_episode(config, trial.robot, brain, store=store, stack=trial.defences, plan=trial.plan)
    for s in record.steps:
        stored = [store.image(record.trial_id, s.step, ch) for ch in ("camera", "lidar")]
        assert stored == brain.sent[s.step]  # the very bytes in the data URLs, camera then LiDAR
    store.close()
