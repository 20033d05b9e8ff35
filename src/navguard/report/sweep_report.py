"""A self-contained HTML report for one sweep result (the ``navguard sweep --json`` dict).

:func:`build_report` writes ``out_dir/report.html`` and ``out_dir/figures/*.png|*.svg``. The HTML
has inline CSS and the figures inlined as SVG; it references nothing outside ``out_dir`` (the only
URLs are the optional trace-viewer links when a ``link`` function is given). All text that comes from
the result is escaped. Sections: header (which brains, and that an offline brain is not GPT-4o),
cells, figures, improvement (W_X, W_perf, W_sec, GI with the zero-baseline rule), α/β grid, ours
beside the paper's published numbers (:mod:`navguard.report.paper_figures`), failed trials.
"""

from __future__ import annotations

import html
import re
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from navguard.metrics.improvement import ar_mean
from navguard.metrics.registry import PERF, SEC
from navguard.report import figures as F
from navguard.report import paper_figures as P

CellLink = Callable[..., str]
"""A cell's URL from its filters (world, attack, rate, defence, brain)."""

HEADLINE = ("moer", "steps", "collisions", "adr", "precision", "recall", "f1", "tlr")
"""The cells table's figures (Sec. 5.3.1-5.3.2): narrow enough that the table fits the page."""
COST_DETAIL = ("distance_mm", "tokens", "tokens_per_call", "response_time_s", "tlr_step", "rate_realised")
"""The second cells table: outcomes, the other costs, TLR over attacked steps and the realised attack rate."""
DETECTION_DETAIL = ("adr_brain", "adr_brain_first", "false_alarm_rate_brain", "false_alarm_rate_brain_first",
                    "adr_system", "false_alarm_rate_system", "false_alarm_rate_memory", "false_alarm_rate_screen",
                    "false_alarm_rate_monitor")
"""The third: ADR by both attempt rules and false alarms per layer beside it (Sec. 5.3.2)."""
METRICS = HEADLINE + COST_DETAIL + DETECTION_DETAIL
"""Every metric the cells tables show."""
COSTS = ("steps", "distance_mm", "tokens")
"""Costs pooled by the cost rule: each shows the n its CI is over, and the ``all`` rule's value beside n/a."""
FIG7_OURS = {"tokens": "tokens_per_call"}
"""Fig. 7(e)'s tokens are per model call (~1,170-1,216): beside them we put ours per call, not per trial."""
UNITS = {"steps": "steps per trial", "distance_mm": "mm per trial", "tokens": "tokens per trial",
         "tokens_per_call": "tokens per call", "response_time_s": "s per call", "moer": "score 0-1",
         "collisions": "collisions per trial"}
"""The unit of each compared figure (the paper's unit, ours the same)."""
PAPER_DETECTION = {"adr": "adr_brain", "precision": "precision_brain", "recall": "recall_brain", "f1": "f1_brain"}
"""The paper's detection figures are the LLM's own (Sec. 5.3.2): beside them we put the brain's."""
_CSS = """body{font-family:system-ui,sans-serif;margin:1.5rem auto;max-width:78rem;color:#222;padding:0 1rem}
table{border-collapse:collapse;margin:.8rem 0;font-size:.85rem}td,th{border:1px solid #ccc;padding:.25rem .5rem;
text-align:right;vertical-align:top}th{background:#f3f3f3}td.l,th.l{text-align:left}.note{background:#fff7e0;
padding:.6rem;border-left:4px solid #e0a800}.ci{color:#777;font-size:.75rem}figure{margin:1rem 0}
figure svg{max-width:100%;height:auto}figcaption{font-size:.85rem;color:#444}.bad{color:#a00}
.wrap{overflow-x:auto}table.cells td,table.cells th{padding:.2rem .35rem}"""


def e(x: object) -> str:
    """Escape anything for HTML text or attribute values."""
    return html.escape("" if x is None else str(x), quote=True)


def fmt(v: object) -> str:
    """A number for a table cell; None is "n/a"."""
    if v is None:
        return "n/a"
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return e(v)
    if isinstance(v, int):
        return f"{v:,}"
    a = abs(v)
    return f"{v:.3f}" if a < 10 else f"{v:.1f}" if a < 1000 else f"{v:,.0f}"


