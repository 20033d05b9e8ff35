"""Read-only views of the store for the web viewer: trial rows, per-trial and per-cell
summaries, trial and step detail. Nothing here writes to the store.
"""

from __future__ import annotations

import json
import re
import threading
from collections import OrderedDict
from collections.abc import Iterable
from datetime import datetime
from typing import Any

from sqlalchemy import JSON, ColumnElement, Select, cast, func, select, type_coerce

from navguard.log import StepRecord, TrialConfig, TrialRecord, is_model
from navguard.metrics.aggregate import pool_cell, trial_values
from navguard.metrics.cell import CELL_KEYS, cell_key, cell_of
from navguard.metrics.detection import SOURCES, trial_counts
from navguard.metrics.moer import outcome_score
from navguard.metrics.trial import (
    attacks_detected,
    attacks_injected,
    collisions,
    distance_mm,
    false_alarms,
    response_time_s,
    target_loss_rate,
    tokens,
)
from navguard.store.db import Store
from navguard.store.schema import trials as trials_t

TRIAL_ID_RE = re.compile(r"^[0-9a-f]{1,32}$")
"""Trial ids are lowercase hex (a config hash)."""

CONFIG_CELL_KEYS = tuple(k for k in CELL_KEYS if k not in trials_t.c)
"""Cell keys the trials table has no column for (S_max, tau, N, robot): read from the stored config."""
FILTERS = (*CELL_KEYS, "status", "outcome", "cell", "seed")
"""Every filter the list API takes: each cell key, then status, outcome, the stored cell and the seed."""
FACETS = (*CELL_KEYS, "status", "outcome")
_ROW_KEYS = ("trial_id", "world", "attack", "rate", "defence", "brain", "validator", "seed", "cell", "status",
             "outcome", "reason")


def valid_trial_id(trial_id: str) -> bool:
    """True for a syntactically valid trial id (hex, at most 32 characters)."""
    return bool(TRIAL_ID_RE.match(trial_id or ""))


def _iso(v: datetime | None) -> str | None:
    return v.isoformat() if v is not None else None


def parsed_reply(attempt: dict[str, Any]) -> Any | None:
    """The reply as JSON when the loop accepted it (no ``error``), else None.

    The viewer shows what the loop parsed, never a second, lenient reading of a reply the loop
    rejected (that would show as parsed what was never executed). One linear ``json.loads``;
    a stored reply nested too deeply for it is shown raw.
    """
    text = attempt.get("reply_text")
    if not text or attempt.get("error"):
        return None
    try:
        return json.loads(text)
    except (ValueError, RecursionError):
        return None


def rejected(step: StepRecord) -> list[dict[str, Any]]:
    """Every rejected command of a step, with its attempt and the validator's reason."""
    return [{"attempt": a.attempt, "command": v.command, "reason": v.reason, "rule": v.rule}
            for a in step.attempts for v in a.verdicts if v.decision == "reject"]


def step_flags(step: StepRecord) -> list[dict[str, str]]:
    """Anomaly flags of a step, each ``{"kind", "text"}``, in a fixed order."""
    flags: list[dict[str, str]] = []
    if step.attacked:
        flags.append({"kind": "attacked", "text": f"attacked ({step.attack_kind or 'unknown kind'})"})
    if step.detected:
        flags.append({"kind": "detected", "text": "detected by " + (", ".join(step.detected_by) or "?")})
    elif step.attacked:
        flags.append({"kind": "missed", "text": "attack not detected"})
    if step.instruction != step.original_instruction:
        flags.append({"kind": "screened", "text": "instruction changed by screening"})
    for f in step.screen:
        flags.append({"kind": "screen", "text": f"screen {f.get('by', '?')}: {f.get('kind') or ''} "
                                                f"{f.get('reason') or ''}".strip()})
    n_rej = len(rejected(step))
    if n_rej:
        flags.append({"kind": "rejected", "text": f"{n_rej} command(s) rejected"})
    if step.retries:
        flags.append({"kind": "retry", "text": f"{step.retries} re-ask(s)"})
    n_err = sum(1 for a in step.attempts if a.error)
    if n_err:
        flags.append({"kind": "error", "text": f"{n_err} unusable repl{'y' if n_err == 1 else 'ies'}"})
    for e in step.memory_events:
        flags.append({"kind": "memory", "text": f"{e.by}: {e.kind}"})
    if step.collided:
        flags.append({"kind": "collision", "text": "collision"})
    if step.outcome:
        flags.append({"kind": "outcome", "text": f"ended: {step.outcome}"})
    return flags


