"""Writing a trial off the step's critical path: a sink's step writes, with their PNG encoding,
done in order by one worker thread while the next step runs (issue 22, P1).

``begin_trial`` stays synchronous (a claimed or finished trial must refuse at once); every later
call is queued, in order, and :meth:`DeferredSink.flush` waits for them. An error in the worker
(a lost claim, a full disk) is raised again in the caller's thread at its next call or at the
flush, never lost.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Any

from navguard.log import StepRecord, TrialConfig, TrialSink


class DeferredSink:
    """A :class:`~navguard.log.TrialSink` whose step writes run on a worker thread, in order.

    ``append_step`` takes the images as a function (``images()``: the PNG bytes), called on the
    worker, so the encoding is off the step's path too."""

    def __init__(self, inner: TrialSink) -> None:
        self.inner = inner
        self._jobs: queue.Queue[Callable[[], Any] | None] = queue.Queue()  # None: stop
        self._error: BaseException | None = None
        self._worker: threading.Thread | None = None

    def _run(self) -> None:
        while True:
            job = self._jobs.get()
            try:
                if job is None:
                    return
                if self._error is None:  # after an error nothing more is written
                    job()
            except BaseException as exc:  # handed to the caller's thread (raise_pending)
                self._error = exc
            finally:
                self._jobs.task_done()

    def _submit(self, job: Callable[[], Any]) -> None:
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
        self._submit(lambda: self.inner.append_step(trial_id, record, pngs() if callable(pngs) else pngs))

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