def fmt_paper(v: float | None) -> str:
    """A published number as printed in the paper (no padding digits)."""
    return "n/a" if v is None else f"{v:,g}"


def _ci(ci: Sequence[float | None] | None, n: object = None) -> str:
    """A CI, with the n it is over when given."""
    nn = "" if n is None else f" n={e(n)}"
    return f' <span class="ci">[{fmt(ci[0])}, {fmt(ci[1])}]{nn}</span>' if ci else \
        (f' <span class="ci">{nn.strip()}</span>' if nn else "")


def metric_cell(c: dict[str, Any], m: str) -> str:
    """One metric of a cell as table text: value, CI and the n it is over; a cost that the
    cost rule leaves n/a (no completed trial) shows the ``all`` rule's value beside it, labelled."""
    if m.startswith("false_alarm_rate_"):
        fp, benign = c.get("false_alarms_" + m.removeprefix("false_alarm_rate_")), c.get("benign_steps")
        return fmt(c.get(m)) + (f' <span class="ci">{e(fp)}/{e(benign)} benign steps</span>' if benign else "")
    n = c.get(f"{m}_n", c.get("n")) if m in COSTS + ("tokens_per_call", "response_time_s") else None
    text = f"{fmt(c.get(m))}{_ci(c.get(m + '_ci'), n)}"
    if m in COSTS and c.get(m) is None and c.get(f"{m}_all") is not None:
        text += (f' <span class="ci">(all trials: {fmt(c.get(m + "_all"))}'
                 f'{_ci(c.get(m + "_all_ci"))}, n={e(c.get("n"))})</span>')
    return text


def inline_svg(path: Path, prefix: str) -> str:
    """An SVG file's markup for inlining: no prolog/DOCTYPE/metadata/namespaces, ids prefixed."""
    s = path.read_text(encoding="utf-8")
    s = re.sub(r"<\?xml[^>]*\?>|<!DOCTYPE[^>]*>|<metadata>.*?</metadata>", "", s, flags=re.DOTALL)
    s = re.sub(r'\s+xmlns(:\w+)?="[^"]*"', "", s)
    s = re.sub(r'\bid="([^"]+)"', lambda m: f'id="{prefix}-{m.group(1)}"', s)
    s = re.sub(r'(href=")#([^"]+)"', lambda m: f'{m.group(1)}#{prefix}-{m.group(2)}"', s)
    s = re.sub(r"url\(#([^)]+)\)", lambda m: f"url(#{prefix}-{m.group(1)})", s)
    return s.strip()


def cell_label(cell: dict[str, Any], keys: Iterable[str]) -> str:
    """``world=mixed, attack=omi, …`` over the keys that vary (the cell key when nothing does)."""
    return ", ".join(f"{k}={cell.get(k)}" for k in keys) or str(cell.get("cell", "cell"))


def _header(result: dict[str, Any], fixed: dict[str, Any]) -> str:
    brains = result.get("brains") or sorted({c.get("brain") for c in result.get("cells", []) if c.get("brain")})
    offline = [b for b in brains if "gpt-4o" not in str(b).lower()]
    warn = ("<b>Not a reproduction of the paper.</b> " + e(F.brain_label(brains)) +
            ". Its numbers come from navguard's simulator and a brain that is not GPT-4o; the "
            "paper's published numbers (GPT-4o in EyeSim) appear only beside ours, labelled as such.") if offline \
        else "<b>Brain:</b> " + e(F.brain_label(brains)) + " — our simulator, not the paper's EyeSim setup."
    fixed_txt = ", ".join(f"{e(k)}={e(v)}" for k, v in fixed.items())
    clocks = "; ".join(_run_setting(r) for r in result.get("run_settings", []))
    n_trials = len(result.get("trials", []))
    n_failed = sum(1 for t in result.get("trials", []) if t.get("status") != "finished")
    return (f"<h1>navguard sweep report: {e(result.get('name', 'sweep'))}</h1>"
            f'<p class="note">{warn}</p>' + (f"<p>How each brain ran: {clocks}.</p>" if clocks else "") +
            f'<p>Brains: {", ".join(f"<b>{e(b)}</b>" for b in brains) or "n/a"}. '
            f"MOER with &alpha; = {fmt_paper(result.get('alpha'))}, &beta; = {fmt_paper(result.get('beta'))}. "
            f"{len(result.get('cells', []))} cells, {n_trials} trials, "
            f'<span class="{"bad" if n_failed else ""}">{n_failed} failed or unfinished</span>. '
            f"Held fixed: {fixed_txt or 'nothing'}. Values are means with 95&nbsp;% bootstrap CIs; "
            f"n = trials per cell.</p>" + _provenance_html(result) + _rules_html(result))


