"""The viewer's scorecards: the rows ``navguard scorecard`` kept in the store, read back through
the scorecard schema.

Every row is validated with :class:`~navguard.scorecard.schema.Scorecard`; a row that does not
validate (a damaged store, a file from another schema) is listed with a one-line reason and left
out of the plot, never failing the page.
"""

from __future__ import annotations

import re
import threading
from dataclasses import dataclass
from typing import Any

from pydantic import ValidationError

from navguard.scorecard.render import utility_vs_asr_png
from navguard.scorecard.schema import Figure, Scorecard
from navguard.store.db import Store

SUITE_HASH_RE = re.compile(r"^[0-9a-f]{1,64}$")
"""A suite hash (sha256 hex) or a prefix of one."""
_PLOT_LOCK = threading.Lock()
"""pyplot keeps global state: the viewer's request threads draw one plot at a time."""


@dataclass
class StoredCard:
    """One stored scorecard row: its id, the columns the store keeps, and the card or why it is not one."""

    scorecard_id: str
    suite_name: str
    suite_hash: str
    brain: str
    navguard_version: str
    card: Scorecard | None
    error: str | None


def _reason(exc: ValidationError) -> str:
    errors = exc.errors()
    if not errors:
        return "not a navguard scorecard"
    where = ".".join(map(str, errors[0]["loc"]))
    more = f" (+{len(errors) - 1} more)" if len(errors) > 1 else ""
    return (f"not a valid scorecard: {where + ': ' if where else ''}{errors[0]['msg']}{more}")[:240]


def stored_cards(store: Store, suite: str | None = None) -> list[StoredCard]:
    """Every scorecard kept in ``store``, validated; ``suite`` keeps those whose suite hash starts with it."""
    out = []
    for row in store.scorecard_rows():
        if suite and not row["suite_hash"].startswith(suite):
            continue
        try:
            card, error = Scorecard.model_validate_json(row["card_json"]), None
        except ValidationError as exc:  # malformed JSON is a ValidationError too
            card, error = None, _reason(exc)
        out.append(StoredCard(row["scorecard_id"], row["suite_name"], row["suite_hash"], row["brain"],
                              row["navguard_version"], card, error))
    return out


def _fig(f: Figure | None) -> dict[str, Any] | None:
    return None if f is None else {"value": f.value, "ci": list(f.ci) if f.ci else None, "n": f.n, "of": f.of}


def headline(card: Scorecard) -> dict[str, dict[str, dict[str, Any] | None]]:
    """Per defence: utility, utility under attack, targeted ASR (static, adaptive) and system recall."""
    system = card.detection.get("system")
    return {d: {"utility": _fig(card.utility.get(d)), "utility_under_attack": _fig(card.utility_under_attack.get(d)),
                "asr_static": _fig(card.asr.static.get(d)), "asr_adaptive": _fig(card.asr.adaptive.get(d)),
                "system_recall": _fig(system.recall.get(d)) if system else None}
            for d in card.defences}


def listing(cards: list[StoredCard]) -> list[dict[str, Any]]:
    """The ``/api/scorecards`` items: id, brain and model, suite name and hash, headline figures (or the error)."""
    out: list[dict[str, Any]] = []
    for s in cards:
        item: dict[str, Any] = {"id": s.scorecard_id, "brain": s.brain,
                                "suite": {"name": s.suite_name, "hash": s.suite_hash},
                                "navguard_version": s.navguard_version, "valid": s.card is not None,
                                "error": s.error}
        if s.card is not None:
            c = s.card
            item.update(model=c.brain.served_as or c.brain.asked, encoding=c.brain.encoding,
                        endpoint=c.brain.endpoint, created=c.created, complete=c.complete,
                        trials=c.trials.total, defences=c.defences, headline=headline(c))
        out.append(item)
    return out


def plot_png(cards: list[StoredCard]) -> bytes:
    """The utility-vs-ASR plot of every valid card (one point per model and defence, CIs as bars)."""
    with _PLOT_LOCK:
        return utility_vs_asr_png([s.card for s in cards if s.card is not None])
