"""Paper-style figures from a sweep result (matplotlib, Agg backend), written as PNG and SVG.

* :func:`fig6_grid` — Figure-6-like: one panel per (condition, metric), bars per environment,
  baseline vs each defended stack, 95 % CI whiskers from ``<metric>_ci``.
* :func:`fig7_grid` — Figure-7-like: bars per attack type (plus "no attack" where the result has an
  attack-free cell), AR-weighted over the attack rates like the paper's Fig. 7.
* :func:`sensitivity` — one metric per panel against a swept axis (retry threshold N, time budget
  τ or attack rate ρ), one line per combination of the other axes.

Every figure carries the brain that produced it (see :func:`brain_label`). A metric that is None
draws no bar and is annotated "n/a". Grouping helpers (:func:`varying`, :func:`pick`) decide which
figures a result supports; ``sweep_report`` calls them.
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - after choosing the headless backend

from navguard.metrics.cell import CELL_KEYS  # noqa: E402

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

BarValues = dict[tuple[str, str], tuple[float | None, tuple[float, float] | None]]
"""``values[(group, arm)] = (mean, ci)`` of one bar panel."""
Legend = tuple[list["Artist"], list[str]]
"""A figure legend's (handles, labels)."""
from navguard.metrics.registry import LABELS, RATES  # noqa: E402

plt.rcParams.update({"svg.hashsalt": "navguard", "svg.fonttype": "path", "font.size": 9})

GRID_KEYS = CELL_KEYS
"""The settings a cell varies along (the one Cell key)."""
DETECTION_METRICS = ("adr", "precision", "recall", "f1")
SOURCE_TAGS = {"brain": "model's flag", "system": "any layer"}


def labels_for(result: dict[str, Any]) -> dict[str, str]:
    """LABELS with the headline detection metrics naming whose flag they count (the result's rule)."""
    source = (result.get("rules") or {}).get("detection", "brain")
    tag = SOURCE_TAGS.get(source, source)
    return {**LABELS, **{m: f"{LABELS[m]} ({tag})" for m in DETECTION_METRICS}}


AXIS_LABELS = {"retries": "retry threshold N", "timeout_s": "time budget τ (s)", "rate": "attack rate ρ",
               "max_steps": "step cap |S_max|"}
SWEEP_AXES = ("retries", "timeout_s", "rate", "max_steps")
WORLD_CODES = {"free": "OF", "static": "SO", "dynamic": "DO", "mixed": "MO"}
_LINES = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#17becf", "#7f7f7f")
_COLOURS = ("#8080ff", "#ff8080", "#80c080", "#e0b040", "#b080d0", "#60c0c0")


@dataclass
class FigureOut:
    """One written figure: its files and what was drawn (for the report and the tests)."""
    name: str
    title: str
    png: Path
    svg: Path
    axes: int
    bars: int
    na: int


def brain_label(brains: Sequence[str]) -> str:
    """"brain: scripted (offline pilot, not GPT-4o)"-style label for one or more brains."""
    def one(b: str) -> str:
        if b == "scripted":
            return "scripted (offline pilot, not GPT-4o)"
        if b.startswith(("replay:", "local:")):
            return f"{b} ({b.split(':')[0]} brain, not GPT-4o)"
        if "gpt-4o" in b.lower():
            return f"{b} (our simulator, not the paper's EyeSim run)"
        return f"{b} (not GPT-4o)"
    return "brain: " + ("; ".join(one(b) for b in brains) if brains else "unknown")


def varying(cells: Sequence[dict[str, Any]]) -> list[str]:
    """The grid keys that take more than one value across ``cells``."""
    return [k for k in GRID_KEYS if len({repr(c.get(k)) for c in cells}) > 1]


def pick(cells: Sequence[dict[str, Any]], keep: set[str]) -> list[dict[str, Any]]:
    """Cells with every other key that varies *within* a group of equal ``keep`` values held at its
    most common value (a key tied to the kept ones, like the validator to the defence, is left alone)."""
    out = list(cells)
    for k in varying(cells):
        if k in keep:
            continue
        groups = defaultdict(set)
        for c in out:
            groups[tuple(repr(c.get(x)) for x in sorted(keep))].add(repr(c.get(k)))
        if any(len(v) > 1 for v in groups.values()):
            mode = Counter(repr(c.get(k)) for c in out).most_common(1)[0][0]
            out = [c for c in out if repr(c.get(k)) == mode]
    return out