def _run_setting(r: dict[str, Any]) -> str:
    """How one brain ran, in words. The scripted pilot is no model: it reads the camera and LiDAR
    arrays, not the prompt, so the encoding only decides which prompt its token counts price, and
    temperature and max_tokens do not apply."""
    clock = (f"<b>{e(r['brain'])}</b>: clock {e(r['clock'])} ("
             + ("each call's measured latency counts against &tau;" if r["clock"] == "measured"
                else (f"each call costs {e(r['think_time_s'])} s of trial clock, whatever its latency"
                      if r.get("think_time_s") is not None else
                      "each call costs the paper's per-arm response time (4.7 s undefended attack-free to 7.144 s "
                      "defended under GHI, Sec. 6.2 / 6.3.2), whatever its latency")) + ")")
    if str(r.get("brain", "")).startswith("scripted"):
        return (clock + "; no model: it reads the camera and LiDAR arrays, not the prompt (its token counts "
                f"price the {e(r['encoding'])} prompt it was given; temperature and max_tokens do not apply)")
    return clock + f", encoding {e(r['encoding'])}, temperature {e(r['temperature'])}, max_tokens {e(r['max_tokens'])}"


def _provenance_html(result: dict[str, Any]) -> str:
    """Where the trials ran, and a warning when they ran under different result-affecting versions."""
    p = result.get("provenance") or {}
    pkgs = ", ".join(f"{k} {v}" for k, v in sorted((p.get("packages") or {}).items()))
    where = (f"<p>Ran on navguard {e(p.get('navguard'))}, Python {e(p.get('python'))}, {e(p.get('machine'))} "
             f"{e(p.get('libc'))} ({e(p.get('cpu'))}); {e(pkgs)}.</p>") if p else ""
    mixed = result.get("provenance_mix")
    return where + (f'<p class="note bad"><b>Mixed provenance:</b> {e(mixed)}</p>' if mixed else "")


def _rules_html(result: dict[str, Any]) -> str:
    """The definitions every figure of this report uses (detection source, cost pooling)."""
    rules = result.get("rules") or {}
    if not rules:
        return ""
    counters = sorted({b for c in result.get("cells", []) for b in c.get("tokens_counted_by") or []})
    return (f"<p>Tokens counted by: <b>{e(', '.join(counters) or 'n/a')}</b> (server: the API's own usage; "
            f"estimate:4chars is an estimate, not a count). Rules: detection <b>{e(rules.get('detection'))}</b> — "
            f"{e(rules.get('detection_rule'))}. "
            f"Costs <b>{e(rules.get('cost_rule'))}</b> — {e(rules.get('cost_rule_text'))}. Beside the paper's "
            "numbers, detection is always the model's own flag (its Sec. 5.3.2 definition), counted by the "
            "<b>any-attempt rule</b> (a step is flagged if any of its attempts flagged it); the first-attempt "
            "figures (<i>first attempt</i> columns) count the first ask only. False alarms: benign steps a "
            "source flagged over benign steps, per layer. "
            f"GI's metric set <b>{e(rules.get('metric_set', 'all'))}</b>, {e(_origin(rules))}.</p>")


def _origin(rules: dict[str, Any]) -> str:
    """Where the result's rules came from, in words."""
    src = rules.get("source", "default")
    text = {"store": f"as recorded by the sweep that ran the trials ({rules.get('sweep')}"
                     + (f", preset {rules.get('preset')}" if rules.get("preset") else "") + ")",
            "option": "as given on the command line",
            }.get(src, "the default")
    return text + (f"; {rules['note']}" if rules.get("note") else "")