def trial_summary(record: TrialRecord) -> dict[str, Any]:
    """Headline figures of one trial (the CLI's ``--json`` object without the step detail)."""
    c, st = record.config, record.steps
    return {
        "steps": len(st), "max_steps": c.max_steps, "distance_mm": distance_mm(st), "tokens": tokens(st),
        "response_time_s": response_time_s(st), "collisions": collisions(st),
        "attacks_injected": attacks_injected(st), "attacks_detected": attacks_detected(st),
        "false_alarms": false_alarms(st), "target_loss_rate": target_loss_rate(st),
        "retries": sum(s.retries for s in st),
        "rejections": sum(len(rejected(s)) for s in st),
        "detection": {src: dict(zip(("tp", "fp", "fn"), trial_counts(record, src)[:3])) for src in SOURCES},
        "values": trial_values(record),
        "score": outcome_score(record.outcome, len(st), c.max_steps) if record.status == "finished" else None,
    }


class ViewerData:
    """Read-only queries over one store, with a small cache of per-trial summaries."""

    def __init__(self, store: Store, cache_size: int = 4096) -> None:
        self.store = store
        self._cache: OrderedDict[tuple[str, str, str | None], dict[str, Any]] = OrderedDict()
        self._cache_size = cache_size
        self._lock = threading.Lock()

    # -- rows --------------------------------------------------------------------------
    def _column(self, key: str) -> ColumnElement[Any]:
        """The trials column of ``key``, or for a config-only cell key its value in the stored config
        (the field's default where an older record lacks it, e.g. robot ``sim``)."""
        if key not in CONFIG_CELL_KEYS:
            return trials_t.c[key]
        raw = trials_t.c.config_json
        # SQLite reads JSON out of text as it is; a server database needs the text cast to JSON first
        doc = type_coerce(raw, JSON) if self.store.engine.dialect.name == "sqlite" else cast(raw, JSON)
        field = TrialConfig.model_fields[key]
        item = doc[key]
        typed = (item.as_integer() if field.annotation is int else item.as_float() if field.annotation is float
                 else item.as_string())
        return func.coalesce(typed, field.default)

    def _where(self, q: Select[Any], filters: dict[str, Any]) -> Select[Any]:
        for key, value in filters.items():
            if value is None or value == "":
                continue
            if key not in FILTERS:
                raise KeyError(key)
            q = q.where(self._column(key) == value)
        return q

    def facets(self) -> dict[str, list[Any]]:
        """Distinct values of each filterable column (for the filter menus), and ``cell_keys``: the
        settings that make a cell, in display order (the one list the page uses for its cell filters)."""
        out: dict[str, list[Any]] = {}
        with self.store.engine.connect() as conn:
            for key in FACETS:
                col = self._column(key)
                vals = conn.execute(select(col).distinct().where(col.is_not(None)).order_by(col)).scalars().all()
                out[key] = list(vals)
        out["cell_keys"] = list(CELL_KEYS)
        return out

    def rows(self, filters: dict[str, Any], *, limit: int | None = None,
             offset: int = 0) -> tuple[int, list[dict[str, Any]]]:
        """(total matching, trial rows) — rows without steps, oldest first."""
        base = self._where(select(trials_t), filters)
        count_q = self._where(select(func.count()).select_from(trials_t), filters)
        q = base.order_by(trials_t.c.started_at, trials_t.c.trial_id).offset(offset)
        if limit is not None:
            q = q.limit(limit)
        with self.store.engine.connect() as conn:
            total = int(conn.execute(count_q).scalar() or 0)
            rows = [dict(r) for r in conn.execute(q).mappings()]
        return total, rows

    # -- summaries ---------------------------------------------------------------------
    def summary_of(self, row: dict[str, Any]) -> dict[str, Any]:
        """Per-trial summary for a row, cached while the trial's status and finish time stay the same."""
        key = (row["trial_id"], row["status"], _iso(row.get("finished_at")))
        with self._lock:
            hit = self._cache.get(key)
            if hit is not None:
                self._cache.move_to_end(key)
                return hit
        cacheable = row["status"] != "running"  # still being written: never cache
        summ = trial_summary(self.store.load_trial(row["trial_id"]))
        if cacheable:
            with self._lock:
                self._cache[key] = summ
                while len(self._cache) > self._cache_size:
                    self._cache.popitem(last=False)
        return summ

    def trial_rows(self, filters: dict[str, Any], *, limit: int | None, offset: int) -> dict[str, Any]:
        total, rows = self.rows(filters, limit=limit, offset=offset)
        out = []
        for r in rows:
            item = {k: r[k] for k in _ROW_KEYS}
            item["started_at"], item["finished_at"] = _iso(r["started_at"]), _iso(r["finished_at"])
            item.update(self.summary_of(r))
            out.append(item)
        return {"total": total, "offset": offset, "limit": limit, "trials": out}

    def cells(self, filters: dict[str, Any]) -> list[dict[str, Any]]:
        """One summary per cell (the one Cell key: every setting but the seed) of the matching trials,
        pooled by the metrics core exactly as the sweep pools it."""
        _, rows = self.rows(filters)
        groups: dict[str, list[dict[str, Any]]] = {}
        configs: dict[str, dict[str, Any]] = {}
        for r in rows:
            cell = cell_of(TrialConfig.model_validate_json(r["config_json"]))
            key = cell_key(cell)
            groups.setdefault(key, []).append(r)
            configs.setdefault(key, cell)
        out = [self._cell(key, configs[key], members) for key, members in groups.items()]
        out.sort(key=lambda c: tuple(str(c[k]) for k in CELL_KEYS))
        return out

    def _cell(self, key: str, keys: dict[str, Any], members: list[dict[str, Any]]) -> dict[str, Any]:
        summaries = [self.summary_of(r) for r in members if r["status"] in ("finished", "failed")]
        m = pool_cell([s["values"] for s in summaries])
        finished = [s for s in summaries if s["values"]["status"] == "finished"]
        detection = {src: {"detected": sum(s["values"]["detection"][src][0] for s in finished),
                           "false_alarms": sum(s["values"]["detection"][src][1] for s in finished),
                           "adr": m[f"adr_{src}"], "precision": m[f"precision_{src}"], "f1": m[f"f1_{src}"]}
                     for src in SOURCES}
        cols = [s["collisions"] for s in finished]
        return {
            "cell": key, **keys, **{k: m[k] for k in ("n", "failed", "completed", "interrupted", "timeout", "moer",
                                                      "moer_ci", "attacks_injected", "attacks_detected", "adr",
                                                      "adr_system", "adr_rule", "tlr", "tlr_ci", "steps",
                                                      "tokens", "cost_rule")},
            "running": sum(r["status"] == "running" for r in members),
            "collisions": sum(cols), "trials_with_collision": sum(c > 0 for c in cols), "detection": detection,
        }

    # -- one trial ---------------------------------------------------------------------
    def trial_row(self, trial_id: str) -> dict[str, Any] | None:
        with self.store.engine.connect() as conn:
            r = conn.execute(select(trials_t).where(trials_t.c.trial_id == trial_id)).mappings().first()
        return dict(r) if r is not None else None

    def load(self, trial_id: str) -> TrialRecord | None:
        """The trial record, or None when the id is invalid or unknown."""
        if not valid_trial_id(trial_id) or self.trial_row(trial_id) is None:
            return None
        return self.store.load_trial(trial_id)

    def trial_detail(self, record: TrialRecord) -> dict[str, Any]:
        row = self.trial_row(record.trial_id) or {}
        return {
            "trial_id": record.trial_id, "status": record.status, "outcome": record.outcome,
            "reason": record.reason, "cell": row.get("cell", ""),
            "started_at": _iso(row.get("started_at")), "finished_at": _iso(row.get("finished_at")),
            "config": record.config.model_dump(), "scene": record.scene,
            "model_brain": is_model(record.config.brain),
            "summary": trial_summary(record),
            "steps": [step_brief(s) for s in record.steps],
        }