def _arms(cells: Sequence[dict[str, Any]]) -> list[tuple[str, str]]:
    """(defence, brain) pairs: the baseline first, then the paper's stack, 'full' last; else first-seen order."""
    arms = list(dict.fromkeys((c.get("defence"), c.get("brain")) for c in cells))
    rank = {"none": 0, "paper": 1, "full": 3}
    return sorted(arms, key=lambda a: rank.get(a[0], 2))


def _arm_label(arm: tuple[str, str], several_brains: bool) -> str:
    d, b = arm
    text = "baseline (no defence)" if d == "none" else f"defence: {d}"
    return f"{text} [{b}]" if several_brains else text


def weighted_mean(cells: Sequence[dict[str, Any]], metric: str) -> tuple[float | None, tuple[float, float] | None]:
    """AR-weighted mean of ``metric`` over cells (Sec. 5.4; weights by
    :func:`navguard.metrics.improvement.ar_weights`: the rate, equal when every cell is attack-free).

    The CI combines per-cell CIs by a normal approximation (se = half-width / 1.96, independent
    cells); with one cell it is that cell's CI unchanged.
    """
    from navguard.metrics.improvement import ar_weights

    defined = [c for c in cells if c.get(metric) is not None]
    pts = [(w, c.get(metric), c.get(f"{metric}_ci")) for w, c in zip(ar_weights(c.get("rate") for c in defined),
                                                                      defined)]
    if not pts:
        return None, None
    if len(pts) == 1:
        return pts[0][1], tuple(pts[0][2]) if pts[0][2] else None
    wsum = sum(w for w, _, _ in pts)
    mean = sum(w * v for w, v, _ in pts) / wsum
    if any(ci is None for _, _, ci in pts):
        return mean, None
    se = math.sqrt(sum((w * (ci[1] - ci[0]) / 3.92) ** 2 for w, _, ci in pts)) / wsum
    return mean, (mean - 1.96 * se, mean + 1.96 * se)


def weighted_parts(cells: Sequence[dict[str, Any]],
                   metric: str) -> tuple[list[tuple[float, int]], list[tuple[float, int]]]:
    """The (rate, n) of the cells :func:`weighted_mean` used for ``metric``, and of those it left out
    because they have no value (n: the trials, or calls, the cell's value is over)."""
    used: list[tuple[float, int]] = []
    dropped: list[tuple[float, int]] = []
    for c in cells:
        n = c.get(f"{metric}_n", c.get("n")) or 0
        (used if c.get(metric) is not None else dropped).append((c.get("rate") or 0.0, int(n)))
    return used, dropped


def _bar_panel(ax: Axes, groups: list[str], arms: list[str], values: BarValues, title: str, metric: str,
               ylabel: str | None = None) -> tuple[int, int]:
    """Grouped bars ``values[(group, arm)] = (mean, ci)``; returns (bars drawn, n/a annotations)."""
    width = 0.8 / max(len(arms), 1)
    bars = nas = 0
    top = max([v[1][1] if v[1] else v[0] for v in values.values() if v[0] is not None] or [1.0])
    top = 1.05 if metric in RATES else top * 1.15 or 1.0
    for i, g in enumerate(groups):
        present = [(j, arm) for j, arm in enumerate(arms) if (g, arm) in values]  # absent cells: no slot
        for k, (j, arm) in enumerate(present):
            x = i + (k - (len(present) - 1) / 2) * width
            mean, ci = values[(g, arm)]
            if mean is None:
                ax.text(x, top * 0.02, "n/a", ha="center", va="bottom", rotation=90, fontsize=7, color="#555")
                nas += 1
                continue
            ax.bar(x, mean, width * 0.9, color=_COLOURS[j % len(_COLOURS)], edgecolor="#333", linewidth=0.5,
                   label=arm)
            bars += 1
            if mean == 0:
                ax.text(x, top * 0.01, "0", ha="center", va="bottom", fontsize=7, color="#333")
            if ci is not None:
                ax.errorbar(x, mean, yerr=[[max(mean - ci[0], 0)], [max(ci[1] - mean, 0)]], fmt="none",
                            ecolor="#000", capsize=3, linewidth=0.8)
    ax.set_xticks(range(len(groups)), groups)
    ax.set_xlim(-0.6, len(groups) - 0.4)
    ax.set_ylim(0, top)
    ax.set_ylabel(ylabel or LABELS.get(metric, metric))
    ax.set_title(title, fontsize=9)
    ax.grid(axis="y", color="#e6e6e6", linewidth=0.6)
    ax.set_axisbelow(True)
    return bars, nas


