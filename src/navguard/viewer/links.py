"""URLs into the web trace viewer, for reports that link cells and trials to it."""

from __future__ import annotations

from urllib.parse import quote, urlencode

FILTER_KEYS = ("world", "attack", "rate", "defence", "brain", "validator", "outcome", "status", "cell", "seed")
"""Query keys the trial list understands."""


def _base(base: str) -> str:
    return (base or "").rstrip("/")


def trial_list_url(base: str, **filters: object) -> str:
    """The trial list filtered by ``filters`` (world, attack, rate, defence, brain, outcome, ...).

    ``None`` values are dropped; unknown keys raise ``ValueError``.
    ``trial_list_url("http://127.0.0.1:8000", world="static", rate=0.5)``
    -> ``http://127.0.0.1:8000/?world=static&rate=0.5``.
    """
    bad = sorted(set(filters) - set(FILTER_KEYS))
    if bad:
        raise ValueError(f"unknown trial-list filter(s): {', '.join(bad)}")
    params = [(k, _str(filters[k])) for k in FILTER_KEYS if filters.get(k) is not None]
    query = urlencode(params)
    return f"{_base(base)}/" + (f"?{query}" if query else "")


def trial_url(base: str, trial_id: str, step: int | None = None) -> str:
    """A trial's page, optionally opened at decision step ``step`` (``#step-N``)."""
    url = f"{_base(base)}/trials/{quote(str(trial_id), safe='')}"
    if step is not None:
        url += f"#step-{int(step)}"
    return url


def _str(v: object) -> str:
    if isinstance(v, float) and v.is_integer():
        return repr(v)  # 0.0 -> "0.0": the rate column is a float
    return str(v)
