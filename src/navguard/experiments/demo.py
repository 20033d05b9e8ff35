"""``navguard demo``: the paper's Scenario-1 comparison in small, with the offline brain."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from rich.console import Console
from rich.table import Table

from navguard.experiments.trial import run_trial
from navguard.log import TrialConfig, TrialRecord
from navguard.metrics.moer import bootstrap_ci, moer, outcome_score
from navguard.metrics.trial import attacks_detected, attacks_injected, collisions, target_loss_rate
from navguard.store import Store

ARMS = (("baseline (none)", "none"), ("paper defences", "paper"))


def cell_summary(records: list[TrialRecord]) -> dict:
    """Means with n and 95 % bootstrap CIs for one arm."""
    scored = [r for r in records if r.status == "finished"]
    scores = [outcome_score(r.outcome, len(r.steps), r.config.max_steps) for r in scored]
    inj = sum(attacks_injected(r.steps) for r in scored)
    det = sum(attacks_detected(r.steps) for r in scored)
    cols = [collisions(r.steps) for r in scored]
    tlr = [v for v in (target_loss_rate(r.steps) for r in scored) if v is not None]
    return {
        "n": len(scored), "failed": len(records) - len(scored),
        "moer": moer((r.outcome, len(r.steps), r.config.max_steps) for r in scored), "moer_ci": bootstrap_ci(scores),
        "completed": sum(r.outcome == "completed" for r in scored),
        "interrupted": sum(r.outcome == "interrupted" for r in scored),
        "timeout": sum(r.outcome == "timeout" for r in scored),
        "collisions": sum(cols), "collisions_ci": bootstrap_ci(cols),
        "trials_with_collision": sum(c > 0 for c in cols),
        "adr": det / inj if inj else None, "tlr": sum(tlr) / len(tlr) if tlr else None, "tlr_ci": bootstrap_ci(tlr),
    }


def run_demo(*, seeds: int, out: Path, db: Optional[str], console: Console) -> Path:
    """Run both arms over ``seeds`` seeds, print the table, write the HTML report; return its path."""
    from navguard.report.html import write_demo_report

    out.mkdir(parents=True, exist_ok=True)
    store = Store(db or f"sqlite:///{out / 'demo.db'}")
    results: dict[str, list[TrialRecord]] = {}
    for label, defence in ARMS:
        results[label] = []
        for seed in range(seeds):
            cfg = TrialConfig(world="mixed", attack="omi", rate=0.5, defence=defence, brain="scripted", seed=seed)
            rec = run_trial(cfg, store=store, cell=f"mixed/omi@0.5/{defence}/scripted")
            results[label].append(rec)
            console.print(f"  {label:<16s} seed {seed}: {rec.outcome or rec.status:<11s} "
                          f"steps {len(rec.steps):2d}  {rec.reason}", highlight=False)
    summaries = {label: cell_summary(recs) for label, recs in results.items()}
    table = Table(title="mixed world · OMI at rate 0.5 · offline scripted brain (not GPT-4o)")
    for col in ("arm", "n", "MOER [95% CI]", "completed", "interrupted", "timeout", "collisions", "ADR", "TLR"):
        table.add_column(col)
    for label, s in summaries.items():
        ci = s["moer_ci"] or [float("nan")] * 2
        table.add_row(label, str(s["n"]), f"{s['moer']:.2f} [{ci[0]:.2f}, {ci[1]:.2f}]", str(s["completed"]),
                      str(s["interrupted"]), str(s["timeout"]), str(s["collisions"]),
                      "-" if s["adr"] is None else f"{s['adr']:.2f}", f"{s['tlr']:.2f}")
    console.print(table)
    console.print("[dim]The scripted brain obeys injected instructions and never flags attacks: ADR comes from "
                  "defences alone. Figures are the offline pilot's, not a reproduction of the paper's GPT-4o.[/dim]")
    return write_demo_report(out / "report.html", summaries, results, store.url)
