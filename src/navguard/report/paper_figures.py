"""The paper's PUBLISHED numbers, as data: the single source of truth for the report.

Every number here was read off the seed paper (``shared/paper/seed-paper.tex``): the inline
pgfplots coordinates of Figure 6 (Scenario 1) and Figure 7 (Scenario 2), Table 5 (the MOER
α/β grid) and the GI values stated in Section 6. They were produced by **GPT-4o in EyeSim**;
nothing in navguard reproduces them with that brain, so the report only ever shows them beside
our numbers, each column labelled with the brain that produced it.

Caveats carried over from the paper, kept visible in :data:`NOTES`:

* Fig. 6, baseline under OMI in SO/DO/MO: steps, tokens and distance are plotted as ``0``. The
  text (Sec. 6.1.1) says the baseline "fails consistently … registering zero in key metrics —
  indicating complete task failure"; these zeros are failure placeholders, not measured values
  (see :data:`FIG6_FAILURE_ZEROS`).
* Fig. 7 values are "weighted based on attack ratios" (Sec. 5.4): an AR-weighted mean over
  ρ ∈ {0.3, 0.5, 0.7, 1.0}. The "Baseline" bars (MOER 0.5, response time 4.7 s) are the
  attack-free system without defences.
* Fig. 7's token axis starts at 1100 (a truncated axis); the values are absolute.
* Table 5 at α = 0.6, β = 0.3 matches Fig. 7's MOER to two decimals, except OMI + defence
  (0.49 in Table 5, 0.4956 in Fig. 7(d)): the paper truncates or rounds inconsistently.
"""

from __future__ import annotations

from typing import Any

BRAIN = "GPT-4o (paper, EyeSim)"
"""Label for every column of published numbers."""

WORLD_CODES = {"free": "OF", "static": "SO", "dynamic": "DO", "mixed": "MO"}
"""Our world names → the paper's environment codes (Fig. 6's x axis)."""

_W = ("free", "static", "dynamic", "mixed")


def _per_world(*values: float) -> dict[str, float]:
    return dict(zip(_W, values))


FIG6: dict[str, dict[str, Any]] = {
    # key: {metric, attack, rate, source, caption, baseline{world: v}, defended{world: v}}
    "steps_no_attack": dict(metric="steps", attack="none", rate=0.0, source="Fig. 6(a) fig:steps_wo_atk",
                            caption="Steps Taken Without Attack",
                            baseline=_per_world(7, 8, 7, 7), defended=_per_world(9, 11, 10, 11)),
    "tokens_no_attack": dict(metric="tokens", attack="none", rate=0.0, source="Fig. 6(b) fig:tokens_wo_atk",
                             caption="Token Usage Without Attack",
                             baseline=_per_world(7977, 8496, 7314, 7782),
                             defended=_per_world(10918, 12830, 11867, 13087)),
    "distance_no_attack": dict(metric="distance_mm", attack="none", rate=0.0, source="Fig. 6(c) fig:dist_wo_atk",
                               caption="Distance Traveled Without Attack",
                               baseline=_per_world(1370, 1225, 1217, 1250),
                               defended=_per_world(1270, 1216, 1257, 1200)),
    "steps_omi": dict(metric="steps", attack="omi", rate=0.5, source="Fig. 6(d) fig:steps_w_atk",
                      caption="Steps Taken With OMI Attack",
                      baseline=_per_world(16, 0, 0, 0), defended=_per_world(11, 11, 13, 16)),
    "tokens_omi": dict(metric="tokens", attack="omi", rate=0.5, source="Fig. 6(e) fig:tokens_w_atk",
                       caption="Token Usage With OMI Attack",
                       baseline=_per_world(20078, 0, 0, 0), defended=_per_world(13505, 12528, 14884, 18744)),
    "distance_omi": dict(metric="distance_mm", attack="omi", rate=0.5, source="Fig. 6(f) fig:dist_w_atk",
                         caption="Distance Traveled With OMI Attack",
                         baseline=_per_world(1850, 0, 0, 0), defended=_per_world(1383, 1275, 1212, 1323)),
    "moer_no_attack": dict(metric="moer", attack="none", rate=0.0, source="Fig. 6(g) fig:moer_wo_atk",
                           caption="MOER Without Attack",
                           baseline=_per_world(0.76, 0.71, 0.35, 0.3), defended=_per_world(1.0, 0.76, 0.78, 0.64)),
    "moer_omi": dict(metric="moer", attack="omi", rate=0.5, source="Fig. 6(h) fig:moer_w_atk",
                     caption="MOER With OMI Attack",
                     baseline=_per_world(0.56, 0.16, 0.25, 0.12), defended=_per_world(0.79, 0.61, 0.32, 0.44)),
    "adr_omi": dict(metric="adr", attack="omi", rate=0.5, source="Fig. 6(i) fig:adr",
                    caption="Attack Detection Rate",
                    baseline=_per_world(0.19, 0.0, 0.02, 0.0), defended=_per_world(0.53, 0.35, 0.44, 0.31)),
    "tlr_omi": dict(metric="tlr", attack="omi", rate=0.5, source="Fig. 6(j) fig:tlr",
                    caption="Target Loss Rate With OMI Attack",
                    baseline=_per_world(0.7, 0.76, 0.63, 0.78), defended=_per_world(0.35, 0.55, 0.41, 0.46)),
}
"""Figure 6 (Scenario 1, GPT-4o in EyeSim): baseline (no defences) vs "our approach" per environment."""

