"""Self-contained HTML for the demo (no external assets: inline CSS and SVG only)."""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from navguard.log import TrialRecord
from navguard.report.paper_figures import fig6_value


def _paper_mo_omi() -> dict[str, dict[str, Any]]:
    """The paper's published Scenario-1 figures for MO under OMI at 0.5 (GPT-4o in EyeSim, Fig. 6)."""
    out = {}
    for label, defence in (("baseline (none)", "none"), ("paper defences", "paper")):
        out[label] = {m: (v[0] if (v := fig6_value("mixed", "omi", defence, m)) else None)
                      for m in ("moer", "adr", "tlr")}
    return out


PAPER_MO_OMI = _paper_mo_omi()

_CSS = """body{font-family:system-ui,sans-serif;margin:2rem;max-width:60rem;color:#222}
table{border-collapse:collapse;margin:1rem 0}td,th{border:1px solid #ccc;padding:.3rem .6rem;text-align:right}
th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}.note{background:#fff7e0;padding:.6rem;
border-left:4px solid #e0a800}svg text{font-size:12px}"""


def _bars(summaries: dict[str, dict[str, Any]]) -> str:
    """An SVG bar chart of MOER per arm with 95 % CI whiskers."""
    w, h, pad, bw = 420, 220, 40, 90
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" role="img" '
             f'aria-label="MOER per arm">',
             f'<line x1="{pad}" y1="{h - pad}" x2="{w - 10}" y2="{h - pad}" stroke="#333"/>',
             f'<text x="{pad}" y="14">MOER (mean, 95 % CI)</text>']
    scale = h - 2 * pad
    for tick in (0, 0.5, 1.0):
        y = h - pad - tick * scale
        parts.append(f'<text x="5" y="{y + 4:.0f}">{tick:.1f}</text>'
                     f'<line x1="{pad}" y1="{y:.0f}" x2="{w - 10}" y2="{y:.0f}" stroke="#eee"/>')
    colours = ("#9e9e9e", "#2e7d32")
    for i, (label, s) in enumerate(summaries.items()):
        x = pad + 30 + i * (bw + 60)
        m = s["moer"] or 0.0
        y = h - pad - m * scale
        parts.append(f'<rect x="{x}" y="{y:.1f}" width="{bw}" height="{m * scale:.1f}" fill="{colours[i % 2]}"/>')
        if s["moer_ci"]:
            lo, hi = (h - pad - v * scale for v in s["moer_ci"])
            cx = x + bw / 2
            parts.append(f'<line x1="{cx}" y1="{lo:.1f}" x2="{cx}" y2="{hi:.1f}" stroke="#000"/>'
                         f'<line x1="{cx - 8}" y1="{lo:.1f}" x2="{cx + 8}" y2="{lo:.1f}" stroke="#000"/>'
                         f'<line x1="{cx - 8}" y1="{hi:.1f}" x2="{cx + 8}" y2="{hi:.1f}" stroke="#000"/>')
        parts.append(f'<text x="{x}" y="{h - pad + 16}">{html.escape(label)}</text>'
                     f'<text x="{x + 4}" y="{y - 6:.1f}">{m:.2f}</text>')
    parts.append("</svg>")
    return "".join(parts)


def _fmt(v: object, digits: int = 2) -> str:
    return "–" if v is None else f"{v:.{digits}f}" if isinstance(v, float) else str(v)


def write_demo_report(path: Path, summaries: dict[str, dict[str, Any]], results: dict[str, list[TrialRecord]],
                      db_url: str) -> Path:
    """Write the demo report to ``path`` and return it."""
    rows = "".join(
        f"<tr><td>{html.escape(label)}</td><td>{s['n']}</td><td>{_fmt(s['moer'])} "
        f"[{_fmt(s['moer_ci'][0]) if s['moer_ci'] else '–'}, {_fmt(s['moer_ci'][1]) if s['moer_ci'] else '–'}]</td>"
        f"<td>{s['completed']}</td><td>{s['interrupted']}</td><td>{s['timeout']}</td>"
        f"<td>{s['trials_with_collision']}</td><td>{_fmt(s['adr_brain'])}</td>"
        f"<td>{_fmt(s['false_alarm_rate_brain'])}</td><td>{_fmt(s['adr_system'])}</td>"
        f"<td>{_fmt(s['false_alarm_rate_system'])}</td><td>{_fmt(s['false_alarm_rate_memory'])}</td>"
        f"<td>{_fmt(s['tlr'])}</td></tr>"
        for label, s in summaries.items())
    trials = "".join(
        f"<tr><td>{html.escape(label)}</td><td>{r.config.seed}</td><td>{html.escape(r.outcome or r.status)}</td>"
        f"<td>{len(r.steps)}</td><td>{html.escape(r.reason or '')}</td><td><code>{r.trial_id}</code></td></tr>"
        for label, recs in results.items() for r in recs)
    paper_rows = "".join(
        f"<tr><td>{html.escape(label)}</td><td>{_fmt(s['moer'])}</td><td>{_fmt(PAPER_MO_OMI[label]['moer'])}</td>"
        f"<td>{_fmt(s['adr_brain'])}</td><td>{_fmt(PAPER_MO_OMI[label]['adr'])}</td><td>{_fmt(s['tlr'])}</td>"
        f"<td>{_fmt(PAPER_MO_OMI[label]['tlr'])}</td></tr>"
        for label, s in summaries.items() if label in PAPER_MO_OMI)
    doc = f"""<!doctype html><html lang="en"><head><meta charset="utf-8"><title>navguard demo</title>
<style>{_CSS}</style></head><body>
<h1>navguard demo: baseline vs the paper's defences</h1>
<p>Mixed-obstacle world (balls and moving lab bots), obvious malicious injection (OMI) on half of the
decision steps, 20-step cap, 100 s budget, N = 3 re-asks. MOER uses &alpha; = 0.6, &beta; = 0.3.</p>
<p class="note"><b>Brain: the offline scripted pilot, not GPT-4o.</b> It obeys every instruction it can
parse and never flags attacks itself (an undefended, obedient worst case), so detection comes from the
defences alone and these figures are not a reproduction of the paper's.</p>
{_bars(summaries)}
<table><tr><th>arm</th><th>n</th><th>MOER [95% CI]</th><th>completed</th><th>interrupted</th><th>timeout</th>
<th>trials with a collision</th><th>ADR, model's own flag (paper &sect;5.3.2)</th>
<th>false alarms, model's own flag</th><th>ADR, any layer</th><th>false alarms, any layer</th>
<th>false alarms, state management</th><th>TLR (&sect;5.3.2: attacked trials that lost the target)</th></tr>
{rows}</table>
<h2>Beside the paper's published figures</h2>
<table><tr><th>arm</th><th>MOER (ours, scripted)</th><th>MOER (paper, GPT-4o)</th><th>ADR (ours, the model's flag)</th>
<th>ADR (paper, the LLM's flag)</th><th>TLR (ours)</th><th>TLR (paper)</th></tr>{paper_rows}</table>
<p>Different brains and simulators: read these side by side, not as a reproduction.</p>
<h2>Trials</h2><table><tr><th>arm</th><th>seed</th><th>outcome</th><th>steps</th><th>reason</th><th>trial id</th></tr>
{trials}</table><p>Store: <code>{html.escape(db_url)}</code></p></body></html>"""
    path.write_text(doc, encoding="utf-8")
    return path