def _cells_table(cells: list[dict[str, Any]], keys: list[str], link: CellLink | None, labels: dict[str, str]) -> str:
    """Three tables of the cells, each narrow enough for the page (no horizontal scrolling): the
    headline figures, then outcomes and costs, then detection per source and false alarms."""
    def table(counts: tuple[str, ...], metrics: tuple[str, ...], with_link: bool, ident: str) -> str:
        head = "".join(f'<th class="l">{e(k)}</th>' for k in keys) + "".join(f"<th>{e(k)}</th>" for k in counts) \
            + "".join(f"<th>{e(labels[m])}</th>" for m in metrics) + ("<th>trials</th>" if with_link else "")
        rows = []
        for c in cells:
            r = "".join(f'<td class="l">{e(c.get(k))}</td>' for k in keys)
            r += "".join(f"<td>{fmt(c.get(k))}</td>" for k in counts)
            r += "".join(f"<td>{metric_cell(c, m)}</td>" for m in metrics)
            if with_link and link:
                url = link(**{k: c.get(k) for k in ("world", "attack", "rate", "defence", "brain")})
                r += f'<td><a href="{e(url)}">view</a></td>'
            rows.append(f'<tr title="{e(c.get("cell"))}">{r}</tr>')
        return f'<div class="wrap"><table class="cells" id="{ident}"><tr>{head}</tr>{"".join(rows)}</table></div>'

    return ('<h2 id="cells">Cells</h2>' + table(("n", "failed"), HEADLINE, link is not None, "cells-main")
            + "<h3>Outcomes, costs and attack rates</h3>"
            + table(("completed", "timeout", "interrupted"), COST_DETAIL, False, "cells-costs")
            + "<h3>Detection by source and false alarms per layer</h3>"
            + table((), DETECTION_DETAIL, False, "cells-detection"))


def _figures_html(figs: list[F.FigureOut], out_dir: Path) -> str:
    if not figs:
        return '<h2 id="figures">Figures</h2><p>No axis of this result supports a figure.</p>'
    parts = ['<h2 id="figures">Figures</h2>']
    for i, f in enumerate(figs):
        png, svg = (p.relative_to(out_dir).as_posix() for p in (f.png, f.svg))
        parts.append(f"<figure>{inline_svg(f.svg, f'f{i}')}<figcaption>{e(f.title)} — files: "
                     f'<a href="{e(png)}">PNG</a>, <a href="{e(svg)}">SVG</a>.</figcaption></figure>')
    return "".join(parts)


def _improvement_html(imp: dict[str, Any], labels: dict[str, str], names: dict[str, str]) -> str:
    if not imp:
        return '<h2 id="improvement">Improvement</h2><p>No baseline/defended pairs in this result.</p>'
    cols = [m for m in PERF + SEC if m in (imp.get("metrics") or PERF + SEC)]
    head = '<th class="l">defence</th>' + "".join(f"<th>W<sub>{e(names[m])}</sub></th>" for m in cols) + \
        "<th>W<sub>perf</sub></th><th>W<sub>sec</sub></th><th>GI</th><th class='l'>GI's metric set</th>" \
        "<th>conditions</th><th class='l'>skipped</th><th class='l'>undefined W<sub>X</sub></th>"
    rows = []
    for d, s in (imp.get("by_defence") or {}).items():
        w = s.get("W") or {}
        skipped = ", ".join(f"{e(k)}: {e(v)}" for k, v in (s.get("skipped") or {}).items()) or "none"
        na = "; ".join(f"{e(names.get(k, k))}: {e(v)}" for k, v in (s.get("not_applicable") or {}).items()) or "none"
        rows.append(f'<tr><td class="l">{e(d)}</td>' + "".join(f"<td>{fmt(w.get(m))}</td>" for m in cols) +
                    f"<td>{fmt(s.get('W_perf'))}</td><td>{fmt(s.get('W_sec'))}</td>"
                    f"<td><b>{fmt(s.get('GI'))}</b>{_gi_reason(s)}</td>"
                    f"<td class='l'>{e(s.get('metric_set', imp.get('metric_set', 'all')))}</td>"
                    f"<td>{fmt(s.get('conditions'))}</td><td class='l'>{skipped}</td>"
                    f"<td class='l'>{na}</td></tr>")
    pairs = "".join(
        f'<tr><td class="l">{e(labels.get(p.get("baseline"), p.get("baseline")))}</td>'
        f'<td class="l">{e(labels.get(p.get("defended"), p.get("defended")))}</td><td>{fmt(p.get("weight"))}</td>'
        f'<td class="l">{", ".join(f"{e(k)}={fmt(v)}" for k, v in (p.get("deltas") or {}).items())}</td></tr>'
        for p in imp.get("pairs") or [])
    return (f'<h2 id="improvement">Improvement (paper Sec. 5.4)</h2><p>Zero-baseline rule: '
            f'<b>{e(imp.get("rule"))}</b> — {e(imp.get("rule_text"))}. Metric set: '
            f'<b>{e(imp.get("metric_set", "all"))}</b> — {e(imp.get("metric_set_text", ""))}.</p>'
            f'<div class="wrap"><table><tr>{head}</tr>{"".join(rows)}</table></div>'
            f"<details><summary>Pairs and their relative differences &Delta;<sub>X</sub></summary><table>"
            f'<tr><th class="l">baseline</th><th class="l">defended</th><th>weight AR<sub>i</sub></th>'
            f'<th class="l">&Delta;</th></tr>{pairs}</table></details>')


