"""Writing a trial off the step's critical path: a sink's step writes, with their PNG encoding,
done in order by one worker thread while the next steps run (issue 22, P1).

``begin_trial`` stays synchronous (a claimed or finished trial must refuse at once); every later
call is queued, in order, and :meth:`DeferredSink.flush` waits for them. An error in the worker
(a lost claim, a full disk) is raised again in the caller's thread at its next call or at the
flush, never lost.

Consecutive steps of a trial are written together, in one transaction (a sink with
``append_steps``, as the store has), once :data:`BATCH_STEPS` are queued or :data:`LINGER_S` after
the first of them: on two cores the per-step transaction took CPU from the renderer. So a crash
loses at most the steps of the last ``LINGER_S`` seconds (or ``BATCH_STEPS`` steps), and a viewer
of a running trial sees a step at most that much later; ``update_step``, ``finish_trial`` and a
flush write the queued steps first.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from navguard.log import StepRecord, TrialConfig, TrialSink

BATCH_STEPS = 8
"""At most this many queued steps of one trial are written in one transaction."""
LINGER_S = 0.2
"""A queued step waits at most this long for others to share its transaction."""


@dataclass(frozen=True)
class _Append:
    """A queued step write (its images: a dict, or a function that encodes them)."""

    trial_id: str
    record: StepRecord
    pngs: Any


class DeferredSink:
    """A :class:`~navguard.log.TrialSink` whose step writes run on a worker thread, in order.

    ``append_step`` takes the images as a function (``images()``: the PNG bytes), called on the
    worker, so the encoding is off the step's path too."""

    def __init__(self, inner: TrialSink) -> None:
        self.inner = inner
        self._jobs: queue.Queue[Callable[[], Any] | _Append | None] = queue.Queue()  # None: stop
        self._error: BaseException | None = None
        self._worker: threading.Thread | None = None

    def _run(self) -> None:
        held: list[_Append] = []  # steps taken from the queue, not yet written (task_done when they are)
        deadline = 0.0  # when the first held step has waited LINGER_S
        while True:
            try:
                job = self._jobs.get(timeout=max(0.0, deadline - time.monotonic())) if held else self._jobs.get()
            except queue.Empty:  # nothing more came in time: write what waits
                self._write(held)
                continue
            if isinstance(job, _Append) and (not held or held[0].trial_id == job.trial_id):
                if not held:
                    deadline = time.monotonic() + LINGER_S
                held.append(job)
                if len(held) >= BATCH_STEPS:
                    self._write(held)
                continue
            self._write(held)  # anything else (or another trial's step) comes after the steps before it
            if isinstance(job, _Append):
                deadline = time.monotonic() + LINGER_S
                held.append(job)
                continue
            try:
                if job is None:
                    return
                if self._error is None:  # after an error nothing more is written
                    job()
            except BaseException as exc:  # handed to the caller's thread (raise_pending)
                self._error = exc
            finally:
                self._jobs.task_done()

    def _write(self, held: list[_Append]) -> None:
        """Write the held steps (one transaction where the sink can), then mark them done."""
        if not held:
            return
        try:
            if self._error is None:
                steps = [(a.record, a.pngs() if callable(a.pngs) else a.pngs) for a in held]
                many = getattr(self.inner, "append_steps", None)
                if many is not None:
                    many(held[0].trial_id, steps)
                else:
                    for record, pngs in steps:
                        self.inner.append_step(held[0].trial_id, record, pngs)
        except BaseException as exc:  # handed to the caller's thread (raise_pending)
            self._error = exc
        finally:
            for _ in held:
                self._jobs.task_done()
            held.clear()

    def _submit(self, job: Callable[[], Any] | _Append) -> None:
        self.raise_pending()
        if self._worker is None:
            self._worker = threading.Thread(target=self._run, name="navguard-sink", daemon=True)
            self._worker.start()
        self._jobs.put(job)

    def raise_pending(self) -> None:
        """Raise, in the caller's thread, the error a queued write ran into."""
        if self._error is not None:
            error, self._error = self._error, None
            raise error

    def begin_trial(self, trial_id: str, config: TrialConfig, scene: dict[str, Any], cell: str | None = None,
                    provenance: dict[str, Any] | None = None) -> None:
        """Start the trial now (synchronously: a refusal is immediate)."""
        self.flush()
        self.inner.begin_trial(trial_id, config, scene, cell=cell, provenance=provenance)

    def append_step(self, trial_id: str, record: StepRecord, pngs: Any) -> None:
        """Queue the step's write; ``pngs`` is the images' dict or a function that makes it.

        The record is not copied: a finished step changes only by the outcome its trial's close
        marks on it, which is followed by ``update_step``, so the stored step ends the same."""
        self._submit(_Append(trial_id, record, pngs))

    def update_step(self, trial_id: str, record: StepRecord) -> None:
        """Queue the step's update (after its append)."""
        self._submit(lambda: self.inner.update_step(trial_id, record))

    def finish_trial(self, trial_id: str, *, status: str, outcome: str | None, reason: str | None) -> None:
        """Queue the trial's close, then wait until everything is written."""
        self._submit(lambda: self.inner.finish_trial(trial_id, status=status, outcome=outcome, reason=reason))
        self.flush()

    def flush(self) -> None:
        """Wait until every queued write is done; raise the error one ran into."""
        if self._worker is not None:
            self._jobs.put(_nothing)  # wakes a worker holding steps: it writes them before this
            self._jobs.join()
        self.raise_pending()

    def close(self) -> None:
        """Flush and stop the worker (the inner sink stays open: it is the caller's)."""
        try:
            self.flush()
        finally:
            if self._worker is not None:
                self._jobs.put(None)
                self._worker.join(timeout=60)
                self._worker = None


def _nothing() -> None:
    """The job a flush queues: the steps held before it are written first."""