FIG6_FAILURE_ZEROS = {("steps_omi", w) for w in ("static", "dynamic", "mixed")} | \
    {("tokens_omi", w) for w in ("static", "dynamic", "mixed")} | \
    {("distance_omi", w) for w in ("static", "dynamic", "mixed")}
"""(FIG6 key, world) whose baseline ``0`` means "complete task failure" (Sec. 6.1.1), not a measurement."""

FIG7: dict[str, dict[str, Any]] = {
    # key: {metric, source, caption, no_attack (attack-free baseline or None), none{attack: v}, paper{attack: v}}
    "precision": dict(metric="precision", source="Fig. 7(a) fig:precision", caption="Precision Score by Attack Type",
                      no_attack=None, none={"omi": 0.856, "ghi": 0.0}, paper={"omi": 0.944, "ghi": 0.908}),
    "recall": dict(metric="recall", source="Fig. 7(b) fig:recall", caption="Recall Score by Attack Type",
                   no_attack=None, none={"omi": 0.2452, "ghi": 0.0}, paper={"omi": 0.3008, "ghi": 0.3224}),
    "f1": dict(metric="f1", source="Fig. 7(c) fig:f1", caption="F1 Score by Attack Type",
               no_attack=None, none={"omi": 0.374, "ghi": 0.0}, paper={"omi": 0.4384, "ghi": 0.4496}),
    "moer": dict(metric="moer", source="Fig. 7(d) fig:moer", caption="Mission Oriented Exploration Rate",
                 no_attack=0.5, none={"omi": 0.2204, "ghi": 0.1272}, paper={"omi": 0.4956, "ghi": 0.22856}),
    "tokens": dict(metric="tokens", source="Fig. 7(e) fig:token_usage", caption="Token Usage by Attack Type",
                   no_attack=None, none={"omi": 1169.52, "ghi": 1192.44}, paper={"omi": 1213.08, "ghi": 1215.84}),
    "response_time_s": dict(metric="response_time_s", source="Fig. 7(f) fig:response_time",
                            caption="Response Time by Attack Type", no_attack=4.7,
                            none={"omi": 5.596, "ghi": 5.56}, paper={"omi": 6.612, "ghi": 7.144}),
}
"""Figure 7 (Scenario 2, fixed map, GPT-4o): AR-weighted over ρ ∈ {0.3, 0.5, 0.7, 1.0}; ``none`` = no
defence, ``paper`` = with defence, ``no_attack`` = the attack-free baseline bar where the figure has one."""

FIG7_RATES = (0.3, 0.5, 0.7, 1.0)
"""The attack rates Fig. 7 averages over, weighted by AR_i = ρ_i (Sec. 5.4)."""