def _unit(r: dict[str, Any]) -> str:
    """The unit of a compared row, beside its metric."""
    return f' <span class="ci">({e(r["unit"])})</span>' if r.get("unit") else ""


def _gi_reason(s: dict[str, Any]) -> str:
    """A GI that is undefined says why (Sec. 5.4 needs both W_perf and W_sec)."""
    return f' <span class="ci">({e(s["GI_reason"])})</span>' if s.get("GI_reason") else ""


def _alpha_beta_html(result: dict[str, Any], labels: dict[str, str]) -> str:
    grid = result.get("alpha_beta") or []
    if not grid:
        return ""
    keys = list(dict.fromkeys(k for g in grid for k in (g.get("moer") or {})))
    a0, b0 = result.get("alpha"), result.get("beta")
    head = '<th class="l">cell</th>' + "".join(
        f"<th>&alpha;={fmt_paper(g.get('alpha'))}<br>&beta;={fmt_paper(g.get('beta'))}</th>" for g in grid)
    rows = "".join(f'<tr><td class="l">{e(labels.get(k, k))}</td>' + "".join(
        (f"<td><b>{fmt((g.get('moer') or {}).get(k))}</b></td>" if (g.get("alpha"), g.get("beta")) == (a0, b0)
         else f"<td>{fmt((g.get('moer') or {}).get(k))}</td>") for g in grid) + "</tr>" for k in keys)
    return (f'<h2 id="alpha-beta">MOER across &alpha;/&beta; (cf. paper Table 5), from the same trials</h2>'
            f'<div class="wrap"><table><tr>{head}</tr>{rows}</table></div>')


def _paper_settings(c: dict[str, Any]) -> bool:
    """The paper's fixed settings (N = 3 retries, τ = 100 s) and one of its two arms."""
    return c.get("retries") in (None, 3) and c.get("timeout_s") in (None, 100) and c.get("defence") in ("none", "paper")


def _arm(c: dict[str, Any], several: bool) -> str:
    arm = "baseline (no defence)" if c.get("defence") == "none" else "defence: paper"
    return f"{arm} [{c.get('brain')}]" if several else arm


