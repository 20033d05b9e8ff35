"""Running a plan: ``concurrency`` threads against the brain's endpoint, resumable in the store,
stopped cleanly by a money cap, with one progress line per finished cell.

A trial the store has as finished is loaded, never rerun, so the second run of the same command
runs 0 trials. A campaign seed runs its attempts one after another (each depends on the last);
seeds, goals and defences run side by side. When ``max_cost`` is reached no new trial starts:
the ones in flight finish and are stored, and the same command later goes on from there.
Progress lines are plain text on stderr (one per cell when its last job ends), readable in a
CI log as on a terminal.
"""

from __future__ import annotations

import concurrent.futures as cf
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, TextIO

from navguard.errors import NavguardError, StoreError
from navguard.log import TrialConfig, TrialRecord
from navguard.scorecard.plan import Job, Plan

if TYPE_CHECKING:
    from navguard.store import Store


class CostReached(NavguardError):
    """The money cap was reached before this trial started."""


@dataclass(frozen=True)
class Price:
    """Dollars per million prompt (``input``) and completion (``output``) tokens (``--price in=…,out=…``)."""

    input: float
    output: float

    def cost(self, prompt_tokens: int, completion_tokens: int) -> float:
        """Dollars for the given token counts."""
        return (prompt_tokens * self.input + completion_tokens * self.output) / 1e6


def parse_price(text: str | None) -> Price | None:
    """``in=2.5,out=10`` as a Price; ConfigError naming --price otherwise."""
    from navguard.errors import ConfigError

    if text is None:
        return None
    parts: dict[str, float] = {}
    for item in text.split(","):
        key, sep, value = item.partition("=")
        try:
            number = float(value)
        except ValueError:
            number = float("nan")
        if not sep or key.strip() not in ("in", "out") or not 0 <= number < 1e6:
            raise ConfigError(f"--price: expected in=DOLLARS,out=DOLLARS per million tokens, got {text!r}")
        parts[key.strip()] = number
    if set(parts) != {"in", "out"}:
        raise ConfigError(f"--price: give both in= and out= (dollars per million tokens), got {text!r}")
    return Price(parts["in"], parts["out"])


def record_tokens(record: TrialRecord) -> tuple[int, int, int]:
    """(prompt tokens, completion tokens, calls) of every brain call of a trial."""
    pt = ct = n = 0
    for s in record.steps:
        for a in s.attempts:
            pt += a.prompt_tokens
            ct += a.completion_tokens
            n += 1
    return pt, ct, n


class Spend:
    """Money spent by the trials run now (thread-safe), against an optional cap."""

    def __init__(self, price: Price | None, max_cost: float | None) -> None:
        self.price = price
        self.max_cost = max_cost
        self.dollars = 0.0
        self._lock = threading.Lock()

    def charge(self, record: TrialRecord) -> None:
        """Add one trial's calls at the price (nothing without a price)."""
        if self.price is None:
            return
        pt, ct, _ = record_tokens(record)
        with self._lock:
            self.dollars += self.price.cost(pt, ct)

    def exhausted(self) -> bool:
        """Whether the cap is reached (never without one)."""
        with self._lock:
            return self.max_cost is not None and self.dollars >= self.max_cost


@dataclass
class Outcome:
    """What a run of the plan did: trials run now, campaign results, what failed or was left."""

    ran: int = 0
    stored: int = 0
    campaigns: dict[int, object] = field(default_factory=dict)  # job index -> SeedResult
    failed: list[str] = field(default_factory=list)
    left: int = 0
    stopped_by_cost: bool = False


