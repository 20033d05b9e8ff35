"""The sweep runner: independent trials on a local process pool, threads, or a Dask cluster.

Each trial is a task with a stable id (``TrialConfig.trial_id``: a hash of its cell and
seed) and writes its own steps to the store, one transaction per step. ``resume`` skips
trials the store has as ``finished`` and reruns the rest (a rerun replaces any partial
record of the same id, so nothing is lost or doubled). A trial that raises is recorded
as ``failed`` with its reason and the sweep goes on.

Executors:

- ``local``   — a process pool of ``workers`` (spawned processes; 1 = in this process);
- ``threads`` — ``concurrency`` threads, for brains that wait on a network server (the
                brain's own client backs off on 429/5xx); simulation stays cheap next to it;
- ``dask``    — ``distributed``: an existing scheduler (``scheduler="tcp://host:8786"``)
                or a LocalCluster of ``workers`` processes bound to 127.0.0.1.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from navguard.errors import ClaimLost, ConfigError, StoreError, TrialClaimed, TrialFinished
from navguard.log import TrialConfig
from navguard.store.db import LEASE_S, Store, safe_url

Task = tuple[str, TrialConfig]
"""One trial to run: (grid cell name, the trial's configuration)."""

PARENT_POLL_S = 1.0
"""How often a pool worker checks that the sweep process that started it is still there."""


def _watch_parent(parent_pid: int) -> None:
    """Pool-worker initializer: exit as soon as the sweep process is gone (kill -9 of its PID),
    instead of finishing trials nobody will collect and then blocking forever."""
    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL_S)
            if os.getppid() != parent_pid:
                os._exit(3)  # the parent is gone: its claims lapse, a --resume reruns the trial

    threading.Thread(target=watch, daemon=True, name="navguard-parent-watch").start()


class _Heartbeat:
    """Renews a running trial's claim every LEASE_S / 3 seconds until stopped."""

    def __init__(self, store: Store, trial_id: str) -> None:
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(store, trial_id), daemon=True,
                                        name="navguard-lease")
        self._thread.start()

    def _run(self, store: Store, trial_id: str) -> None:
        while not self._stop.wait(LEASE_S / 3):
            if store.status_of(trial_id) != "running":
                continue  # not begun yet (or done): nothing to renew
            try:
                store.renew(trial_id)
            except ClaimLost:
                return  # the trial's own next write raises ClaimLost and ends it; nothing to renew

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)


@dataclass(frozen=True)
class TaskResult:
    """What a worker reports back about one trial (the full record is in the store)."""

    trial_id: str
    cell: str
    seed: int
    status: str
    outcome: str | None
    reason: str | None
    skipped: bool = False


def run_task(db_url: str, cell: str, config_json: str, record: str | None = None,
             force: bool = False) -> TaskResult:
    """Run one trial in this process and store it; a raising trial is stored as failed.
    ``record`` appends the trial's model replies to a JSONL recording; ``force`` reruns a
    finished trial, keeping the old record as a superseded version (without it a finished
    trial is left as it is and reported as skipped)."""
    from navguard.experiments.trial import run_trial

    config = TrialConfig.model_validate_json(config_json)
    store = Store(db_url, supersede=force)
    beat = _Heartbeat(store, config.trial_id())
    try:
        done = run_trial(config, store=store, cell=cell, record=record)
        return TaskResult(done.trial_id, cell, config.seed, done.status, done.outcome, done.reason)
    except (TrialClaimed, ClaimLost) as exc:  # another live process owns the trial: leave it to it
        return TaskResult(config.trial_id(), cell, config.seed, "claimed", None, str(exc))
    except TrialFinished:  # finished meanwhile (another sweep): it stays as it is
        row = store.list_trials(trial_id=config.trial_id())[0]
        return TaskResult(config.trial_id(), cell, config.seed, "finished", row["outcome"], row["reason"],
                          skipped=True)
    except StoreError:  # the store takes no more (a full disk): the sweep stops; --resume reruns this trial
        raise
    except Exception as exc:  # recorded with its reason; the sweep goes on
        reason = f"{type(exc).__name__}: {exc}"
        tb = traceback.format_exc(limit=3)
        if store.status_of(config.trial_id()) is None:
            store.begin_trial(config.trial_id(), config, {}, cell=cell)
        store.finish_trial(config.trial_id(), status="failed", outcome=None, reason=f"{reason}\n{tb}")
        return TaskResult(config.trial_id(), cell, config.seed, "failed", None, reason)
    finally:
        beat.stop()
        store.close()


@dataclass
class SweepRun:
    """Counts of a sweep in progress or done."""

    total: int
    results: list[TaskResult] = field(default_factory=list)

    @property
    def failed(self) -> int:
        """Trials that ended as failed (run errors), or that another live process still owns."""
        return sum(r.status in ("failed", "claimed") for r in self.results)

def pending_tasks(tasks: list[tuple[str, TrialConfig]], store: Store,
                  resume: bool) -> tuple[list[Task], list[TaskResult], list[Task]]:
    """Split tasks into (to run, skipped as finished, deferred): with ``resume``, a finished
    trial is skipped, one still running under a live owner (an orphan of a killed sweep, or
    another sweep) is deferred, and a stale or failed one is rerun from scratch."""
    todo: list[Task] = []
    skipped: list[TaskResult] = []
    deferred: list[Task] = []
    for cell, cfg in tasks:
        tid = cfg.trial_id()
        state = store.claim_state(tid) if resume else None
        if state == "finished":
            row = store.list_trials(trial_id=tid)[0]
            skipped.append(TaskResult(tid, cell, cfg.seed, "finished", row["outcome"], row["reason"], skipped=True))
        elif state == "live":
            deferred.append((cell, cfg))
        else:
            todo.append((cell, cfg))
    return todo, skipped, deferred


