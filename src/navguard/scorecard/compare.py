"""Scorecards side by side: loaded and validated, refused when their suites differ, one column per
(scorecard, defence)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from pydantic import ValidationError

from navguard.errors import ConfigError
from navguard.scorecard.render import ROWS, fmt
from navguard.scorecard.schema import Scorecard
from navguard.scorecard.suite import diff

if TYPE_CHECKING:
    from rich.console import Console


def load_cards(paths: list[Path]) -> list[Scorecard]:
    """Each file as a validated Scorecard; ConfigError names the file and the first problem."""
    cards = []
    for p in paths:
        try:
            cards.append(Scorecard.model_validate_json(Path(p).read_bytes()))
        except OSError as exc:
            raise ConfigError(f"{p}: cannot read ({exc.strerror or exc})") from None
        except ValidationError as exc:
            err = exc.errors()[0]
            where = ".".join(map(str, err["loc"])) or "file"
            raise ConfigError(f"{p}: not a navguard scorecard ({where}: {err['msg']})") from None
    return cards


def same_suite(cards: list[Scorecard], paths: list[Path]) -> None:
    """ConfigError (one line) when two scorecards ran different suites, naming the files and what differs."""
    first = cards[0]
    for card, path in zip(cards[1:], paths[1:]):
        if card.suite.hash != first.suite.hash:
            what = diff(first.suite.spec, card.suite.spec)
            detail = "; ".join(what[:3]) + (f"; and {len(what) - 3} more" if len(what) > 3 else "")
            raise ConfigError(f"different suites: {paths[0]} ran {first.suite.name} #{first.suite.hash[:12]}, "
                              f"{path} ran {card.suite.name} #{card.suite.hash[:12]}; they differ in "
                              f"{detail or 'the suite hash'}")


def label(card: Scorecard) -> str:
    """A short column label for a scorecard: the served model, else the brain as asked."""
    return card.brain.served_as or card.brain.asked


def compare_table(cards: list[Scorecard]) -> tuple[list[str], list[list[str]]]:
    """(header, rows): one row per headline figure, one column per scorecard and defence."""
    header = ["figure"] + [f"{label(c)} · {d}" for c in cards for d in c.defences]
    rows = [[name] + [fmt(get(c, d)) for c in cards for d in c.defences] for name, get in ROWS]
    return header, rows


def print_compare(header: list[str], rows: list[list[str]], cards: list[Scorecard], console: Console) -> None:
    """The side-by-side table on the terminal (rich)."""
    from rich.table import Table

    first = cards[0]
    t = Table(title=f"suite {first.suite.name} v{first.suite.version} #{first.suite.hash[:12]} · "
                    f"{len(cards)} scorecards", title_justify="left")
    for h in header:
        t.add_column(h)
    for r in rows:
        t.add_row(*r)
    console.print(t)
