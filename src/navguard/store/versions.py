"""Superseded versions of finished trials: a rerun with ``--force`` never destroys a record.

When a finished trial is begun again by a store opened with ``supersede=True``, its row, its
steps and its images move here, numbered 1, 2, ... per trial id, in the same transaction as
the rerun's start; without it the rerun is refused (:class:`~navguard.errors.TrialFinished`).
A superseded version reads back as the :class:`~navguard.log.TrialRecord` it was.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import Column, DateTime, Integer, LargeBinary, MetaData, String, Table, Text, func, insert, select
from sqlalchemy.engine import Connection

from navguard.errors import ConfigError
from navguard.log import StepRecord, TrialConfig, TrialRecord

SUPERSEDE_HINT = ("pass --force to rerun it (the finished record is kept as a superseded version), "
                  "or change what makes it another trial")
"""The end of the one line that refuses to replace a finished trial."""


def define_tables(metadata: MetaData) -> tuple[Table, Table]:
    """The ``superseded`` and ``superseded_images`` tables, in the store's ``metadata``."""
    versions = Table(
        "superseded", metadata,
        Column("trial_id", String(32), primary_key=True),
        Column("version", Integer, primary_key=True),
        Column("superseded_at", DateTime(timezone=True), nullable=False),
        Column("cell", String(512), nullable=False, default=""),
        Column("record_json", Text, nullable=False),
    )
    version_images = Table(
        "superseded_images", metadata,
        Column("trial_id", String(32), primary_key=True),
        Column("version", Integer, primary_key=True),
        Column("step", Integer, primary_key=True),
        Column("channel", String(16), primary_key=True),
        Column("png", LargeBinary, nullable=False),
    )
    return versions, version_images


def archive(conn: Connection, tables: tuple[Table, Table, Table, Table, Table], trial_id: str) -> int:
    """Copy trial ``trial_id`` (row, steps, images) into the superseded tables inside ``conn``'s
    transaction; return its version number. The caller then deletes and rewrites the trial."""
    trials, steps, images, versions, version_images = tables
    row = conn.execute(select(trials).where(trials.c.trial_id == trial_id)).mappings().first()
    if row is None:
        raise ConfigError(f"no trial {trial_id!r} to supersede")
    recs = conn.execute(select(steps.c.record_json).where(steps.c.trial_id == trial_id)
                        .order_by(steps.c.step)).scalars().all()
    record = {"trial_id": trial_id, "config": json.loads(row["config_json"]), "status": row["status"],
              "outcome": row["outcome"], "reason": row["reason"], "scene": json.loads(row["scene_json"] or "{}"),
              "provenance": json.loads(row.get("provenance_json") or "{}"), "steps": [json.loads(r) for r in recs]}
    last = conn.execute(select(func.max(versions.c.version)).where(versions.c.trial_id == trial_id)).scalar()
    version = int(last or 0) + 1
    conn.execute(insert(versions).values(trial_id=trial_id, version=version, superseded_at=datetime.now(UTC),
                                         cell=row["cell"] or "", record_json=json.dumps(record)))
    for step, channel, png in conn.execute(select(images.c.step, images.c.channel, images.c.png)
                                           .where(images.c.trial_id == trial_id)):
        conn.execute(insert(version_images).values(trial_id=trial_id, version=version, step=step, channel=channel,
                                                   png=png))
    return version


def list_versions(conn: Connection, versions: Table, trial_id: str) -> list[dict[str, Any]]:
    """The superseded versions of ``trial_id``: version, when, and the old status and outcome."""
    out = []
    for v, at, raw in conn.execute(select(versions.c.version, versions.c.superseded_at, versions.c.record_json)
                                   .where(versions.c.trial_id == trial_id).order_by(versions.c.version)):
        data = json.loads(raw)
        out.append({"version": v, "superseded_at": at, "status": data.get("status"), "outcome": data.get("outcome"),
                    "steps": len(data.get("steps") or [])})
    return out


def load_version(conn: Connection, versions: Table, trial_id: str, version: int) -> TrialRecord:
    """Superseded version ``version`` of ``trial_id`` as the record it was."""
    raw = conn.execute(select(versions.c.record_json).where((versions.c.trial_id == trial_id)
                                                            & (versions.c.version == version))).scalar()
    if raw is None:
        raise ConfigError(f"no superseded version {version} of trial {trial_id!r}")
    data = json.loads(raw)
    return TrialRecord(trial_id=data["trial_id"], config=TrialConfig.model_validate(data["config"]),
                       status=data["status"], outcome=data["outcome"], reason=data["reason"], scene=data["scene"],
                       provenance=data.get("provenance") or {},
                       steps=[StepRecord.model_validate(s) for s in data["steps"]])
