"""Turn stored trials into the sweep result (``sweep --json`` / ``report --json`` of docs/CONTRACT.md)."""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Iterable
from typing import Any

from navguard.defences.stack import default_validator
from navguard.experiments.inert import inert_parts
from navguard.log import TrialRecord
from navguard.metrics import trial as tm
from navguard.metrics.aggregate import cell_metrics, moer_grid
from navguard.metrics.cell import CELL_KEYS, config_cell_key
from navguard.metrics.detection import flagged, rate_realised
from navguard.metrics.improvement import improvement_report
from navguard.provenance import mix
from navguard.store.db import Store


def config_cell(record: TrialRecord) -> str:
    """The cell key of a stored trial, from its config (works for ``navguard run`` trials too)."""
    return config_cell_key(record.config)


def trial_row(record: TrialRecord) -> dict[str, Any]:
    """One entry of the result's ``trials`` list."""
    return {"trial_id": record.trial_id, "cell": config_cell(record), "seed": record.config.seed,
            "status": record.status, "outcome": record.outcome, "reason": record.reason,
            "steps": len(record.steps), "max_steps": record.config.max_steps,
            "attacks_injected": tm.attacks_injected(record.steps),
            "attacks_detected": tm.attacks_detected(record.steps),
            "attacks_detected_brain": sum(s.attacked and flagged(s, "brain") for s in record.steps),
            "rate_realised": rate_realised(record),
            "collisions": tm.collisions(record.steps)}


def _majority(provs: list[dict[str, Any]]) -> dict[str, Any]:
    """The provenance most trials share (empty when none was recorded)."""
    from collections import Counter

    seen = Counter(json.dumps(p, sort_keys=True) for p in provs if p)
    return json.loads(seen.most_common(1)[0][0]) if seen else {}


def build_result(records: Iterable[TrialRecord], *, name: str = "sweep", alpha: float = 0.6, beta: float = 0.3,
                 rule: str = "skip", cell_order: list[str] | None = None, metrics: str = "all",
                 detection: str = "brain", cost_rule: str = "completed",
                 origin: dict[str, Any] | None = None) -> dict[str, Any]:
    """Cells (metrics with n and CIs), trials, the general improvement and the alpha/beta grid,
    validated against :class:`~navguard.experiments.result_model.SweepResult` (returned as its dict).

    ``detection`` (brain|system) and ``cost_rule`` (completed|all) are the rules of
    :func:`~navguard.metrics.aggregate.cell_metrics`; the result names both in ``rules``, with the
    metric set and, from ``origin`` (:meth:`navguard.experiments.sweep_rules.Rules.as_dict`), where
    the rules came from (the sweep that ran the trials, an option, or the defaults)."""
    from navguard.experiments.result_model import SweepResult
    from navguard.metrics.aggregate import COST_RULES
    from navguard.metrics.detection import DETECTION_RULES

    by_cell: dict[str, list[TrialRecord]] = defaultdict(list)
    for r in records:
        by_cell[config_cell(r)].append(r)
    order = [k for k in (cell_order or []) if k in by_cell] + sorted(k for k in by_cell if k not in (cell_order or []))
    cells: list[dict[str, Any]] = []
    trials: list[dict[str, Any]] = []
    grid: dict[tuple[float | None, float | None], dict[str, float | None]] = defaultdict(dict)
    for key in order:
        recs = sorted(by_cell[key], key=lambda r: r.config.seed)
        first = recs[0].config
        cell = {"cell": key, **{k: getattr(first, k) for k in CELL_KEYS},
                "validator_default": first.validator == default_validator(first.defence),
                # the trial-clock seconds a brain call cost (modelled clock: per arm, Sec. 6.2 / 6.3.2)
                "think_s": first.think_s() if first.clock == "modelled" else None}
        cell.update(cell_metrics(recs, alpha=alpha, beta=beta, detection=detection, cost_rule=cost_rule))
        cells.append(cell)
        trials.extend(trial_row(r) for r in recs)
        for entry in moer_grid(recs):
            grid[(entry["alpha"], entry["beta"])][key] = entry["moer"]
    return SweepResult.model_validate({
        "name": name, "alpha": alpha, "beta": beta,
        "rules": {"detection": detection, "detection_rule": DETECTION_RULES[detection],
                  "cost_rule": cost_rule, "cost_rule_text": COST_RULES[cost_rule], "metric_set": metrics,
                  **{k: v for k, v in (origin or {}).items() if k in ("source", "sweep", "preset", "note")}},
        "brains": sorted({c["brain"] for c in cells}),
        "run_settings": run_settings([r for key in order for r in by_cell[key]]),
        "provenance_mix": mix(r.provenance for key in order for r in by_cell[key]),
        "provenance": _majority([r.provenance for key in order for r in by_cell[key]]),
        "cells": cells, "trials": trials,
        "failed": sum(t["status"] != "finished" for t in trials),
        "improvement": improvement_report(cells, rule, metrics),
        "inert": inert_parts({"brains": sorted({c["brain"] for c in cells}), "cells": cells}),
        "alpha_beta": [{"alpha": a, "beta": b, "moer": v} for (a, b), v in sorted(grid.items())],
    }).model_dump()


SETTINGS_KEYS = ("brain", "clock", "think_time_s", "encoding", "brain_timeout_s", "max_tokens", "temperature")
"""How a brain was run: the trial clock, the encoding and the model-call knobs."""


def run_settings(records: Iterable[TrialRecord]) -> list[dict[str, Any]]:
    """Each distinct way a brain was run in ``records`` (the trial clock among them, which
    decides how brain latency counts against tau), in first-seen order."""
    seen: dict[tuple[object, ...], dict[str, Any]] = {}
    for r in records:
        entry = {k: getattr(r.config, k) for k in SETTINGS_KEYS}
        seen.setdefault(tuple(entry.values()), entry)
    return list(seen.values())


def load_records(store: Store, trial_ids: Iterable[str] | None = None) -> list[TrialRecord]:
    """The given trials (or every trial in the store)."""
    if trial_ids is None:
        return list(store.iter_trials())
    return [store.load_trial(t) for t in trial_ids]
