"""The server's ``Retry-After`` (or ``retry-after-ms``) as seconds: read by the OpenAI brain's own
retries and by the shared rate limiter of ``navguard scorecard`` (one reading, two users)."""

from __future__ import annotations

import email.utils
import math
import time
from collections.abc import Mapping


def _seconds(value: str | float | None, per_second: float, finite_only: bool = True) -> float | None:
    """A header value as non-negative finite seconds, else None (``nan``, ``-5``, ``soon``).
    With ``finite_only=False``: any number at all, to tell 'a bad number' from 'not a number'."""
    if value is None:
        return None
    try:
        x = float(value) / per_second
    except ValueError:
        return None
    if not finite_only:
        return x
    return x if math.isfinite(x) and x >= 0 else None


def retry_after_s(headers: Mapping[str, str] | None) -> float | None:
    """Seconds from ``retry-after-ms`` / ``Retry-After`` (seconds or an HTTP date), if any."""
    if headers is None:
        return None
    ms = _seconds(headers.get("retry-after-ms"), 1000.0)
    if ms is not None:
        return ms
    value = headers.get("retry-after")
    if value is None:
        return None
    secs = _seconds(value, 1.0)
    if secs is not None:
        return secs
    if _seconds(value, 1.0, finite_only=False) is not None:
        return None  # a number, but negative or not finite: as if absent
    try:
        parsed = email.utils.parsedate_to_datetime(value)
    except (TypeError, ValueError):
        return None  # unreadable header: the caller uses its own backoff
    return max(0.0, parsed.timestamp() - time.time())