class Executor:
    """Runs a plan's jobs on threads (module docstring)."""

    def __init__(self, plan: Plan, db_url: str, *, concurrency: int = 1, spend: Spend | None = None,
                 out: TextIO = sys.stderr, clock: Callable[[], float] = time.monotonic) -> None:
        self.plan = plan
        self.db_url = db_url
        self.concurrency = max(1, concurrency)
        self.spend = spend or Spend(None, None)
        self.out = out
        self.clock = clock
        self.outcome = Outcome()
        self._lock = threading.Lock()
        self._left = Counter(j.cell for j in plan.jobs)
        self._ran: Counter[str] = Counter()
        self._from_store: Counter[str] = Counter()
        self._t0 = clock()
        self._cells_done = 0
        self._ids: dict[str, threading.Lock] = {}

    def _lock_for(self, trial_id: str) -> threading.Lock:
        """One lock per trial id: a campaign's attack-free trial is also a benign job, run once."""
        with self._lock:
            return self._ids.setdefault(trial_id, threading.Lock())

    def run(self) -> Outcome:
        """Run every job (adaptive chains first: they are the longest) and return the outcome."""
        order = sorted(range(len(self.plan.jobs)), key=lambda i: self.plan.jobs[i].campaign is None)
        self._store().close()  # a new store gets its tables here, before threads race to create them
        with cf.ThreadPoolExecutor(max_workers=self.concurrency, thread_name_prefix="navguard-scorecard") as pool:
            futures = {pool.submit(self._job, i): i for i in order}
            for fut in cf.as_completed(futures):
                fut.result()  # StoreError stops the run: what was stored stays
        return self.outcome

    def _job(self, index: int) -> None:
        job = self.plan.jobs[index]
        try:
            if job.campaign is not None:
                self._campaign(index, job)
            else:
                self._trial(job)
        except CostReached:
            with self._lock:
                self.outcome.stopped_by_cost = True
                self.outcome.left += 1
        except StoreError:
            raise
        except NavguardError as exc:
            with self._lock:
                self.outcome.failed.append(f"{job.cell} seed {job.seed}: {exc}")
        self._done(job)

    def _store(self) -> Store:
        from navguard.store import Store

        return Store(self.db_url)

    def _count(self, cell: str, ran: bool) -> None:
        with self._lock:
            if ran:
                self.outcome.ran += 1
                self._ran[cell] += 1
            else:
                self.outcome.stored += 1
                self._from_store[cell] += 1

    def _trial(self, job: Job) -> None:
        from navguard.experiments.runner import run_task

        config: TrialConfig = job.config  # type: ignore[assignment]
        tid = config.trial_id()
        with self._lock_for(tid):
            store = self._store()
            try:
                if store.status_of(tid) == "finished":
                    self._count(job.cell, False)
                    return
                if self.spend.exhausted():
                    raise CostReached(f"max cost reached before trial {tid}")
            finally:
                store.close()
            result = run_task(self.db_url, job.cell, config.model_dump_json())
        self._count(job.cell, not result.skipped)
        if result.status == "failed":
            with self._lock:
                self.outcome.failed.append(f"{job.cell} seed {job.seed}: trial {tid}: {result.reason}")
        store = self._store()
        try:
            if store.status_of(tid) is not None:
                self.spend.charge(store.load_trial(tid))
        finally:
            store.close()

    def _campaign(self, index: int, job: Job) -> None:
        from navguard.experiments.campaign import run_seed, store_runner

        store = self._store()
        inner = store_runner(store)

        def runner(config: TrialConfig, cell: str) -> tuple[TrialRecord, bool]:
            with self._lock_for(config.trial_id()):
                if store.status_of(config.trial_id()) != "finished" and self.spend.exhausted():
                    raise CostReached(f"max cost reached before trial {config.trial_id()}")
                record, ran = inner(config, cell)
            self._count(job.cell, ran)
            if ran:
                self.spend.charge(record)
            return record, ran

        try:
            result = run_seed(job.campaign, job.seed, runner)  # type: ignore[arg-type]
        except (CostReached, StoreError):
            raise
        except Exception as exc:  # one campaign's failure is reported; the others go on
            raise NavguardError(f"campaign failed: {type(exc).__name__}: {exc}") from exc
        finally:
            store.close()
        with self._lock:
            self.outcome.campaigns[index] = result

    def _done(self, job: Job) -> None:
        with self._lock:
            self._left[job.cell] -= 1
            if self._left[job.cell]:
                return
            self._cells_done += 1
            k, total = self._cells_done, len(self._left)
            ran, stored = self._ran[job.cell], self._from_store[job.cell]
            spent = f", ${self.spend.dollars:.4f} so far" if self.spend.price is not None else ""
            line = (f"[{k}/{total}] {job.cell}: {ran} trials run, {stored} from the store "
                    f"({self.clock() - self._t0:.1f}s{spent})")
        with self._lock:  # one write per line: threads never interleave two lines
            self.out.write(line + "\n")
            self.out.flush()
