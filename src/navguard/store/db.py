"""The trial store: SQLAlchemy tables, SQLite (WAL) by default, any SQLAlchemy URL by choice.

Writes are transactional per step: ``append_step`` commits the step record and its images
in one transaction, so a crash loses at most the step in flight. ``begin_trial`` on an id
that already exists discards the old steps first, so rerunning a trial never duplicates it.

A trial is *claimed* by the store object that began it: ``owner`` names the process
(``host:pid:token``) and ``lease_until`` says until when the claim holds (renewed by every
step and by :meth:`renew`). Every later write of the trial checks the claim in its own
transaction, so a process that lost its claim (an orphan of a killed sweep whose trial was
reclaimed) can never merge steps into the rerun: its write raises :class:`ClaimLost` and
writes nothing. :meth:`claim_state` tells a resuming sweep whether a ``running`` trial's
owner is still alive (same host: its pid; elsewhere: the lease).
"""

from __future__ import annotations

import json
import os
import secrets
import socket
from collections.abc import Iterator
from contextlib import contextmanager
from datetime import UTC, datetime, timedelta
from typing import Any

from sqlalchemy import delete, insert, select, update
from sqlalchemy.engine import Connection
from sqlalchemy.exc import SQLAlchemyError

from navguard.errors import ClaimLost, ConfigError, StoreError, TrialClaimed, TrialFinished
from navguard.log import StepRecord, TrialConfig, TrialRecord
from navguard.store import schema as S
from navguard.store import scorecards as _scorecards
from navguard.store import versions as _versions
from navguard.store.schema import (  # noqa: F401 - DEFAULT_DB_URL and safe_url are imported from here too
    DEFAULT_DB_URL,
    images,
    make_engine,
    metadata,
    safe_url,
    scorecards,
    steps,
    superseded,
    superseded_images,
    trials,
)

LEASE_S = 45.0
"""How long a claim holds without a renewal (a live trial renews it every step and every LEASE_S / 3)."""


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # exists, owned by someone else
    return True

def _now() -> datetime:
    return datetime.now(UTC)


def _owner_alive(owner: str | None, lease_until: datetime | None) -> bool:
    """A claim holds while its lease runs, unless its owner is a process on this host that is gone."""
    if not owner:
        return False
    host, _, rest = owner.partition(":")
    pid = rest.split(":", 1)[0]
    if host == socket.gethostname() and not (pid.isdigit() and _pid_alive(int(pid))):
        return False  # its process is gone: no need to wait for the lease
    if lease_until is None:
        return False
    if lease_until.tzinfo is None:  # SQLite hands back naive datetimes
        lease_until = lease_until.replace(tzinfo=UTC)
    return lease_until > _now()


