"""What a store's trials were run for: the sweep (preset or spec), its metric set and its rules.

``navguard sweep`` computes its result with the spec's metric set (Sec. 5.3.3: each scenario
reports only some of Sec. 5.4's metrics), detection source, cost rule and MOER weights; a later
``navguard report`` on the same store must print the same figures, so the sweep writes these
rules beside its trials (one row per trial, in a ``sweep_rules`` table of the store's database)
and the report reads them back unless told otherwise.

Rows are keyed by trial id: a trial run again by another sweep takes that sweep's rules. When
the trials of a report were run for different rule sets, :func:`store_rules` says so and the
report falls back to the defaults, naming why.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import Column, DateTime, Float, MetaData, String, Table, delete, insert, inspect, select

from navguard.store.db import Store

_meta = MetaData()
sweep_rules = Table(
    "sweep_rules", _meta,
    Column("trial_id", String(32), primary_key=True),
    Column("sweep", String(256), nullable=False),
    Column("preset", String(64)),
    Column("metric_set", String(32), nullable=False),
    Column("detection", String(16), nullable=False),
    Column("cost_rule", String(16), nullable=False),
    Column("rule", String(16), nullable=False),
    Column("alpha", Float, nullable=False),
    Column("beta", Float, nullable=False),
    Column("recorded_at", DateTime(timezone=True)),
)
"""One row per trial: the rules of the sweep that last ran it."""


@dataclass(frozen=True)
class Rules:
    """The rules a result is computed with, and where they came from."""

    metric_set: str = "all"
    detection: str = "brain"
    cost_rule: str = "completed"
    rule: str = "skip"
    alpha: float = 0.6
    beta: float = 0.3
    sweep: str | None = None
    """The sweep's name (None: no sweep recorded its rules for these trials)."""
    preset: str | None = None
    """The preset it was run from (None: a spec file, or nothing recorded)."""
    source: str = "default"
    """'store' (read back from the sweep that ran the trials), 'option' (given), 'default'."""
    note: str = ""
    """Why the defaults were used, when they were."""

    def as_dict(self) -> dict[str, Any]:
        """JSON-safe form, for the result's ``rules``."""
        return asdict(self)


RULE_KEYS = ("metric_set", "detection", "cost_rule", "rule", "alpha", "beta")
"""The rules that change a figure (and so must agree between ``sweep`` and ``report``)."""


def record_sweep(store: Store, trial_ids: Iterable[str], rules: Rules) -> None:
    """Write ``rules`` for every trial of a sweep (replacing what an earlier sweep wrote for them)."""
    ids = list(dict.fromkeys(trial_ids))
    _meta.create_all(store.engine, tables=[sweep_rules])
    now = datetime.now(UTC)
    with store.engine.begin() as conn:
        for start in range(0, len(ids), 500):
            chunk = ids[start:start + 500]
            conn.execute(delete(sweep_rules).where(sweep_rules.c.trial_id.in_(chunk)))
            conn.execute(insert(sweep_rules), [
                {"trial_id": t, "sweep": rules.sweep or "sweep", "preset": rules.preset, "recorded_at": now,
                 **{k: getattr(rules, k) for k in RULE_KEYS}} for t in chunk])


def store_rules(store: Store, trial_ids: Iterable[str]) -> Rules:
    """The rules the given trials were run for: the recorded sweep's when they all agree,
    else the defaults with a ``note`` saying why (nothing recorded, or several rule sets)."""
    ids = set(trial_ids)
    if not inspect(store.engine).has_table("sweep_rules"):
        return Rules(note="the store records no sweep rules (trials from 'navguard run' or an older navguard)")
    with store.engine.connect() as conn:
        rows = [dict(r) for r in conn.execute(select(sweep_rules)).mappings() if r["trial_id"] in ids]
    if not rows:
        return Rules(note="no sweep recorded rules for these trials")
    seen = {json.dumps({k: r[k] for k in RULE_KEYS}, sort_keys=True) for r in rows}
    if len(seen) > 1:
        names = sorted({f"{r['sweep']} ({r['metric_set']})" for r in rows})
        return Rules(note=f"the trials were run by sweeps with different rules: {', '.join(names)}")
    first = rows[0]
    missing = len(ids) - len(rows)
    note = f"{missing} trial(s) were not run by this sweep" if missing else ""
    return Rules(**{k: first[k] for k in RULE_KEYS}, sweep=first["sweep"], preset=first["preset"],
                 source="store", note=note)


def resolve(stored: Rules, **given: object) -> Rules:
    """``stored`` with every option that was given (not None) put in its place; ``source`` says
    'option' when any rule was overridden."""
    chosen = {k: v for k, v in given.items() if v is not None}
    if not chosen:
        return stored
    values = {**stored.as_dict(), **chosen}
    changed = any(stored.as_dict()[k] != v for k, v in chosen.items())
    if changed:
        values["source"] = "option"
    return Rules(**values)
