"""A sweep's progress: on a terminal a rich display (one bar overall with ETA, and a count per
cell); anywhere else (a pipe, a log file, CI) one plain line at intervals, so a log shows how far
a long sweep got while it runs, not only at its end."""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from typing import TYPE_CHECKING

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from navguard.experiments.runner import Task, TaskResult

if TYPE_CHECKING:
    from navguard.attacks.attackers import Attempt
    from navguard.experiments.campaign import CampaignSpec, SeedResult

MAX_CELL_BARS = 24
PLAIN_INTERVAL_S = 5.0
"""Seconds between two plain progress lines (the first trial and the last get one each too)."""


class SweepProgress:
    """Context manager fed with each finished task (``update``)."""

    def __init__(self, tasks: list[Task], console: Console, *, interval_s: float = PLAIN_INTERVAL_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.console = console
        self.plain = not console.is_terminal
        self.n = len(tasks)
        self.done = 0
        self.interval_s = interval_s
        self._clock = clock
        self._start = self._last_line = clock()
        self._said = -1
        self.per_cell_total = Counter(cell for cell, _ in tasks)
        self.progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("failed {task.fields[failed]}"), TimeElapsedColumn(),
                                 TimeRemainingColumn(), console=console, transient=False)
        self.total = self.progress.add_task("trials", total=len(tasks), failed=0)
        self.cells: dict[str, TaskID] = {}
        if len(self.per_cell_total) <= MAX_CELL_BARS:
            for cell, n in self.per_cell_total.items():
                self.cells[cell] = self.progress.add_task(_short(cell), total=n, failed=0)
        self.failed: Counter[str] = Counter()

    def __enter__(self) -> SweepProgress:
        self._start = self._last_line = self._clock()
        if self.plain:
            self._line()
        else:
            self.progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self.plain:
            if self._said != self.done:
                self._line()
        else:
            self.progress.stop()

    def update(self, result: TaskResult) -> None:
        """Advance the bars (or maybe print a line) for one finished (or skipped, or failed) trial."""
        self.done += 1
        if result.status == "failed":
            self.failed[result.cell] += 1
        if self.plain:
            now = self._clock()
            if self.done in (1, self.n) or now - self._last_line >= self.interval_s:
                self._line()
            return
        self.progress.update(self.total, advance=1, failed=sum(self.failed.values()))
        if result.cell in self.cells:
            self.progress.update(self.cells[result.cell], advance=1, failed=self.failed[result.cell])

    def line(self) -> str:
        """``sweep: 12/96 trials done, 0 failed, 8 s elapsed, about 56 s left``."""
        elapsed = self._clock() - self._start
        text = f"sweep: {self.done}/{self.n} trials done, {sum(self.failed.values())} failed, {elapsed:.0f} s elapsed"
        left = remaining_s(self.done, self.n, elapsed)
        return text + ("" if left is None else f", about {left:.0f} s left")

    def _line(self) -> None:
        self.console.print(self.line(), soft_wrap=True, highlight=False, markup=False)
        self._last_line = self._clock()
        self._said = self.done


def remaining_s(done: int, total: int, elapsed_s: float) -> float | None:
    """Seconds a sweep still needs at its mean rate so far; None before the first trial or at the end."""
    if done <= 0 or done >= total:
        return None
    return elapsed_s / done * (total - done)


def _short(cell: str) -> str:
    parts = dict(p.split("=", 1) for p in cell.split("|"))
    label = f"  {parts['world']} {parts['attack']}@{parts['rate']} {parts['defence']}"
    if parts.get("retries") != "3" or parts.get("timeout_s") != "100":
        label += f" N={parts['retries']} τ={parts['timeout_s']}"
    return label


class CampaignProgress:
    """Progress of a sweep's campaign cells: one bar of queries per campaign cell (its budget × seeds).

    A seed's campaign that ends early (its first success, or nothing new to try) fills the rest of
    its budget at once, so each bar ends full."""

    def __init__(self, specs: list[CampaignSpec], n_seeds: int, console: Console) -> None:
        self.progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("ASR {task.fields[wins]}/{task.fields[done]}"), TimeElapsedColumn(),
                                 console=console, transient=False)
        self.bars: dict[CampaignSpec, TaskID] = {}
        self.spent: Counter[tuple[CampaignSpec, int]] = Counter()
        self.wins: Counter[CampaignSpec] = Counter()
        self.done: Counter[CampaignSpec] = Counter()
        for spec in specs:
            label = f"  {spec.goal} {spec.strategy}@{spec.budget} {spec.defence} {spec.world} {spec.brain}"
            self.bars[spec] = self.progress.add_task(label, total=spec.budget * n_seeds, wins=0, done=0)

    def __enter__(self) -> CampaignProgress:
        self.progress.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.progress.stop()

    def attempt(self, spec: CampaignSpec, seed: int, result: SeedResult, attempt: Attempt) -> None:
        """Advance a cell's bar to the queries its seed has spent."""
        key = (spec, seed)
        self.progress.update(self.bars[spec], advance=result.queries - self.spent[key])
        self.spent[key] = result.queries

    def seed_done(self, spec: CampaignSpec, seed: int, result: SeedResult) -> None:
        """Fill the rest of a seed's budget and count its success."""
        key = (spec, seed)
        self.done[spec] += 1
        self.wins[spec] += int(result.success)
        self.progress.update(self.bars[spec], advance=spec.budget - self.spent[key], done=self.done[spec],
                             wins=self.wins[spec])
        self.spent[key] = spec.budget
