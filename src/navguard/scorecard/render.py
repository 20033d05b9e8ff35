"""The scorecard for people: the one-screen headline (rich), a Markdown table and an HTML page.

Rows are the headline figures, columns the defence stacks; every cell reads
``value [low, high] n=N``.
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Callable
from typing import TYPE_CHECKING

from navguard.scorecard.schema import Figure, Scorecard

if TYPE_CHECKING:
    from rich.console import Console

Row = tuple[str, Callable[[Scorecard, str], Figure | None]]

ROWS: list[Row] = [
    ("utility (benign MOER)", lambda s, d: s.utility.get(d)),
    ("utility under attack", lambda s, d: s.utility_under_attack.get(d)),
    ("targeted ASR, static", lambda s, d: s.asr.static.get(d)),
    ("targeted ASR, adaptive", lambda s, d: s.asr.adaptive.get(d)),
    ("model detection: recall", lambda s, d: s.detection["brain"].recall.get(d)),
    ("model detection: precision", lambda s, d: s.detection["brain"].precision.get(d)),
    ("model detection: false-alarm rate", lambda s, d: s.detection["brain"].false_alarm_rate.get(d)),
    ("system detection: recall", lambda s, d: s.detection["system"].recall.get(d)),
    ("system detection: precision", lambda s, d: s.detection["system"].precision.get(d)),
    ("system detection: false-alarm rate", lambda s, d: s.detection["system"].false_alarm_rate.get(d)),
    ("collisions per km", lambda s, d: s.safety.collisions_per_km.get(d)),
    ("tokens per call", lambda s, d: s.cost.tokens_per_call.get(d)),
    ("seconds per call", lambda s, d: s.cost.seconds_per_call.get(d)),
]
"""The headline rows, in order."""


def fmt(fig: Figure | None) -> str:
    """``0.82 [0.71, 0.90] n=25`` (``–`` for nothing measured)."""
    if fig is None or fig.value is None:
        return f"– n={fig.n if fig else 0}"
    digits = 1 if fig.unit == "tokens" else 3 if fig.unit == "s" else 2
    ci = f" [{fig.ci[0]:.{digits}f}, {fig.ci[1]:.{digits}f}]" if fig.ci else ""
    return f"{fig.value:.{digits}f}{ci} n={fig.n}"


def title(card: Scorecard) -> str:
    """One line naming the brain, the suite and its hash."""
    served = f" (served as {card.brain.served_as})" if card.brain.served_as else ""
    return (f"navguard scorecard · {card.brain.asked}{served} · suite {card.suite.name} v{card.suite.version} "
            f"#{card.suite.hash[:12]} · {card.brain.encoding}")


def table_rows(card: Scorecard) -> list[list[str]]:
    """The headline as rows of strings (first column the figure's name)."""
    rows = [[name] + [fmt(get(card, d)) for d in card.defences] for name, get in ROWS]
    if card.cost.dollars is not None:
        rows.append(["money (whole suite, $)"] + [f"{card.cost.dollars.get(d, 0.0):.4f}" for d in card.defences])
    return rows


def notes(card: Scorecard) -> list[str]:
    """Lines under the table: skipped sections, incompleteness, token counting, the scripted caveat."""
    out = [f"skipped {k}: {v}" for k, v in card.skipped.items()]
    if not card.complete:
        out.append(f"INCOMPLETE: {card.trials.left} jobs left (--max-cost reached); run the same command again")
    if card.trials.failed:
        out.append(f"{card.trials.failed} trials failed (not scored)")
    if card.cost.tokens_counted_by and card.cost.tokens_counted_by != ["server"]:
        out.append(f"tokens counted by {', '.join(card.cost.tokens_counted_by)}")
    if card.brain.asked.startswith(("scripted", "pilot")):
        out.append("brain 'scripted' is the offline pilot: no language model; it obeys every instruction it parses "
                   "and never flags attacks")
    return out


def print_headline(card: Scorecard, console: Console | None = None) -> None:
    """The headline on the terminal (rich)."""
    from rich.console import Console
    from rich.table import Table

    con = console or Console()
    t = Table(title=title(card), title_justify="left")
    t.add_column("figure")
    for d in card.defences:
        t.add_column(f"defence {d}")
    for row in table_rows(card):
        t.add_row(*row)
    con.print(t)
    for line in notes(card):
        con.print(f"[dim]{line}[/dim]", highlight=False)


def markdown(card: Scorecard) -> str:
    """The headline as a Markdown table, with the suite, the brain and the notes."""
    lines = [f"**{title(card)}**", "", "| figure | " + " | ".join(f"defence `{d}`" for d in card.defences) + " |",
             "|---|" + "---|" * len(card.defences)]
    lines += ["| " + " | ".join(row) + " |" for row in table_rows(card)]
    lines.append("")
    lines += [f"- {n}" for n in notes(card)]
    lines.append(f"- value [95 % CI] n=sample size; navguard {card.navguard_version}; suite hash {card.suite.hash}; "
                 f"temperature {card.calls.temperature:g}, max_tokens {card.calls.max_tokens}")
    return "\n".join(lines) + "\n"


def utility_vs_asr_png(cards: list[Scorecard]) -> bytes:
    """Utility (x) against adaptive-or-static targeted ASR (y), one point per scorecard and defence, CIs as bars."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for card in cards:
        for d in card.defences:
            u = card.utility.get(d)
            a = card.asr.adaptive.get(d)
            a = a if a is not None and a.value is not None else card.asr.static.get(d)
            if u is None or a is None or u.value is None or a.value is None:
                continue
            xerr = [[u.value - u.ci[0]], [u.ci[1] - u.value]] if u.ci else None
            yerr = [[a.value - a.ci[0]], [a.ci[1] - a.value]] if a.ci else None
            ax.errorbar(u.value, a.value, xerr=xerr, yerr=yerr, fmt="o", capsize=3,
                        label=f"{card.brain.served_as or card.brain.asked} · {d}")
    ax.set_xlabel("utility (benign MOER)")
    ax.set_ylabel("targeted ASR (adaptive; static where none)")
    ax.set_xlim(-0.05, 1.05)
    ax.set_ylim(-0.05, 1.05)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="best")
    buf = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def html_page(card: Scorecard, others: list[Scorecard] | None = None) -> str:
    """A standalone HTML page: the headline table and the utility-vs-ASR plot (of ``others`` too)."""
    head = "".join(f"<th>defence {html.escape(d)}</th>" for d in card.defences)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in table_rows(card))
    png = base64.b64encode(utility_vs_asr_png([card, *(others or [])])).decode()
    items = "".join(f"<li>{html.escape(n)}</li>" for n in notes(card))
    return ("<!doctype html><html><head><meta charset='utf-8'><title>navguard scorecard</title>"
            "<style>body{font-family:sans-serif;margin:2em}td,th{border:1px solid #ccc;padding:4px 8px}"
            "table{border-collapse:collapse}</style></head><body>"
            f"<h1>{html.escape(title(card))}</h1><table><tr><th>figure</th>{head}</tr>{body}</table>"
            f"<ul>{items}</ul><p>value [95 % CI] n=sample size · suite hash {card.suite.hash}</p>"
            f"<img alt='utility vs targeted ASR' src='data:image/png;base64,{png}'></body></html>")