def _settle_deferred(deferred: list[Task], store: Store, wait_s: float) -> tuple[list[Task], list[TaskResult]]:
    """Wait (at most ``wait_s``) for deferred trials' owners: a finished one is skipped, a stale
    one is run here, one still live at the end is reported as claimed."""
    todo: list[Task] = []
    done: list[TaskResult] = []
    deadline = time.monotonic() + wait_s
    while deferred:
        ready, finished, deferred = pending_tasks(deferred, store, resume=True)
        todo += ready
        done += finished
        if deferred and time.monotonic() >= deadline:
            done += [TaskResult(c.trial_id(), cell, c.seed, "claimed", None, "still run by another live process")
                     for cell, c in deferred]
            break
        if deferred:
            time.sleep(0.5)
    return todo, done


def finished_among(tasks: list[tuple[str, TrialConfig]], store: Store) -> list[str]:
    """The ids of ``tasks`` the store already has as finished."""
    return [cfg.trial_id() for _, cfg in tasks if store.status_of(cfg.trial_id()) == "finished"]


def refuse_finished(tasks: list[tuple[str, TrialConfig]], store: Store) -> None:
    """ConfigError (one line naming --resume and --force) when a sweep without either would
    rerun trials the store has finished."""
    done = finished_among(tasks, store)
    if done:
        raise TrialFinished(f"{len(done)} of the sweep's {len(tasks)} trials are already finished in "
                            f"{safe_url(store.url)} (e.g. trial {done[0]}): pass --resume to keep them and run "
                            "the rest, or --force to rerun them (the finished records are kept as superseded "
                            "versions)")


def _iter_local(db_url: str, todo: list[Task], workers: int, record: str | None,
                force: bool = False) -> Iterator[TaskResult]:
    if workers <= 1:
        for cell, cfg in todo:
            yield run_task(db_url, cell, cfg.model_dump_json(), record, force)
        return
    ctx = multiprocessing.get_context("spawn")  # no GL context or SQLite handle crosses a fork
    with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_watch_parent,
                                initargs=(os.getpid(),)) as pool:
        futures = [pool.submit(run_task, db_url, cell, cfg.model_dump_json(), record, force) for cell, cfg in todo]
        for fut in cf.as_completed(futures):
            yield fut.result()


def _iter_threads(db_url: str, todo: list[Task], concurrency: int, record: str | None,
                  force: bool = False) -> Iterator[TaskResult]:
    with cf.ThreadPoolExecutor(max_workers=max(1, concurrency)) as pool:
        futures = [pool.submit(run_task, db_url, cell, cfg.model_dump_json(), record, force) for cell, cfg in todo]
        for fut in cf.as_completed(futures):
            yield fut.result()


def _iter_dask(db_url: str, todo: list[Task], workers: int, scheduler: str | None,
               record: str | None, force: bool = False) -> Iterator[TaskResult]:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as exc:
        raise ConfigError("--executor dask needs the 'distributed' package: pip install 'navguard[dask]'") from exc
    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(host="127.0.0.1", n_workers=max(1, workers), threads_per_worker=1,
                               processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = [client.submit(run_task, db_url, cell, cfg.model_dump_json(), record, force, pure=False)
                   for cell, cfg in todo]
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _one_robot_at_a_time(tasks: list[tuple[str, TrialConfig]], executor: str, workers: int) -> None:
    """A real robot (anything but the simulator) is one machine: its trials cannot run side by side."""
    from navguard.robots import ROBOTS

    real = sorted({c.robot for _, c in tasks if ROBOTS.resolve(c.robot)[0] != "sim"})
    if real and (executor != "local" or workers != 1):
        raise ConfigError(f"robot {real[0]!r} is one robot: run its trials one at a time "
                          "(--executor local --workers 1)")


def run_sweep(tasks: list[tuple[str, TrialConfig]], db_url: str, *, executor: str = "local", workers: int = 1,
              concurrency: int = 8, scheduler: str | None = None, resume: bool = False,
              on_result: Callable[[TaskResult], None] | None = None, record: str | None = None,
              force: bool = False) -> SweepRun:
    """Run every task (with ``resume``: skipping finished ones, waiting for trials another live
    process is running, rerunning the rest) and return the counts.

    Without ``resume`` a finished trial is never rerun silently: the sweep is refused with one
    line (TrialFinished) unless ``force``, which reruns it and keeps the old record as a
    superseded version."""
    store = Store(db_url)
    try:
        if not resume and not force:
            refuse_finished(tasks, store)
        todo, skipped, deferred = pending_tasks(tasks, store, resume)
    finally:
        store.close()
    run = SweepRun(total=len(tasks))
    for r in skipped:
        run.results.append(r)
        if on_result:
            on_result(r)
    if executor not in ("local", "threads", "dask"):
        raise ConfigError(f"unknown executor {executor!r}; known: local, threads, dask")
    _one_robot_at_a_time(tasks, executor, workers)
    rounds = 0
    while todo or deferred:
        if executor == "local":
            stream = _iter_local(db_url, todo, workers, record, force)
        elif executor == "threads":
            stream = _iter_threads(db_url, todo, concurrency, record, force)
        else:
            stream = _iter_dask(db_url, todo, workers, scheduler, record, force)
        for result in stream:
            run.results.append(result)
            if on_result:
                on_result(result)
        todo = []
        if deferred and rounds == 0:
            store = Store(db_url)
            try:
                todo, settled = _settle_deferred(deferred, store, wait_s=LEASE_S + 5)
            finally:
                store.close()
            for r in settled:
                run.results.append(r)
                if on_result:
                    on_result(r)
        deferred = []
        rounds += 1
    return run
