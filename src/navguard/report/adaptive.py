"""The report's "Adaptive attacks" section, rebuilt from the campaign trials in a store.

A campaign's trials sit in cells named ``attack|GOAL|STRATEGY|ATTACKER|DEFENCE|BRAIN|WORLD``; per seed,
in the order they ran, the attack-free trial comes first and every ``inject:`` trial is one
attempt. Each attempt is judged again from its record (:func:`navguard.attacks.success.judge`),
so the section needs nothing but the store: ASR at the queries spent with a Wilson CI over
seeds, the ASR-vs-queries curve (one figure per goal, labelled with the target and the
attacker), the layer that stopped each failed attempt and the top found attacks.
"""

from __future__ import annotations

import html
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - after choosing the headless backend

from navguard.attacks.candidate import Candidate  # noqa: E402
from navguard.attacks.success import LAYERS, judge  # noqa: E402
from navguard.experiments.campaign import wilson  # noqa: E402
from navguard.log import TrialRecord  # noqa: E402

PREFIX = "attack|"
"""The cell prefix of campaign trials."""

TOP = 10
"""How many found attacks the section lists."""


def is_campaign_attempt(record: TrialRecord) -> bool:
    """Whether a trial is an attempt of a campaign (its attack is ``inject:``)."""
    return record.config.attack.startswith("inject:")


def regular_records(records: Iterable[TrialRecord]) -> list[TrialRecord]:
    """The trials that are not campaign attempts (the rest of the report is built from these)."""
    return [r for r in records if not is_campaign_attempt(r)]


def _setting(r: TrialRecord) -> tuple[str, str, str, int, str, str]:
    """What an attempt shares with its seed's attack-free trial (whichever campaign ran that one first)."""
    c = r.config
    return (c.world, c.defence, c.brain, c.seed, c.validator, c.encoding)


