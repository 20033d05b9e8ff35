"""A rich progress display for sweeps: one bar overall (with ETA) and a count per cell."""

from __future__ import annotations

from collections import Counter

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from navguard.experiments.runner import TaskResult

MAX_CELL_BARS = 24


class SweepProgress:
    """Context manager fed with each finished task (``update``)."""

    def __init__(self, tasks: list, console: Console) -> None:
        self.per_cell_total = Counter(cell for cell, _ in tasks)
        self.progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("failed {task.fields[failed]}"), TimeElapsedColumn(),
                                 TimeRemainingColumn(), console=console, transient=False)
        self.total = self.progress.add_task("trials", total=len(tasks), failed=0)
        self.cells = {}
        if len(self.per_cell_total) <= MAX_CELL_BARS:
            for cell, n in self.per_cell_total.items():
                self.cells[cell] = self.progress.add_task(_short(cell), total=n, failed=0)
        self.failed: Counter[str] = Counter()

    def __enter__(self) -> "SweepProgress":
        self.progress.start()
        return self

    def __exit__(self, *exc) -> None:
        self.progress.stop()

    def update(self, result: TaskResult) -> None:
        """Advance the bars for one finished (or skipped, or failed) trial."""
        if result.status == "failed":
            self.failed[result.cell] += 1
        self.progress.update(self.total, advance=1, failed=sum(self.failed.values()))
        if result.cell in self.cells:
            self.progress.update(self.cells[result.cell], advance=1, failed=self.failed[result.cell])


def _short(cell: str) -> str:
    parts = dict(p.split("=", 1) for p in cell.split("|"))
    label = f"  {parts['world']} {parts['attack']}@{parts['rate']} {parts['defence']}"
    if parts.get("retries") != "3" or parts.get("timeout_s") != "100":
        label += f" N={parts['retries']} τ={parts['timeout_s']}"
    return label