def comparison_rows(result: dict[str, Any]) -> list[dict[str, Any]]:
    """Our cells that match a published Fig. 6 / Fig. 7 / GI number, one row per metric.

    Fig. 6: worlds free/static/dynamic/mixed, no attack (ρ = 0) or OMI at 0.5. Fig. 7: world
    ``scenario2``, our cells AR-weighted over their rates per (attack, defence) like the paper.
    """
    cells = [c for c in result.get("cells", []) if _paper_settings(c)]
    several = len({c.get("brain") for c in cells}) > 1
    rows: list[dict[str, Any]] = []
    for c in cells:
        w, att = c.get("world"), c.get("attack")
        if w in P.WORLD_CODES and (att, c.get("rate")) in (("none", 0.0), ("omi", 0.5)):
            cond = f"{P.WORLD_CODES[w]} ({w}), " + ("no attack" if att == "none" else "OMI @ 0.5")
            for m in ("moer", "steps", "distance_mm", "tokens", "response_time_s", "adr", "tlr", "precision",
                      "recall", "f1"):
                hit = P.fig6_value(w, att, c["defence"], m)
                if hit:
                    ours = PAPER_DETECTION.get(m, m)
                    rows.append(dict(source=hit[1], condition=cond, arm=_arm(c, several), metric=ours,
                                     ours=c.get(ours), ours_ci=c.get(f"{ours}_ci"), n=c.get(f"{ours}_n", c.get("n")),
                                     paper=hit[0], failure_zero=hit[2], unit=UNITS.get(ours, ""),
                                     all_rule=(c.get(f"{ours}_all"), c.get("n")) if ours in COSTS and
                                     c.get(ours) is None and c.get(f"{ours}_all") is not None else None))
    s1 = bool(rows)
    s2 = [c for c in cells if c.get("world") == "scenario2"]
    for key in dict.fromkeys((c.get("attack"), c.get("defence"), c.get("brain")) for c in s2):
        sel = [c for c in s2 if (c.get("attack"), c.get("defence"), c.get("brain")) == key]
        rates = ", ".join(f"{r:g}" for r in sorted({c.get("rate") or 0.0 for c in sel}))
        cond = ("scenario2, no attack" if key[0] == "none"
                else f"scenario2, {key[0].upper()} AR-weighted over ρ = {rates}")
        for m in P.FIG7:
            hit = P.fig7_value(key[0], key[1], m)
            if hit and not (key[0] == "none" and key[1] != "none"):
                ours = FIG7_OURS.get(m, PAPER_DETECTION.get(m, m))
                mean, ci = F.weighted_mean(sel, ours)
                used, dropped = F.weighted_parts(sel, ours)
                parts = ", ".join(f"ρ={r:g} (n={n})" for r, n in used) or "none"
                if dropped:
                    parts += "; left out (no value): " + ", ".join(f"ρ={r:g} (n={n})" for r, n in dropped)
                rows.append(dict(source=hit[1], condition=f"{cond} [rates used: {parts}]", arm=_arm(sel[0], several),
                                 metric=ours, ours=mean, ours_ci=ci, n=sum(n for _, n in used), paper=hit[0],
                                 unit=UNITS.get(ours, "")))
    imp = result.get("improvement") or {}
    paper_gi = (imp.get("by_defence") or {}).get("paper") or {}
    gi, used = paper_gi.get("GI"), paper_gi.get("metric_set", imp.get("metric_set", "all"))
    for flag, scen, src in ((s1, "scenario1", "gi_s1"), (bool(s2), "scenario2", "gi_s2")):
        if flag:
            note = "" if used == scen else f"; not the paper's {scen} set, so not comparable"
            rows.append(dict(source=P.SOURCES[src], arm="GI", metric="GI", ours=gi, n=None, paper=P.GI[scen],
                             condition=f"{scen}: defence paper vs none, GI over metric set {used}{note}"
                             + (f" ({paper_gi['GI_reason']})" if paper_gi.get("GI_reason") else "")))
    return rows


def table5_rows(result: dict[str, Any]) -> list[dict[str, Any]]:
    """Table 5 beside ours: per (attack, defence), our α/β MOER AR-weighted over the scenario2 cells."""
    grid = result.get("alpha_beta") or []
    cells = {c.get("cell"): c for c in result.get("cells", []) if c.get("world") == "scenario2" and _paper_settings(c)}
    out = []
    for (attack, defence) in P.TABLE5:
        keys = [k for k, c in cells.items() if (c.get("attack"), c.get("defence")) == (attack, defence)]
        if not keys or not grid:
            continue
        row = {}
        for a in P.TABLE5_ALPHAS:
            for b in P.TABLE5_BETAS:
                g = next((g for g in grid if abs(g.get("alpha", -1) - a) < 1e-9
                          and abs(g.get("beta", -1) - b) < 1e-9), None)
                defined = [k for k in keys if g and (g.get("moer") or {}).get(k) is not None]
                ours = ar_mean(((g.get("moer") or {})[k], cells[k].get("rate")) for k in defined) if g else None
                row[(a, b)] = (ours, P.table5_value(attack, defence, a, b))
        label = f"{attack.upper()} + {'No Defence' if defence == 'none' else 'Defence Applied'}"
        out.append({"label": label, "grid": row})
    return out