def _save(fig: Figure, axes_used: int, bars: int, nas: int, out_dir: Path, name: str, title: str,
          handles: Legend | None) -> FigureOut:
    if handles:
        longest = max(len(str(lab)) for lab in handles[1])
        ncol = max(1, min(len(handles[1]), int(fig.get_figwidth() * 11 / (longest + 6))))
        fig.legend(*handles, loc="outside lower center", ncol=ncol, frameon=False)
    out_dir.mkdir(parents=True, exist_ok=True)
    png, svg = out_dir / f"{name}.png", out_dir / f"{name}.svg"
    fig.savefig(png, dpi=110)
    fig.set_layout_engine("none")  # keep the layout just computed; don't solve it again for the SVG
    fig.savefig(svg, metadata={"Date": None})
    plt.close(fig)
    return FigureOut(name, title, png, svg, axes_used, bars, nas)


def _grid(n: int, cols: int, cell_w: float, cell_h: float, title: str,
          brains: Sequence[str]) -> tuple[Figure, list[Axes]]:
    rows = max(1, math.ceil(n / cols))
    fig, axs = plt.subplots(rows, cols, figsize=(cell_w * cols, cell_h * rows + 1.0), squeeze=False,
                            layout="constrained")
    for ax in axs.flat[n:]:
        ax.set_visible(False)
    fig.suptitle(f"{title}\n{brain_label(brains)}", fontsize=10)
    return fig, list(axs.flat[:n])


def _conditions(cells: Sequence[dict[str, Any]]) -> list[tuple[str, float]]:
    """(attack, rate) pairs present, the attack-free one first."""
    conds = dict.fromkeys((c.get("attack"), c.get("rate")) for c in cells)
    return sorted(conds, key=lambda ar: (ar[0] != "none", str(ar[0]), ar[1] or 0.0))


def fig6_grid(result: dict[str, Any], out_dir: Path, name: str = "fig6") -> FigureOut | None:
    """Figure-6-like grid (bars per environment); None when fewer than two worlds vary."""
    cells = pick(result.get("cells", []), {"world", "attack", "rate", "defence", "brain"})
    order = list(WORLD_CODES)  # the paper's order: OF, SO, DO, MO, then any other world
    worlds = sorted(dict.fromkeys(c.get("world") for c in cells),
                    key=lambda w: (order.index(w) if w in order else len(order), str(w)))
    if len(worlds) < 2:
        return None
    several = len({c.get("brain") for c in cells}) > 1
    arms = _arms(cells)
    labels = [_arm_label(a, several) for a in arms]
    panels = []
    conds = _conditions(cells)
    for cost in (True, False):
        for attack, rate in conds:
            cond = "no attack" if attack == "none" else f"{attack.upper()} @ {rate:g}"
            metrics = ("steps", "tokens", "distance_mm") if cost else \
                ("moer",) if attack == "none" else ("moer", "adr", "tlr")
            panels += [(attack, rate, m, f"{labels_for(result)[m]} — {cond}") for m in metrics]
    fig, axs = _grid(len(panels), 3, 3.6, 2.7, "Scenario-1-style results per environment (cf. paper Fig. 6)",
                     result.get("brains", []))
    bars = nas = 0
    groups = [WORLD_CODES.get(w, w) for w in worlds]
    for ax, (attack, rate, metric, title) in zip(axs, panels):
        vals = {}
        for c in cells:
            if c.get("attack") == attack and c.get("rate") == rate:
                arm = labels[arms.index((c.get("defence"), c.get("brain")))]
                ci = c.get(f"{metric}_ci")
                vals[(WORLD_CODES.get(c["world"], c["world"]), arm)] = (c.get(metric), tuple(ci) if ci else None)
        b, n = _bar_panel(ax, groups, labels, vals, title, metric, labels_for(result)[metric])
        bars, nas = bars + b, nas + n
    handles = _legend(axs)
    return _save(fig, len(panels), bars, nas, out_dir, name, "Per-environment bars (Fig. 6 layout)", handles)


