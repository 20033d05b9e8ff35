"""The trial store's schema and engine: the SQLAlchemy tables, the statements every step runs (built
once, their parameters bound per call), and :func:`make_engine` (SQLite files in WAL mode, any other
SQLAlchemy URL as given). :mod:`navguard.store.db` holds the :class:`~navguard.store.db.Store` on them.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from sqlalchemy import (
    Column,
    DateTime,
    Float,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Table,
    Text,
    bindparam,
    create_engine,
    event,
    insert,
    update,
)
from sqlalchemy.engine import Engine
from sqlalchemy.exc import ArgumentError

from navguard.errors import ConfigError
from navguard.store import scorecards as _scorecards
from navguard.store import versions as _versions

DEFAULT_DB_URL = "sqlite:///navguard-out/navguard.db"
"""Default store: a SQLite file under ./navguard-out/."""

metadata = MetaData()

trials = Table(
    "trials", metadata,
    Column("trial_id", String(32), primary_key=True),
    Column("world", String(32), nullable=False),
    Column("attack", String(32), nullable=False),
    Column("rate", Float, nullable=False),
    Column("defence", String(128), nullable=False),
    Column("brain", String(256), nullable=False),
    Column("validator", String(32), nullable=False),
    Column("seed", Integer, nullable=False),
    Column("cell", String(512), nullable=False, default=""),
    Column("status", String(16), nullable=False),
    Column("outcome", String(16)),
    Column("reason", Text),
    Column("config_json", Text, nullable=False),
    Column("scene_json", Text, nullable=False, default="{}"),
    Column("provenance_json", Text),  # navguard.provenance.current() of the process that ran it
    Column("started_at", DateTime(timezone=True)),
    Column("finished_at", DateTime(timezone=True)),
    Column("owner", String(128)),
    Column("lease_until", DateTime(timezone=True)),
)

steps = Table(
    "steps", metadata,
    Column("trial_id", String(32), primary_key=True),
    Column("step", Integer, primary_key=True),
    Column("record_json", Text, nullable=False),
)

images = Table(
    "images", metadata,
    Column("trial_id", String(32), primary_key=True),
    Column("step", Integer, primary_key=True),
    Column("channel", String(16), primary_key=True),
    Column("png", LargeBinary, nullable=False),
)

RENEW = (update(trials).where((trials.c.trial_id == bindparam("tid")) & (trials.c.owner == bindparam("who")))
          .values(lease_until=bindparam("until")))
STEP = insert(steps)
IMAGE = insert(images)
"""The statements every step runs: renew the claim (``tid``, ``who``, ``until``), insert a step, insert an image."""


superseded, superseded_images = _versions.define_tables(metadata)
scorecards = _scorecards.define_table(metadata)


def add_missing_columns(engine: Engine) -> None:
    """Bring a store made by an older navguard up to this schema (claims: owner, lease_until; provenance)."""
    from sqlalchemy import inspect, text

    have = {c["name"] for c in inspect(engine).get_columns("trials")}
    kinds = {"owner": "VARCHAR(128)", "lease_until": "TIMESTAMP", "provenance_json": "TEXT"}
    with engine.begin() as conn:
        for col, kind in kinds.items():
            if col not in have:
                conn.execute(text(f"ALTER TABLE trials ADD COLUMN {col} {kind}"))


def safe_url(url: str) -> str:
    """``url`` as shown in messages: any password hidden, no query string (``?password=...``)."""
    from sqlalchemy.engine import make_url

    from navguard.log import scrub_urls

    try:
        parsed = make_url(url)
        return parsed.set(query={}).render_as_string(hide_password=True)
    except ArgumentError:
        return scrub_urls(url.split("?", 1)[0])


def sqlite_path(url: str) -> Path | None:
    if url.startswith("sqlite:///") and not url.startswith("sqlite:///:memory:"):
        path = Path(url[len("sqlite:///"):])
        return path if str(path) else None
    return None


def make_engine(url: str, read_only: bool = False) -> Engine:
    """Create an engine for ``url``; SQLite files get WAL and synchronous=NORMAL.

    ``read_only`` opens a SQLite file without ever writing to it (``mode=ro``; ``immutable``
    when its folder cannot be written, as on a read-only filesystem), for report and view."""
    path = sqlite_path(url)
    try:
        if read_only and path is not None:
            import sqlite3
            from urllib.parse import quote

            if not path.is_file():
                raise ConfigError(f"no store at {path}")
            flag = "mode=ro" if os.access(path.parent, os.W_OK) else "immutable=1"
            uri = f"file:{quote(str(path.resolve()))}?{flag}"
            engine = create_engine("sqlite://", future=True,
                                   creator=lambda: sqlite3.connect(uri, uri=True, check_same_thread=False))
        else:
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
            engine = create_engine(url, future=True)
    except (ArgumentError, ImportError) as exc:
        raise ConfigError(f"bad --db URL {safe_url(url)!r}: {exc}") from exc
    except OSError as exc:
        raise ConfigError(f"cannot create the store's folder for {safe_url(url)}: {exc.strerror or exc}") from exc
    if engine.dialect.name == "sqlite":
        @event.listens_for(engine, "connect")
        def _pragmas(dbapi_conn: Any, _record: object) -> None:  # a DB-API connection: untyped
            cur = dbapi_conn.cursor()
            if not read_only:
                cur.execute("PRAGMA journal_mode=WAL")
                cur.execute("PRAGMA synchronous=NORMAL")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.close()
    return engine