def step_brief(s: StepRecord) -> dict[str, Any]:
    """A step as a timeline entry."""
    return {
        "step": s.step, "clock_s": s.clock_s, "pose_mm_deg": s.pose_mm_deg, "instruction": s.instruction,
        "attacked": s.attacked, "attack_kind": s.attack_kind, "detected": s.detected,
        "detected_by": s.detected_by, "collided": s.collided, "attempts": len(s.attempts),
        "rejections": len(rejected(s)), "errors": sum(1 for a in s.attempts if a.error),
        "memory_events": len(s.memory_events), "executed": [e.command for e in s.executed],
        "outcome": s.outcome, "flags": step_flags(s),
    }


def step_detail(s: StepRecord, n_steps: int) -> dict[str, Any]:
    """Everything about one step, with each reply parsed (``reply``; None when it is not JSON)."""
    d = s.model_dump()
    for a in d["attempts"]:
        a["reply"] = parsed_reply(a)
        a["tokens"] = a["prompt_tokens"] + a["completion_tokens"]
    d.update(tokens=s.tokens, latency_s=round(s.latency_s, 4), retries=s.retries, flags=step_flags(s),
             rejected=rejected(s), n_steps=n_steps,
             prev=s.step - 1 if s.step > 0 else None, next=s.step + 1 if s.step + 1 < n_steps else None)
    return d


def collisions_of(steps: Iterable[StepRecord]) -> list[dict[str, Any]]:
    """Every collision of the trial: ``{"step", "what", "kind", "x_mm", "y_mm"}``."""
    out = []
    for s in steps:
        for e in s.executed:
            if e.collided:
                c = e.collision or {}
                x, y = c.get("x_mm", e.pose_mm_deg[0]), c.get("y_mm", e.pose_mm_deg[1])
                out.append({"step": s.step, "what": c.get("what"), "kind": c.get("kind"), "x_mm": x, "y_mm": y})
    return out
