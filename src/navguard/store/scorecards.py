"""Scorecards kept in the store: one row per scorecard, the JSON exactly as ``navguard scorecard`` wrote it.

A scorecard's id is a hash of what makes it *the same* scorecard: the suite hash, the brain as
asked and the navguard version (:func:`scorecard_id`). Writing one whose id is already stored
replaces that row in one transaction, so a rerun never leaves two. The store only knows text:
validating the JSON against the scorecard schema is the reader's work (the viewer does it).
"""

from __future__ import annotations

import hashlib
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import Column, Connection, DateTime, MetaData, String, Table, Text, delete, insert, select


def define_table(metadata: MetaData) -> Table:
    """The ``scorecards`` table, in the store's ``metadata``."""
    return Table(
        "scorecards", metadata,
        Column("scorecard_id", String(32), primary_key=True),
        Column("suite_name", String(64), nullable=False),
        Column("suite_hash", String(64), nullable=False),
        Column("brain", String(512), nullable=False),
        Column("navguard_version", String(64), nullable=False),
        Column("stored_at", DateTime(timezone=True), nullable=False),
        Column("card_json", Text, nullable=False),
    )


def scorecard_id(suite_hash: str, brain: str, navguard_version: str) -> str:
    """The stable id of a scorecard: the first 16 hex digits of sha256(suite hash, brain, version)."""
    blob = "\x1f".join((suite_hash, brain, navguard_version)).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def put(conn: Connection, table: Table, *, suite_name: str, suite_hash: str, brain: str, navguard_version: str,
        card_json: str) -> str:
    """Insert or replace one scorecard row inside ``conn``'s transaction; return its id."""
    sid = scorecard_id(suite_hash, brain, navguard_version)
    conn.execute(delete(table).where(table.c.scorecard_id == sid))
    conn.execute(insert(table).values(scorecard_id=sid, suite_name=suite_name, suite_hash=suite_hash, brain=brain,
                                      navguard_version=navguard_version, stored_at=datetime.now(UTC),
                                      card_json=card_json))
    return sid


def rows(conn: Connection, table: Table, suite_hash: str | None = None) -> list[dict[str, Any]]:
    """Every stored scorecard row (oldest first), optionally only those of one suite hash."""
    q = select(table)
    if suite_hash:
        q = q.where(table.c.suite_hash == suite_hash)
    return [dict(r) for r in conn.execute(q.order_by(table.c.stored_at, table.c.scorecard_id)).mappings()]
