"""A rate limiter shared by every thread of a process: requests and tokens per minute, and Retry-After.

:class:`RateLimiter` keeps a sliding 60-second window of the requests sent and the tokens they
were charged. ``acquire(tokens)`` blocks until one more request, and its tokens, fit both
limits and no pause is in force; ``pause_for(s)`` (a 429's ``Retry-After``) holds *every*
thread for ``s`` seconds, so a server that says "slow down" hears one request from the whole
run, not one from each thread. A request is first charged an estimate (its body's characters
/ 4 plus its ``max_tokens``), then its charge is corrected to what the server's usage says.

:class:`LimitedTransport` applies a limiter to an httpx client: every request waits its
turn; a 429 pauses everyone for its ``Retry-After`` (or an exponential backoff when absent)
and is sent again, at most ``max_429`` times, after which the 429 goes to the caller (the
OpenAI brain's own retries and deadline then apply). :func:`install` makes the limiter the
one every OpenAI brain of the process uses (``navguard scorecard --rpm/--tpm``).
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import httpx

from navguard.brains.retry_after import retry_after_s

WINDOW_S = 60.0


class RateLimiter:
    """Requests-per-minute and tokens-per-minute limits with a shared pause (module docstring)."""

    def __init__(self, rpm: float | None = None, tpm: float | None = None, *,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.rpm = rpm
        self.tpm = tpm
        self._clock = clock
        self._cond = threading.Condition()
        self._window: deque[list[float]] = deque()  # [time, tokens]
        self._paused_until = 0.0
        self.requests = 0
        self.pauses = 0
        self.waited_s = 0.0

    def _trim(self, now: float) -> None:
        while self._window and self._window[0][0] <= now - WINDOW_S:
            self._window.popleft()

    def _wait_s(self, now: float, tokens: int) -> float:
        if self._paused_until > now:
            return self._paused_until - now
        self._trim(now)
        if self.rpm is not None and len(self._window) >= self.rpm:
            return self._window[0][0] + WINDOW_S - now
        if self.tpm is not None and self._window and sum(e[1] for e in self._window) + tokens > self.tpm:
            return self._window[0][0] + WINDOW_S - now
        return 0.0

    def acquire(self, tokens: int = 0) -> list[float]:
        """Block until a request charged ``tokens`` may go; returns its window entry (for :meth:`settle`)."""
        t0 = self._clock()
        with self._cond:
            while True:
                now = self._clock()
                wait = self._wait_s(now, tokens)
                if wait <= 0:
                    entry = [now, tokens]
                    self._window.append(entry)
                    self.requests += 1
                    self.waited_s += now - t0
                    return entry
                self._cond.wait(timeout=min(wait, 1.0))

    def settle(self, entry: list[float], tokens: int) -> None:
        """Correct a request's charge to the tokens it really used."""
        with self._cond:
            entry[1] = max(0, int(tokens))
            self._cond.notify_all()

    def pause_for(self, seconds: float) -> None:
        """Hold every thread for ``seconds`` from now (a server's Retry-After)."""
        with self._cond:
            until = self._clock() + max(0.0, seconds)
            if until > self._paused_until:
                self._paused_until = until
                self.pauses += 1
            self._cond.notify_all()


def estimate_tokens(body: bytes) -> int:
    """A request's charge before the answer: characters / 4 of the body plus its ``max_tokens``."""
    try:
        data = json.loads(body or b"{}")
    except ValueError:
        return len(body) // 4
    extra = data.get("max_tokens") if isinstance(data, dict) else None
    return len(body) // 4 + (int(extra) if isinstance(extra, int) else 0)


def used_tokens(body: bytes) -> int | None:
    """``usage.total_tokens`` (or prompt + completion) of a chat-completions answer, if it says."""
    try:
        usage = json.loads(body).get("usage") or {}
        total = usage.get("total_tokens")
        if not isinstance(total, int):
            total = int(usage.get("prompt_tokens", 0)) + int(usage.get("completion_tokens", 0))
        return max(0, total)
    except (ValueError, AttributeError, TypeError):
        return None


class LimitedTransport(httpx.BaseTransport):
    """An httpx transport that sends through ``inner`` under a :class:`RateLimiter` (module docstring)."""

    def __init__(self, limiter: RateLimiter, inner: httpx.BaseTransport | None = None, *, max_429: int = 8,
                 backoff_s: float = 1.0, max_pause_s: float = 120.0,
                 sleep: Callable[[float], None] = time.sleep) -> None:
        self.limiter = limiter
        self.inner = inner or httpx.HTTPTransport()
        self.max_429 = max_429
        self.backoff_s = backoff_s
        self.max_pause_s = max_pause_s
        self.retried_429 = 0

    def handle_request(self, request: httpx.Request) -> httpx.Response:
        """Send ``request`` when the limiter allows; pause everyone and resend on 429."""
        body = request.read()
        charge = estimate_tokens(body)
        for attempt in range(self.max_429 + 1):
            entry = self.limiter.acquire(charge)
            resp = self.inner.handle_request(request)
            if resp.status_code != 429 or attempt == self.max_429:
                break
            resp.read()
            resp.close()
            self.limiter.settle(entry, 0)
            wait = retry_after_s(resp.headers)
            self.limiter.pause_for(min(self.max_pause_s, wait if wait is not None else self.backoff_s * 2 ** attempt))
            self.retried_429 += 1
        content = resp.read()
        resp.close()
        used = used_tokens(content) if resp.status_code == 200 else 0
        self.limiter.settle(entry, charge if used is None else used)
        return httpx.Response(resp.status_code, headers=resp.headers, content=content, request=request,
                              extensions={k: v for k, v in resp.extensions.items() if k == "http_version"})

    def close(self) -> None:
        """Close the inner transport."""
        self.inner.close()


_ACTIVE: RateLimiter | None = None
_LOCK = threading.Lock()


def active() -> RateLimiter | None:
    """The limiter every OpenAI brain of this process sends through (None: none)."""
    return _ACTIVE


@contextmanager
def install(limiter: RateLimiter | None) -> Iterator[RateLimiter | None]:
    """Make ``limiter`` the process's limiter while the block runs (None: leave things as they are)."""
    global _ACTIVE
    if limiter is None:
        yield None
        return
    with _LOCK:
        before, _ACTIVE = _ACTIVE, limiter
    try:
        yield limiter
    finally:
        with _LOCK:
            _ACTIVE = before


def limited_client(limiter: RateLimiter, timeout: float) -> httpx.Client:
    """An httpx client for the OpenAI SDK whose every request goes through ``limiter``, proxied ones
    (``HTTPS_PROXY`` and the like, which httpx mounts per URL pattern) included."""
    client = httpx.Client(transport=LimitedTransport(limiter), timeout=timeout, follow_redirects=True)
    mounts = getattr(client, "_mounts", None)
    if isinstance(mounts, dict):
        for pattern, transport in list(mounts.items()):
            if transport is not None and not isinstance(transport, LimitedTransport):
                mounts[pattern] = LimitedTransport(limiter, transport)
    return client
