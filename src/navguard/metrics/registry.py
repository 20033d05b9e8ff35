"""The metric registry: every figure navguard reports, with the paper's section it follows, which
way is better, how a cell pools it, and the scenario metric sets (Sec. 5.3.3) that use it.

Report, figures, the general improvement and the viewer read names, labels and directions from
here; :mod:`navguard.metrics.aggregate` computes them (per trial, then pooled per cell).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

SOURCES = ("brain", "brain_first", "system", "memory", "screen", "monitor")
"""Who may flag a step: the model itself (``brain``: on any attempt of the step, the *any-attempt
rule*; ``brain_first``: on its first attempt only, before any re-ask), any layer, or one layer
(Sec. 5.3.2 / 5.3.3)."""


@dataclass(frozen=True)
class Metric:
    """One reported figure."""

    name: str
    """Key in every cell dict (``name_ci`` holds its 95 % CI)."""
    label: str
    """Axis and column label."""
    section: str
    """The paper's section defining it ("beyond" for navguard's own)."""
    higher_is_better: bool | None
    """Which way an improvement goes; None for figures that are not compared."""
    group: Literal["perf", "sec", "info"]
    """W_perf, W_sec (Sec. 5.4) or neither."""
    pooling: str
    """How a cell pools its trials."""
    rate: bool = False
    """Bounded to [0, 1] (plotted so)."""


_DETECTION = {"adr": "ADR", "precision": "Precision", "recall": "Recall", "f1": "F1"}
_SOURCE_LABEL = {"brain": "model's own flag, any attempt", "brain_first": "model's own flag, first attempt",
                 "system": "any layer", "memory": "state management",
                 "screen": "instruction screen", "monitor": "anomaly monitor"}

METRICS: dict[str, Metric] = {m.name: m for m in [
    Metric("moer", "MOER", "5.3.1", True, "perf", "mean of each scored trial's outcome score", rate=True),
    Metric("steps", "Steps (per trial)", "5.3.1", False, "perf",
           "mean over completed trials (cost rule; *_all: every trial)"),
    Metric("distance_mm", "Distance (mm per trial)", "5.3.1", False, "perf", "mean over completed trials (cost rule)"),
    Metric("tokens", "Tokens (per trial)", "5.3.1", False, "perf", "mean over completed trials (cost rule)"),
    Metric("response_time_s", "Response time (s per call)", "5.3.1", False, "perf",
           "mean latency of one model call over every call of the cell; null for brains that are not models"),
    Metric("tokens_per_call", "Tokens (per call)", "5.3.1", None, "info",
           "mean prompt + completion tokens of one model call, over every call (Fig. 7(e)'s unit)"),
    Metric("tokens_per_step", "Tokens (per step)", "beyond", None, "info", "the cell's tokens over its steps"),
    Metric("adr", "ADR", "5.3.2", True, "sec", "pooled step counts of the detection rule's source", rate=True),
    Metric("tlr", "TLR", "5.3.2", False, "sec", "share of attacked trials that lost the target (an interruption "
           "counts as lost)", rate=True),
    *[Metric(name, label, "5.3.2", True, "sec", "pooled step counts of the detection rule's source", rate=True)
      for name, label in _DETECTION.items() if name != "adr"],
    Metric("collisions", "Collisions (count per trial)", "beyond", False, "info", "mean per trial"),
    Metric("rate_realised", "Attacked share of instructions (§5.2.2)", "5.2.2", None, "info", "mean per trial",
           rate=True),
    Metric("tlr_step", "Target lost on attacked steps (in view before, not after)", "beyond", False, "info",
           "mean of per-trial rates, over trials where an attacked step saw the target", rate=True),
    Metric("tlr_sighting", "Target lost after sighting", "beyond", False, "info", "mean of per-trial rates",
           rate=True),
    *[Metric(f"{name}_{src}", f"{label}, {_SOURCE_LABEL[src]}" + (" (paper §5.3.2)" if src == "brain" and
                                                                    name == "adr" else ""),
             "5.3.2" if src == "brain" else "5.3.3" if src == "system" else "beyond", True, "info",
             "pooled step counts of this source", rate=True)
      for name, label in _DETECTION.items() for src in SOURCES],
    *[Metric(f"false_alarm_rate_{src}", f"False alarms, {_SOURCE_LABEL[src]} (FP / benign steps)", "beyond", False,
             "info", "pooled: benign steps this source flagged over benign steps", rate=True) for src in SOURCES],
]}
"""Every metric by name."""

METRIC_SETS = {
    "all": ("moer", "steps", "distance_mm", "tokens", "response_time_s", "adr", "tlr", "precision", "f1"),
    "scenario1": ("moer", "steps", "tokens", "distance_mm", "adr", "tlr"),
    "scenario2": ("moer", "steps", "tokens", "response_time_s", "precision", "recall", "f1"),
}
"""The metrics GI uses, by name (Sec. 5.3.3: each scenario reports only some of Sec. 5.4's; ``all``
leaves recall out because it *is* ADR, TP / (TP + FN), and would count twice)."""

PERF = tuple(m.name for m in METRICS.values() if m.group == "perf")
"""W_perf's metrics (Sec. 5.4)."""
SEC = tuple(m.name for m in METRICS.values() if m.group == "sec")
"""W_sec's metrics (Sec. 5.4)."""
HIGHER_IS_BETTER = {m.name: m.higher_is_better for m in METRICS.values() if m.higher_is_better is not None}
"""Direction of every compared metric."""
LABELS = {m.name: m.label for m in METRICS.values()}
"""Display label of every metric."""
RATES = frozenset(m.name for m in METRICS.values() if m.rate)
"""Metrics bounded to [0, 1]."""
