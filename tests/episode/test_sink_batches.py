"""The deferred sink writes consecutive steps of a trial together, in order, and never later than a
flush, an update or the trial's close; a sink without ``append_steps`` gets them one by one."""

from __future__ import annotations

import pytest

from navguard.episode.sink import BATCH_STEPS, DeferredSink
from navguard.log import StepRecord, TrialConfig


def _rec(i: int) -> StepRecord:
    return StepRecord(step=i, clock_s=float(i), pose_mm_deg=[0.0, 0.0, 0.0], instruction="x",
                      original_instruction="x", attacked=False, detected=False)


class Log:
    """A sink that logs what it is asked to write, with or without ``append_steps``."""

    def __init__(self, many: bool = True, fail_at: int | None = None) -> None:
        self.calls: list[tuple] = []
        self.fail_at = fail_at
        if many:
            self.append_steps = self._many

    def begin_trial(self, trial_id, config, scene, cell=None, provenance=None):
        self.calls.append(("begin", trial_id))

    def _many(self, trial_id, steps):
        if self.fail_at is not None and any(r.step == self.fail_at for r, _ in steps):
            raise OSError("disk full")
        self.calls.append(("many", trial_id, [r.step for r, _ in steps], [sorted(p) for _, p in steps]))

    def append_step(self, trial_id, record, pngs):
        self.calls.append(("one", trial_id, record.step))

    def update_step(self, trial_id, record):
        self.calls.append(("update", trial_id, record.step))

    def finish_trial(self, trial_id, *, status, outcome, reason):
        self.calls.append(("finish", trial_id))


def _config() -> TrialConfig:
    return TrialConfig(world="free", attack="none", rate=0.0, defence="none", brain="scripted", seed=1)


def test_steps_are_written_in_batches_in_order_and_a_flush_writes_what_waits():
    log = Log()
    sink = DeferredSink(log)
    sink.begin_trial("t", _config(), {})
    n = 2 * BATCH_STEPS + 3
    for i in range(n):
        sink.append_step("t", _rec(i), lambda: {"camera": b"png"})
    sink.flush()  # returns only when every queued step is written, whatever the linger
    batches = [c for c in log.calls if c[0] == "many"]
    assert [s for b in batches for s in b[2]] == list(range(n))
    assert all(1 <= len(b[2]) <= BATCH_STEPS for b in batches)
    assert all(p == ["camera"] for b in batches for p in b[3])  # the images were encoded on the worker
    sink.update_step("t", _rec(n - 1))
    sink.append_step("t", _rec(n), {})
    sink.finish_trial("t", status="finished", outcome="success", reason=None)
    assert log.calls[-3][0] == "update" and log.calls[-2][2] == [n] and log.calls[-1][0] == "finish"
    sink.close()


def test_a_sink_without_append_steps_gets_them_one_by_one():
    log = Log(many=False)
    sink = DeferredSink(log)
    sink.begin_trial("t", _config(), {})
    for i in range(5):
        sink.append_step("t", _rec(i), {})
    sink.update_step("t", _rec(4))
    sink.flush()
    assert log.calls[1:] == [("one", "t", i) for i in range(5)] + [("update", "t", 4)]
    sink.close()


def test_another_trials_step_is_not_written_in_the_same_batch():
    log = Log()
    sink = DeferredSink(log)
    for i in range(3):
        sink.append_step("a", _rec(i), {})
    sink.append_step("b", _rec(0), {})
    sink.flush()
    assert [(c[1], s) for c in log.calls for s in c[2]] == [("a", 0), ("a", 1), ("a", 2), ("b", 0)]
    sink.close()


def test_a_failed_batch_is_raised_in_the_caller_and_nothing_after_it_is_written():
    log = Log(fail_at=3)
    sink = DeferredSink(log)
    for i in range(6):
        sink.append_step("t", _rec(i), {})
    with pytest.raises(OSError, match="disk full"):
        sink.flush()
    written = [s for c in log.calls if c[0] == "many" for s in c[2]]
    assert 3 not in written and written == list(range(len(written)))
    sink.close()


def test_a_lone_step_is_written_without_a_flush():
    """A step that no other joins is written once it has waited LINGER_S (polled, with a 10 s bound)."""
    import time

    log = Log()
    sink = DeferredSink(log)
    sink.append_step("t", _rec(0), {})
    deadline = time.monotonic() + 10.0
    while not log.calls and time.monotonic() < deadline:
        time.sleep(0.01)
    assert log.calls and log.calls[0][2] == [0]
    sink.close()