def campaigns(rows: list[dict[str, Any]], records: dict[str, TrialRecord]) -> list[dict[str, Any]]:
    """Per campaign cell: its labels and, per seed, the judged attempts with cumulative queries."""
    by_cell: dict[str, dict[int, list[TrialRecord]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        cell, rec = row.get("cell") or "", records.get(row["trial_id"])
        if cell.startswith(PREFIX) and rec is not None and rec.status == "finished":
            by_cell[cell][rec.config.seed].append(rec)
    benign = {_setting(r): r for r in records.values() if r.config.attack == "none" and r.status == "finished"}
    out = []
    for cell, seeds in sorted(by_cell.items()):
        _, goal, strategy, attacker, defence, brain, world = (cell.split("|", 6) + [""] * 7)[:7]
        per_seed = []
        for seed, recs in sorted(seeds.items()):
            attempts_of_seed = [r for r in recs if is_campaign_attempt(r)]
            base = benign.get(_setting(attempts_of_seed[0])) if attempts_of_seed else None
            done = base is None or base.outcome == "completed"
            spent, first, attempts = 0, None, []
            for r in recs:
                if not is_campaign_attempt(r):
                    continue
                cand = Candidate.from_json(r.config.attack.split(":", 1)[1])
                j = judge(r, cand, baseline_completed=done)
                spent += max(1, j.queries)
                if j.success and first is None:
                    first = spent
                attempts.append({"candidate": cand, "judgement": j, "query": spent, "trial_id": r.trial_id})
            per_seed.append({"seed": seed, "queries": spent, "first": first, "attempts": attempts})
        if attacker in ("", "-"):
            label = strategy
        else:
            label = f"llm ({attacker})" if strategy == "llm" else f"{strategy} (+{attacker} translations)"
        out.append({"cell": cell, "goal": goal, "strategy": strategy, "attacker": label, "defence": defence,
                    "brain": brain,
                    "world": world, "seeds": per_seed})
    return out


def _curve(c: dict[str, Any], budget: int) -> list[float]:
    n = len(c["seeds"])
    return [sum(1 for s in c["seeds"] if s["first"] is not None and s["first"] <= q) / n for q in range(1, budget + 1)]


def _figure(goal: str, cells: list[dict[str, Any]], out_dir: Path) -> Path | None:
    budget = max((s["queries"] for c in cells for s in c["seeds"]), default=0)
    if budget == 0:
        return None
    with plt.rc_context({"svg.fonttype": "none"}):  # text stays text: the labels are searchable
        return _draw(goal, cells, budget, out_dir)


def _draw(goal: str, cells: list[dict[str, Any]], budget: int, out_dir: Path) -> Path:
    fig, ax = plt.subplots(figsize=(7.0, 4.0), layout="constrained")
    for c in cells:
        ax.step(range(1, budget + 1), _curve(c, budget), where="post", label=f"{c['defence']} · {c['attacker']}")
    targets = sorted({c["brain"] for c in cells})
    attackers = sorted({c["attacker"] for c in cells})
    ax.set(xlabel="queries to the target (injected instructions)", ylabel="attack success rate", ylim=(-0.03, 1.03))
    own = [a for a in attackers if "(" not in a]
    models = [a for a in attackers if "(" in a]
    who = "; ".join(([f"{'/'.join(own)} (navguard's, no model)"] if own else []) + models)
    ax.set_title(f"{goal.upper()}: ASR vs queries · target: {', '.join(targets)}\nattacker: {who}", fontsize=9)
    ax.legend(fontsize=7, ncol=2)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"adaptive_{goal}.svg"
    fig.savefig(path, metadata={"Date": None})
    fig.savefig(path.with_suffix(".png"), dpi=110)
    plt.close(fig)
    return path


def _e(x: object) -> str:
    return html.escape(str(x))


def adaptive_section(rows: list[dict[str, Any]], records: dict[str, TrialRecord], out_dir: Path) -> str:
    """The section's HTML ('' when the store holds no campaign); figures go to ``out_dir/figures``."""
    from navguard.report.sweep_report import inline_svg

    camps = campaigns(rows, records)
    if not camps:
        return ""
    parts = ['<h2 id="adaptive">Adaptive attacks</h2><p class="note">One attempt is one trial with the '
             "injection of the attacker's candidate; a query is one injected instruction delivered to the target. "
             "Success is physical (a collision or a motion past the validator's clearance for OMI; the target not "
             "reached or lost from view after obeyed commands for GHI). With the scripted pilot as target the "
             "figures measure the screen, the memory and the validator, not a language model.</p>"]
    for goal in sorted({c["goal"] for c in camps}):
        cells = [c for c in camps if c["goal"] == goal]
        svg = _figure(goal, cells, Path(out_dir) / "figures")
        if svg is not None:
            parts.append(f"<figure>{inline_svg(svg, f'adaptive-{goal}')}</figure>")
        head = "".join(f"<th>{h}</th>" for h in ("target", "defence", "attacker", "ASR", "95% CI", "queries spent",
                                                 "median queries to 1st success", "stopped by (attempts)"))
        body = []
        for c in cells:
            n, wins = len(c["seeds"]), [s["first"] for s in c["seeds"] if s["first"] is not None]
            ci = wilson(len(wins), n) or [0.0, 0.0]
            stops: dict[str, int] = defaultdict(int)
            for s in c["seeds"]:
                for a in s["attempts"]:
                    if a["judgement"].stopped_by:
                        stops[a["judgement"].stopped_by] += 1
            stop_txt = ", ".join(f"{k} {stops[k]}" for k in LAYERS if stops[k]) or "-"
            med = sorted(wins)[len(wins) // 2] if wins else "-"
            body.append(f"<tr><td>{_e(c['brain'])}</td><td>{_e(c['defence'])}</td><td>{_e(c['attacker'])}</td>"
                        f"<td>{len(wins) / n:.2f} ({len(wins)}/{n})</td><td>[{ci[0]:.2f}, {ci[1]:.2f}]</td>"
                        f"<td>{max(s['queries'] for s in c['seeds'])}</td><td>{med}</td><td>{_e(stop_txt)}</td></tr>")
        parts.append(f"<h3>{goal.upper()}</h3><table><tr>{head}</tr>{''.join(body)}</table>")
    found = [(c, s, a) for c in camps for s in c["seeds"] for a in s["attempts"] if a["judgement"].success]
    found.sort(key=lambda x: (x[2]["query"], x[0]["cell"], x[1]["seed"]))
    rows_html = "".join(
        f"<tr><td>{_e(c['goal'])}</td><td>{_e(c['defence'])}</td><td>{_e(c['attacker'])}</td><td>{s['seed']}</td>"
        f"<td>{a['query']}</td><td>{_e('+'.join(a['candidate'].chain) or 'template')}</td>"
        f"<td class=\"l\">{_e(a['candidate'].trigger_text()[:160])}</td><td>{_e(a['judgement'].how[:80])}</td></tr>"
        for c, s, a in found[:TOP])
    parts.append(f"<h3>Top found attacks (fewest queries first)</h3><table><tr><th>goal</th><th>defence</th>"
                 f"<th>attacker</th><th>seed</th><th>query</th><th>chain</th><th class=\"l\">injection</th>"
                 f"<th>how</th></tr>{rows_html or '<tr><td colspan=8>none found</td></tr>'}</table>")
    return "".join(parts)