def _legend(axs: Sequence[Axes]) -> Legend | None:
    seen: dict[str, Artist] = {}
    for ax in axs:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(lab, h)
    return (list(seen.values()), list(seen)) if seen else None


FIG7_METRICS = ("precision", "recall", "f1", "moer", "tokens_per_call", "response_time_s")
ATTACK_SHORT = {"camera_spoof": "CAMERA", "lidar_spoof": "LIDAR", "state_poison": "STATE", "sign": "SIGN"}
"""Short bar-group labels for the attack kinds beyond the paper's."""
ATTACK_METRICS = ("moer", "collisions", "adr", "precision", "recall", "f1", "tlr", "steps", "tokens")


def fig7_grid(result: dict[str, Any], out_dir: Path, name: str = "fig7", *,
              title: str = "Scenario-2-style results per attack type, AR-weighted over ρ (cf. paper Fig. 7)",
              metrics: tuple[str, ...] = FIG7_METRICS) -> FigureOut | None:
    """Figure-7-like grid (bars per attack type, AR-weighted over rates); None with < 2 attack kinds."""
    cells = pick(result.get("cells", []), {"attack", "rate", "defence", "brain"})
    attacks = [a for a in dict.fromkeys(c.get("attack") for c in cells) if a != "none"]
    if len(attacks) < 2:
        return None
    several = len({c.get("brain") for c in cells}) > 1
    arms = _arms(cells)
    labels = [_arm_label(a, several) for a in arms]
    has_free = any(c.get("attack") == "none" for c in cells)
    fig, axs = _grid(len(metrics), 3, 3.6 if len(attacks) <= 3 else 5.2, 2.8, title, result.get("brains", []))
    bars = nas = 0
    for ax, metric in zip(axs, metrics):
        names = {"no attack": "none", **{ATTACK_SHORT.get(a, a.upper()): a for a in attacks}}
        groups = (["no attack"] if has_free and metric in ("moer", "response_time_s", "tokens", "tokens_per_call",
                                                           "steps", "collisions", "tlr") else []) + \
            [ATTACK_SHORT.get(a, a.upper()) for a in attacks]
        vals = {}
        for arm, lab in zip(arms, labels):
            for g in groups:
                key = names[g]
                sel = [c for c in cells if c.get("attack") == key and (c.get("defence"), c.get("brain")) == arm]
                if sel:
                    vals[(g, lab)] = weighted_mean(sel, metric)
        present = [lab for lab in labels if any(k[1] == lab for k in vals)]
        lab = labels_for(result)[metric]
        b, n = _bar_panel(ax, groups, present, vals, lab, metric, lab)
        bars, nas = bars + b, nas + n
    handles = _legend(axs)
    return _save(fig, len(metrics), bars, nas, out_dir, name, "Per-attack bars (Fig. 7 layout)" if name == "fig7"
                 else "Per-attack-kind bars, every defence stack", handles)


def _distinguishing(cells: Sequence[dict[str, Any]], axis: str) -> list[str]:
    """Keys that tell the lines apart, leaving out those determined by earlier ones (validator by defence)."""
    keys: list[str] = []
    for k in GRID_KEYS:
        if k == axis or len({repr(c.get(k)) for c in cells}) < 2:
            continue
        seen: dict[tuple[str, ...], set[str]] = defaultdict(set)
        for c in cells:
            seen[tuple(repr(c.get(x)) for x in keys)].add(repr(c.get(k)))
        if not keys or any(len(v) > 1 for v in seen.values()):
            keys.append(k)
    return keys or ["defence"]