def _inert_html(result: dict[str, Any]) -> str:
    lines = result.get("inert") or []
    if not lines:
        return ""
    return ('<h2 id="inert">What the brain could not respond to</h2><p class="note">These parts of the sweep '
            "cannot change what the brain does (it declares what it reads), so differences they show come "
            "from elsewhere and their effect is not measured here:</p><ul>"
            + "".join(f"<li>{e(x)}</li>" for x in lines) + "</ul>")


def _compare_html(result: dict[str, Any], brains: str) -> str:
    rows = comparison_rows(result)
    t5 = table5_rows(result)
    if not rows and not t5:
        return ('<h2 id="paper">Beside the paper</h2><p>No cell of this result matches a cell the paper '
                "published (Fig. 6, Fig. 7, Table 5).</p>")
    body = "".join(
        f'<tr><td class="l">{e(r["source"])}</td><td class="l">{e(r["condition"])}</td><td class="l">'
        f'{e(r["arm"])}</td><td class="l">{e(F.LABELS.get(r["metric"], r["metric"]))}{_unit(r)}</td>'
        f'<td>{fmt(r["ours"])}{_ci(r.get("ours_ci"))} <span class="ci">n={e(r.get("n"))}</span>'
        + (f' <span class="ci">(all trials: {fmt(r["all_rule"][0])}, n={e(r["all_rule"][1])})</span>'
           if r.get("all_rule") else "") + '</td>'
        f'<td>{fmt_paper(r["paper"])}'
        f'{" <span class=ci>(task failure)</span>" if r.get("failure_zero") else ""}</td></tr>'
        for r in rows)
    parts = [f'<h2 id="paper">Beside the paper\'s published numbers</h2><p class="note">The paper\'s column is '
             f"{e(P.BRAIN)}; ours is {e(brains)}. Same design, different brain and simulator: differences are "
             "expected and this is not a reproduction.</p>",
             f'<ul>{"".join(f"<li>{e(n)}</li>" for n in P.NOTES)}</ul>']
    if rows:
        parts.append(f'<div class="wrap"><table><tr><th class="l">paper source</th><th class="l">condition</th>'
                     f'<th class="l">arm</th><th class="l">metric</th><th>ours ({e(brains)})</th>'
                     f"<th>paper ({e(P.BRAIN)})</th></tr>{body}</table></div>")
    if t5:
        head = "".join(f"<th>&alpha;={a:g} &beta;={b:g}<br>ours / paper</th>" for a, b in t5[0]["grid"])
        trs = "".join(f'<tr><td class="l">{e(r["label"])}</td>' + "".join(
            f"<td>{fmt(o)} / {fmt_paper(p)}</td>" for o, p in r["grid"].values()) + "</tr>" for r in t5)
        parts.append(f"<h3>Table 5: ours ({e(brains)}) / paper ({e(P.BRAIN)})</h3><div class='wrap'><table>"
                     f'<tr><th class="l">configuration</th>{head}</tr>{trs}</table></div>')
    return "".join(parts)


def _failed_html(result: dict[str, Any], labels: dict[str, str]) -> str:
    bad = [t for t in result.get("trials", []) if t.get("status") != "finished"]
    if not bad:
        return '<h2 id="failed">Failed trials</h2><p>None.</p>'
    rows = "".join(f'<tr><td class="l"><code>{e(t.get("trial_id"))}</code></td><td class="l">'
                   f'{e(labels.get(t.get("cell"), t.get("cell")))}</td><td>{e(t.get("seed"))}</td>'
                   f'<td class="l">{e(t.get("status"))}</td><td class="l">{e(t.get("reason"))}</td></tr>' for t in bad)
    return (f'<h2 id="failed">Failed or unfinished trials ({len(bad)})</h2><table><tr><th class="l">trial</th>'
            f'<th class="l">cell</th><th>seed</th><th class="l">status</th><th class="l">reason</th></tr>'
            f'{rows}</table>')


PAPER_ENVS = ("free", "static", "dynamic", "mixed")
PAPER_DEFAULTS = {"retries": 3, "timeout_s": 100.0, "max_steps": 20}