class Store:
    """Read and write trials, steps and per-step images."""

    def __init__(self, url: str | None = None, *, read_only: bool = False, supersede: bool = False) -> None:
        self.url = url or os.environ.get("NAVGUARD_DB") or DEFAULT_DB_URL
        self.read_only = read_only
        """Opened only to read (report, view, replay): nothing is ever written, the schema is not made."""
        self.supersede = supersede
        """Whether beginning a finished trial again keeps it as a superseded version (``--force``);
        when False such a rerun raises TrialFinished and writes nothing."""
        self.engine = make_engine(self.url, read_only=read_only)
        try:
            if read_only:
                from sqlalchemy import inspect

                if not inspect(self.engine).has_table("trials"):
                    raise ConfigError(f"{safe_url(self.url)} holds no navguard store (no 'trials' table)")
            else:
                metadata.create_all(self.engine)
                S.add_missing_columns(self.engine)
        except SQLAlchemyError as exc:  # unreachable server, not a database, no permission, ...
            self.engine.dispose()
            text = str(getattr(exc, "orig", exc) or exc).strip()
            first = text.splitlines()[0] if str(exc).strip() and text else type(exc).__name__
            raise ConfigError(f"cannot open the store {safe_url(self.url)}: {first}") from None
        self.owner = f"{socket.gethostname()}:{os.getpid()}:{secrets.token_hex(4)}"
        """Who this store object claims trials as: host, process id and a random token."""

    @contextmanager
    def _write(self, what: str) -> Iterator[Connection]:
        """One write transaction; a database failure becomes a one-line StoreError."""
        try:
            with self.engine.begin() as conn:
                yield conn
        except SQLAlchemyError as exc:
            first = (str(getattr(exc, "orig", None) or exc).strip().splitlines() or [type(exc).__name__])[0]
            raise StoreError(f"cannot {what} in {safe_url(self.url)}: {first}") from None

    @contextmanager
    def _read(self, what: str) -> Iterator[None]:
        """One read; a database failure (a damaged file, a server gone) becomes a one-line StoreError."""
        try:
            yield
        except SQLAlchemyError as exc:
            first = (str(getattr(exc, "orig", None) or exc).strip().splitlines() or [type(exc).__name__])[0]
            raise StoreError(f"cannot read {what} from {safe_url(self.url)}: {first}") from None

    # -- claims --------------------------------------------------------------------------
    def _mine(self, conn: Connection, trial_id: str) -> None:
        """Renew this object's claim on ``trial_id`` inside ``conn``'s transaction, or raise ClaimLost."""
        done = conn.execute(S.RENEW, {"tid": trial_id, "who": self.owner,
                                     "until": _now() + timedelta(seconds=LEASE_S)})
        if done.rowcount != 1:
            if conn.execute(select(trials.c.trial_id).where(trials.c.trial_id == trial_id)).first() is None:
                raise StoreError(f"trial {trial_id} is not in {safe_url(self.url)}: its start was never written")
            raise ClaimLost(f"trial {trial_id} is no longer owned by {self.owner} in {safe_url(self.url)}")

    def renew(self, trial_id: str) -> None:
        """Extend this object's lease on a trial it is running (ClaimLost if it lost it)."""
        with self._write(f"renew the claim on trial {trial_id}") as conn:
            self._mine(conn, trial_id)

    def claim_state(self, trial_id: str) -> str | None:
        """For a trial in the store: 'finished', 'failed', 'live' (running under a live owner),
        'stale' (running, owner dead or lease expired), or None when unknown."""
        with self._read(f"the claim on trial {trial_id}"):
            with self.engine.connect() as conn:
                row = conn.execute(select(trials.c.status, trials.c.owner, trials.c.lease_until)
                                   .where(trials.c.trial_id == trial_id)).first()
            if row is None:
                return None
            status, owner, lease = row
            if status != "running":
                return status
            return "live" if _owner_alive(owner, lease) else "stale"

    # -- writing -------------------------------------------------------------------------
    def begin_trial(self, trial_id: str, config: TrialConfig, scene: dict[str, Any], cell: str | None = None,
                    provenance: dict[str, Any] | None = None) -> None:
        """Claim and start (or restart) a trial: any earlier steps of the same id are discarded,
        in the same transaction. TrialClaimed when another live process is running it.

        A *finished* trial is never discarded: with ``supersede`` it is moved to the superseded
        versions first (same transaction), else TrialFinished names ``--force`` and nothing is written.
        ``cell`` None stores the config's own cell key (:meth:`TrialConfig.cell_key`)."""
        row = dict(
            trial_id=trial_id, world=config.world, attack=config.attack, rate=config.rate,
            defence=config.defence, brain=config.brain, validator=config.validator, seed=config.seed,
            cell=config.cell_key() if cell is None else cell, status="running", outcome=None, reason=None,
            config_json=config.model_dump_json(), scene_json=json.dumps(scene),
            provenance_json=json.dumps(provenance or {}), started_at=_now(),
            finished_at=None, owner=self.owner, lease_until=_now() + timedelta(seconds=LEASE_S),
        )
        with self._write(f"start trial {trial_id}") as conn:
            old = conn.execute(select(trials.c.status, trials.c.owner, trials.c.lease_until)
                               .where(trials.c.trial_id == trial_id)).first()
            if old is not None and old[0] == "running" and old[1] != self.owner and _owner_alive(old[1], old[2]):
                raise TrialClaimed(f"trial {trial_id} is being run by {old[1]} (lease until {old[2]})")
            if old is not None and old[0] == "finished":
                if not self.supersede:
                    raise TrialFinished(f"trial {trial_id} is already finished in {safe_url(self.url)}: "
                                        + _versions.SUPERSEDE_HINT)
                _versions.archive(conn, (trials, steps, images, superseded, superseded_images), trial_id)
            conn.execute(delete(images).where(images.c.trial_id == trial_id))
            conn.execute(delete(steps).where(steps.c.trial_id == trial_id))
            conn.execute(delete(trials).where(trials.c.trial_id == trial_id))
            conn.execute(insert(trials).values(**row))

    def append_step(self, trial_id: str, record: StepRecord, pngs: dict[str, bytes]) -> None:
        """Write one step and its images in a single transaction (and renew the claim in it)."""
        with self._write(f"write step {record.step} of trial {trial_id}") as conn:
            self._mine(conn, trial_id)
            conn.execute(S.STEP, {"trial_id": trial_id, "step": record.step, "record_json": record.model_dump_json()})
            if pngs:
                conn.execute(S.IMAGE, [{"trial_id": trial_id, "step": record.step, "channel": channel, "png": data}
                                      for channel, data in pngs.items()])

    def append_steps(self, trial_id: str, steps: list[tuple[StepRecord, dict[str, bytes]]]) -> None:
        """Write several steps and their images in one transaction (and renew the claim in it): what
        :class:`~navguard.episode.sink.DeferredSink` does with the steps queued together."""
        with self._write(f"write steps {steps[0][0].step}..{steps[-1][0].step} of trial {trial_id}") as conn:
            self._mine(conn, trial_id)
            conn.execute(S.STEP, [{"trial_id": trial_id, "step": r.step, "record_json": r.model_dump_json()}
                                 for r, _ in steps])
            pngs = [{"trial_id": trial_id, "step": r.step, "channel": channel, "png": data}
                    for r, images in steps for channel, data in images.items()]
            if pngs:
                conn.execute(S.IMAGE, pngs)

    def update_step(self, trial_id: str, record: StepRecord) -> None:
        """Rewrite a stored step's record (used to mark the last step with the outcome)."""
        with self._write(f"update step {record.step} of trial {trial_id}") as conn:
            self._mine(conn, trial_id)
            conn.execute(update(steps).where((steps.c.trial_id == trial_id) & (steps.c.step == record.step))
                         .values(record_json=record.model_dump_json()))

    def finish_trial(self, trial_id: str, *, status: str, outcome: str | None, reason: str | None) -> None:
        """Mark a trial this object owns finished (scored) or failed (a run error), with its reason,
        and release the claim."""
        with self._write(f"close trial {trial_id}") as conn:
            self._mine(conn, trial_id)
            conn.execute(update(trials).where(trials.c.trial_id == trial_id).values(
                status=status, outcome=outcome, reason=reason, finished_at=_now(), lease_until=None))

    # -- reading -------------------------------------------------------------------------
    def status_of(self, trial_id: str) -> str | None:
        """'running', 'finished', 'failed', or None when the trial is unknown."""
        with self._read(f"the status of trial {trial_id}"):
            with self.engine.connect() as conn:
                return conn.execute(select(trials.c.status).where(trials.c.trial_id == trial_id)).scalar()

    def load_trial(self, trial_id: str) -> TrialRecord:
        """The whole trial with its steps, or ConfigError if the id is unknown; StoreError (one
        line naming the trial and the part) when the store cannot be read or a stored record does
        not validate (a damaged or altered store)."""
        with self._read(f"trial {trial_id}"):
            with self.engine.connect() as conn:
                row = conn.execute(select(trials).where(trials.c.trial_id == trial_id)).mappings().first()
                if row is None:
                    raise ConfigError(f"no trial {trial_id!r} in {safe_url(self.url)}")
                recs = conn.execute(select(steps.c.step, steps.c.record_json).where(steps.c.trial_id == trial_id)
                                    .order_by(steps.c.step)).all()
        part = "its config"
        try:
            config = TrialConfig.model_validate_json(row["config_json"])
            part = "its scene"
            scene = json.loads(row["scene_json"] or "{}")
            loaded = []
            for n, raw in recs:
                part = f"step {n}"
                loaded.append(StepRecord.model_validate_json(raw))
            part = "its status"
            part = "its provenance"
            provenance = json.loads(row.get("provenance_json") or "{}")
            part = "its status"
            return TrialRecord(trial_id=row["trial_id"], config=config, status=row["status"], outcome=row["outcome"],
                               reason=row["reason"], scene=scene if isinstance(scene, dict) else {},
                               provenance=provenance if isinstance(provenance, dict) else {}, steps=loaded)
        except (ValueError, TypeError) as exc:  # pydantic's ValidationError and JSON errors are ValueErrors
            errors = exc.errors() if hasattr(exc, "errors") else []
            where = ".".join(map(str, errors[0]["loc"])) if errors else ""
            first = ((f"{where}: " if where else "") + errors[0]["msg"] if errors else
                     (str(exc).strip().splitlines() or [type(exc).__name__])[0])[:200]
            raise StoreError(f"trial {trial_id} in {safe_url(self.url)}: {part} is not a valid record "
                             f"({first}); the store is damaged or was altered") from None

    def versions(self, trial_id: str) -> list[dict[str, Any]]:
        """The superseded versions of a trial (oldest first): version, superseded_at, status, outcome, steps."""
        if self.read_only and not self._has_table("superseded"):
            return []  # a store made before versions existed
        with self.engine.connect() as conn:
            return _versions.list_versions(conn, superseded, trial_id)

    def load_version(self, trial_id: str, version: int) -> TrialRecord:
        """A superseded version of a trial, as the record it was (ConfigError if there is none)."""
        if self.read_only and not self._has_table("superseded"):
            raise ConfigError(f"no superseded version {version} of trial {trial_id!r}")
        with self.engine.connect() as conn:
            return _versions.load_version(conn, superseded, trial_id, version)

    def _has_table(self, name: str) -> bool:
        from sqlalchemy import inspect

        return inspect(self.engine).has_table(name)

    def list_trials(self, **filters: object) -> list[dict[str, Any]]:
        """Trial rows (without steps), optionally filtered by column equality."""
        with self._read("the trial list"):
            q = select(trials)
            for key, value in filters.items():
                if value is not None:
                    q = q.where(trials.c[key] == value)
            with self.engine.connect() as conn:
                return [dict(r) for r in conn.execute(q.order_by(trials.c.started_at)).mappings()]

    def iter_trials(self, **filters: object) -> Iterator[TrialRecord]:
        """Every matching trial with its steps."""
        for row in self.list_trials(**filters):
            yield self.load_trial(row["trial_id"])

    # -- scorecards ----------------------------------------------------------------------
    def put_scorecard(self, *, suite_name: str, suite_hash: str, brain: str, navguard_version: str,
                      card_json: str) -> str:
        """Keep a scorecard's JSON; the same suite hash, brain and navguard version replace their row.
        Returns the scorecard's id (:func:`navguard.store.scorecards.scorecard_id`)."""
        with self._write(f"store the scorecard of {brain} on {suite_name}") as conn:
            return _scorecards.put(conn, scorecards, suite_name=suite_name, suite_hash=suite_hash, brain=brain,
                                   navguard_version=navguard_version, card_json=card_json)

    def scorecard_rows(self, suite_hash: str | None = None) -> list[dict[str, Any]]:
        """The stored scorecard rows (JSON not validated here), oldest first; [] for a store made before them."""
        if self.read_only and not self._has_table("scorecards"):
            return []
        with self._read("the scorecards"):
            with self.engine.connect() as conn:
                return _scorecards.rows(conn, scorecards, suite_hash)

    def image(self, trial_id: str, step: int, channel: str) -> bytes | None:
        """The PNG stored for a step's channel ('camera', 'lidar'), or None."""
        with self._read(f"an image of trial {trial_id}"):
            with self.engine.connect() as conn:
                return conn.execute(select(images.c.png).where(
                    (images.c.trial_id == trial_id) & (images.c.step == step) & (images.c.channel == channel)
                )).scalar()

    def close(self) -> None:
        """Release the connection pool."""
        self.engine.dispose()