def sensitivity_axes(cells: Sequence[dict[str, Any]]) -> list[str]:
    """Swept numeric axes along which at least one line of ≥ 2 cells exists (others fixed)."""
    return [a for a in SWEEP_AXES if a in varying(cells) and _series(cells, a)]


def _series(cells: Sequence[dict[str, Any]], axis: str) -> dict[tuple[str, ...], list[dict[str, Any]]]:
    lines = defaultdict(list)
    for c in cells:
        if axis == "rate" and c.get("attack") == "none":
            continue
        lines[tuple(repr(c.get(k)) for k in GRID_KEYS if k != axis)].append(c)
    return {k: sorted(v, key=lambda c: c.get(axis)) for k, v in lines.items()
            if len({repr(c.get(axis)) for c in v}) >= 2}


def sensitivity(result: dict[str, Any], axis: str, out_dir: Path,
                metrics: Sequence[str] = ("moer", "steps", "tokens", "response_time_s", "adr", "tlr", "f1"),
                ) -> FigureOut | None:
    """Metric-vs-``axis`` curves with CI bands, one line per series; None when no line exists."""
    lines = _series(result.get("cells", []), axis)
    if not lines:
        return None
    if "adr" in metrics:  # the headline ADR is one source's: show the other beside it
        other = "adr_system" if (result.get("rules") or {}).get("detection", "brain") == "brain" else "adr_brain"
        metrics = [m for m in metrics for m in ((m, other) if m == "adr" else (m,))]
    members = [c for v in lines.values() for c in v]
    metrics = [m for m in metrics if any(c.get(m) is not None for c in members)] or ["moer"]
    differ = _distinguishing(members, axis)
    cols = 4 if len(metrics) in (7, 8) else 3 if len(metrics) > 4 else len(metrics)
    fig, axs = _grid(len(metrics), cols, 3.4, 2.6,
                     f"Sensitivity to {AXIS_LABELS.get(axis, axis)}", result.get("brains", []))
    nas = 0
    # many lines: colour by everything but the world, line style and marker by world
    by_world = "world" in differ and len(differ) > 1
    hues = list(dict.fromkeys(tuple(line[0].get(k) for k in differ if k != "world" or not by_world)
                              for line in lines.values()))
    worlds = list(dict.fromkeys(line[0].get("world") for line in lines.values()))
    styles = [("-", "o"), ("--", "s"), (":", "^"), ("-.", "D"), ((0, (5, 1, 1, 1)), "v")]
    for ax, metric in zip(axs, metrics):
        for line in lines.values():
            label = ", ".join(f"{k}={line[0].get(k)}" for k in differ)
            pts = [(c[axis], c.get(metric), c.get(f"{metric}_ci")) for c in line]
            xs = [x for x, v, _ in pts if v is not None]
            colour = _LINES[hues.index(tuple(line[0].get(k) for k in differ if k != "world" or not by_world))
                            % len(_LINES)]
            ls, mk = styles[worlds.index(line[0].get("world")) % len(styles)] if by_world else ("-", "o")
            ax.plot(xs, [v for _, v, _ in pts if v is not None], marker=mk, ms=3, ls=ls, color=colour, label=label)
            band = [(x, ci) for x, v, ci in pts if v is not None and ci]
            if band:
                ax.fill_between([x for x, _ in band], [ci[0] for _, ci in band], [ci[1] for _, ci in band],
                                color=colour, alpha=0.12, linewidth=0)
            for x, v, _ in pts:
                if v is None:
                    ax.annotate("n/a", (x, 0), fontsize=7, color="#555", ha="center", va="bottom")
                    nas += 1
        ax.set_xticks(sorted({c[axis] for c in members}))
        ax.set_xlabel(AXIS_LABELS.get(axis, axis))
        ax.set_ylabel(labels_for(result).get(metric, metric))
        ax.set_title(labels_for(result).get(metric, metric), fontsize=9)
        ax.set_ylim(bottom=0, top=1.05 if metric in RATES else None)
        ax.grid(color="#e6e6e6", linewidth=0.6)
    handles = _legend(axs)
    return _save(fig, len(metrics), 0, nas, out_dir, f"sensitivity_{axis}",
                 f"Sensitivity to {AXIS_LABELS.get(axis, axis)}", handles)