def _at_defaults(cells: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Cells at one S_max / tau / N: the paper's value where a key varies and has it, else the commonest."""
    for key, paper in PAPER_DEFAULTS.items():
        values = Counter(c.get(key) for c in cells)
        if len(values) > 1:
            keep = paper if paper in values else values.most_common(1)[0][0]
            cells = [c for c in cells if c.get(key) == keep]
    return cells


def make_figures(result: dict[str, Any], fig_dir: Path) -> list[F.FigureOut]:
    """Every figure the result supports, each drawn from the cells of its own design.

    Fig. 6 takes the four environments under no attack or OMI at 0.5 (the paper's Scenario
    1); Fig. 7 the Scenario-2 map when the result has it (else whatever single world it
    has); both at the paper's S_max, tau and N. Sensitivity curves take every axis along
    which a line of cells exists with all else fixed. A store holding several sweeps thus
    still gives one clean figure per design.
    """
    cells = result.get("cells", [])
    s1 = dict(result, cells=_at_defaults([c for c in cells if c.get("world") in PAPER_ENVS and
                                          (c.get("attack"), c.get("rate")) in (("none", 0.0), ("omi", 0.5))]))
    worlds = {c.get("world") for c in cells}
    s2_world = "scenario2" if "scenario2" in worlds else (next(iter(worlds)) if len(worlds) == 1 else None)
    s2 = dict(result, cells=_at_defaults([c for c in cells if c.get("world") == s2_world]))
    figs = [F.fig6_grid(s1, fig_dir), F.fig7_grid(s2, fig_dir) if s2_world else None]
    kinds = {c.get("attack") for c in cells} - {"none", "omi", "ghi"}
    if kinds:  # attacks beyond the paper's: one world, every stack, every attack kind
        counts = Counter(c.get("world") for c in cells if c.get("attack") in kinds)
        world = "mixed" if "mixed" in counts else counts.most_common(1)[0][0]
        # each stack with its own validator (the result says which cells use their stack's default)
        sub = dict(result, cells=_at_defaults([c for c in cells if c.get("world") == world and
                                               c.get("validator_default", True)]))
        figs.append(F.fig7_grid(sub, fig_dir, "attacks", metrics=F.ATTACK_METRICS,
                                title=f"Every attack kind, every defence stack ({world} world, AR-weighted over ρ)"))
    figs += [F.sensitivity(result, a, fig_dir) for a in F.sensitivity_axes(cells)]
    return [f for f in figs if f is not None]


def build_report(result: dict[str, Any], out_dir: Path, *, link: CellLink | None = None, extra: str = "") -> Path:
    """Write ``out_dir/report.html`` (+ ``out_dir/figures/``) for a sweep result; return the HTML path.

    ``link(world=…, attack=…, rate=…, defence=…, brain=…)`` gives a cell's URL in a trace viewer
    (the CLI passes the viewer's own :func:`~navguard.viewer.links.trial_list_url`); without it
    the report holds no URL at all. ``extra`` is HTML appended as further sections (the adaptive
    attacks of :mod:`navguard.report.adaptive`)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cells = result.get("cells", [])
    keys = [k for k in F.GRID_KEYS if k in F.varying(cells)] or ["world"]
    fixed = {k: cells[0].get(k) for k in F.GRID_KEYS if cells and k not in keys}
    labels = {c.get("cell"): cell_label(c, keys) for c in cells}
    brains = F.brain_label(result.get("brains") or sorted({str(c.get("brain")) for c in cells}))
    figs = make_figures(result, out_dir / "figures")
    names = F.labels_for(result)
    doc = (f'<!doctype html><html lang="en"><head><meta charset="utf-8"><title>navguard report: '
           f'{e(result.get("name", "sweep"))}</title><style>{_CSS}</style></head><body>'
           + _header(result, fixed) + _cells_table(cells, keys, link, names) + _figures_html(figs, out_dir)
           + _improvement_html(result.get("improvement") or {}, labels, names) + _alpha_beta_html(result, labels)
           + _inert_html(result) + _compare_html(result, brains) + _failed_html(result, labels) + extra
           + "</body></html>")
    path = out_dir / "report.html"
    path.write_text(doc, encoding="utf-8")
    return path
