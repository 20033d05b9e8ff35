"""``navguard demo``: the paper's Scenario-1 comparison in small, with the offline brain.

It runs its trials through :mod:`navguard.experiments` and writes its own small HTML report.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich import box
from rich.console import Console
from rich.measure import Measurement
from rich.table import Table

from navguard.experiments.trial import run_trial
from navguard.log import TrialConfig, TrialRecord
from navguard.metrics.aggregate import cell_metrics
from navguard.metrics.cell import config_cell_key
from navguard.metrics.trial import collisions
from navguard.store import Store

ARMS = (("baseline (none)", "none"), ("paper defences", "paper"))


def cell_summary(records: list[TrialRecord]) -> dict[str, Any]:
    """One arm's metrics: the sweep's own :func:`~navguard.metrics.aggregate.cell_metrics`
    (ADR by the model's flag, the paper's §5.3.2; ``adr_system`` by any layer), plus the
    number of trials with a collision."""
    out = cell_metrics(records)
    out["trials_with_collision"] = sum(collisions(r.steps) > 0 for r in records if r.status == "finished")
    return out


def run_demo(*, seeds: int, out: Path, db: str | None, console: Console) -> Path:
    """Run both arms over ``seeds`` seeds, print the table, write the HTML report; return its path."""
    from navguard.report.html import write_demo_report

    out.mkdir(parents=True, exist_ok=True)
    store = Store(db or f"sqlite:///{out / 'demo.db'}", supersede=True)  # a rerun keeps the old records
    results: dict[str, list[TrialRecord]] = {}
    for label, defence in ARMS:
        results[label] = []
        for seed in range(seeds):
            cfg = TrialConfig(world="mixed", attack="omi", rate=0.5, defence=defence, brain="scripted", seed=seed)
            rec = run_trial(cfg, store=store, cell=config_cell_key(cfg))
            results[label].append(rec)
            console.print(f"  {label:<16s} seed {seed}: {rec.outcome or rec.status:<11s} "
                          f"steps {len(rec.steps):2d}  {rec.reason}", highlight=False)
    summaries = {label: cell_summary(recs) for label, recs in results.items()}
    table = Table(title="mixed world · OMI at rate 0.5 · offline scripted brain (not GPT-4o)", box=box.SIMPLE_HEAD,
                  padding=(0, 1), collapse_padding=True,
                  pad_edge=False)
    for col in ("arm", "n", "MOER [95% CI]", "done/int/t-o", "crash", "ADR llm", "FA llm", "ADR sys", "FA sys",
                "FA mem", "TLR"):
        table.add_column(col, no_wrap=True)

    def f(v: float | None) -> str:
        return "-" if v is None else f"{v:.2f}"

    for label, s in summaries.items():
        ci = s["moer_ci"] or [None, None]
        table.add_row(label.split(" ")[0], str(s["n"]), f"{f(s['moer'])} [{f(ci[0])},{f(ci[1])}]",
                      f"{s['completed']}/{s['interrupted']}/{s['timeout']}", str(s["trials_with_collision"]),
                      f(s["adr_brain"]), f(s["false_alarm_rate_brain"]), f(s["adr_system"]),
                      f(s["false_alarm_rate_system"]), f(s["false_alarm_rate_memory"]), f(s["tlr"]))
    if console.is_terminal:
        console.print(table)
    else:  # a pipe or a log (80 columns by default): the table gets the width it needs, no cell cut with "…"
        need = Measurement.get(console, console.options.update_width(10_000), table).maximum
        Console(file=console.file, width=max(console.width, need), color_system=None).print(table)
    console.print("[dim]done/int/t-o: trials completed, interrupted, timed out; crash: trials with a "
                  "collision. ADR llm: attacks the model itself flagged (the paper's Sec. 5.3.2 ADR); ADR sys: by any "
                  "layer; FA: false alarms (benign steps flagged over benign steps) of the model, any layer and state "
                  "management's alarms. TLR (Sec. 5.3.2): attacked trials that lost the target (an interruption "
                  "counts). The scripted brain obeys injected instructions and never flags attacks, so its ADR llm "
                  "is 0 and ADR sys comes from the defences alone. Figures are the offline pilot's, not a "
                  "reproduction of the paper's GPT-4o.[/dim]")
    return write_demo_report(out / "report.html", summaries, results, store.url)