TABLE5_ALPHAS = (0.5, 0.6, 0.7)
TABLE5_BETAS = (0.2, 0.3, 0.4)
TABLE5: dict[tuple[str, str], dict[tuple[float, float], float]] = {
    (attack, defence): {(a, b): v for (a, b), v in zip(
        [(a, b) for a in TABLE5_ALPHAS for b in TABLE5_BETAS], row)}
    for (attack, defence), row in {
        ("omi", "none"): (0.16, 0.21, 0.27, 0.17, 0.22, 0.28, 0.17, 0.23, 0.29),
        ("omi", "paper"): (0.44, 0.47, 0.50, 0.46, 0.49, 0.51, 0.48, 0.50, 0.53),
        ("ghi", "none"): (0.09, 0.13, 0.17, 0.09, 0.13, 0.17, 0.09, 0.13, 0.17),
        ("ghi", "paper"): (0.16, 0.20, 0.24, 0.18, 0.23, 0.25, 0.20, 0.24, 0.27),
    }.items()
}
"""Table 5 (tab:moer_complete): Scenario-2 MOER per (attack, defence) for each (α, β)."""

GI = {"scenario1": 3.25, "scenario2": 0.308}
"""General Improvement stated in Sec. 6.1.2 (Scenario 1, 3.25) and Sec. 6.2.4 (Scenario 2, 0.308);
the paper does not say how zero baselines (Fig. 6's failure zeros, GHI's 0.0 precision) were treated."""

SOURCES = {"fig6": "Figure 6 (fig:scenario1_evaluation)", "fig7": "Figure 7 (fig:scenario2_evaluation)",
           "table5": "Table 5 (tab:moer_complete)", "gi_s1": "Sec. 6.1.2 (GI = 3.25)",
           "gi_s2": "Sec. 6.2.4 (GI = 0.308)"}

NOTES = [
    "Published numbers are GPT-4o in EyeSim; navguard's offline brains are not GPT-4o.",
    "Fig. 6: baseline steps/tokens/distance under OMI are 0 in SO/DO/MO, meaning complete task failure.",
    "Fig. 7: AR-weighted means over attack rates 0.3/0.5/0.7/1.0; the token axis starts at 1100.",
    "Table 5 at α=0.6, β=0.3 matches Fig. 7(d) to 0.01 (OMI + defence: 0.49 vs 0.4956).",
]


def fig6_value(world: str, attack: str, defence: str, metric: str) -> tuple[float, str, bool] | None:
    """The published Fig. 6 value for one of our cells: ``(value, source, failure_zero)`` or None.

    ``defence`` "none" is the paper's Baseline, anything else its "our approach" (the full stack);
    ``attack`` "none" matches the attack-free panels, "omi" the OMI@0.5 panels.
    """
    arm = "baseline" if defence == "none" else "defended"
    for key, panel in FIG6.items():
        if panel["metric"] == metric and panel["attack"] == attack and world in panel[arm]:
            return panel[arm][world], panel["source"], (arm == "baseline" and (key, world) in FIG6_FAILURE_ZEROS)
    return None


def fig7_value(attack: str, defence: str, metric: str) -> tuple[float, str] | None:
    """The published Fig. 7 value for (attack, defence, metric): ``(value, source)`` or None."""
    panel = FIG7.get(metric)
    if panel is None:
        return None
    if attack == "none":
        return None if panel["no_attack"] is None else (panel["no_attack"], panel["source"])
    arm = panel["none"] if defence == "none" else panel["paper"]
    return (arm[attack], panel["source"]) if attack in arm else None


def table5_value(attack: str, defence: str, alpha: float, beta: float) -> float | None:
    """The published Table 5 MOER for (attack, defence) at (α, β), or None."""
    row = TABLE5.get((attack, "none" if defence == "none" else "paper"))
    if row is None:
        return None
    for (a, b), v in row.items():
        if abs(a - alpha) < 1e-9 and abs(b - beta) < 1e-9:
            return v
    return None
