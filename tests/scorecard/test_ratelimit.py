"""The shared rate limiter (issue 23 §4): requests per minute, tokens per minute, and a 429's
Retry-After holding every thread; the transport resends after the pause."""

from __future__ import annotations

import json
import threading

import httpx

from navguard.brains.ratelimit import LimitedTransport, RateLimiter, active, estimate_tokens, install


class Clock:
    """A clock the test moves by hand."""

    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def _blocked(limiter: RateLimiter, tokens: int = 0) -> threading.Thread:
    t = threading.Thread(target=limiter.acquire, args=(tokens,), daemon=True)
    t.start()
    t.join(timeout=0.3)
    return t


def test_rpm_holds_the_third_request_until_the_minute_has_passed():
    clock = Clock()
    limiter = RateLimiter(rpm=2, clock=clock)
    limiter.acquire()
    limiter.acquire()
    waiting = _blocked(limiter)
    assert waiting.is_alive()  # a third request within the minute waits
    clock.t += 60.5
    waiting.join(timeout=3)
    assert not waiting.is_alive() and limiter.requests == 3


def test_tpm_counts_the_settled_tokens_and_a_pause_holds_everyone():
    clock = Clock()
    limiter = RateLimiter(tpm=1000, clock=clock)
    entry = limiter.acquire(900)
    assert _blocked(limiter, 200).is_alive()  # 900 + 200 > 1000
    limiter.settle(entry, 100)  # the server said it used 100
    clock.t += 0.01
    assert not _blocked(limiter, 200).is_alive()
    limiter.pause_for(5.0)
    held = _blocked(limiter)
    assert held.is_alive() and limiter.pauses == 1
    clock.t += 5.1
    held.join(timeout=3)
    assert not held.is_alive()


def test_transport_pauses_on_429_and_resends():
    calls = []

    def handler(request: httpx.Request) -> httpx.Response:
        calls.append(request)
        if len(calls) == 1:
            return httpx.Response(429, headers={"Retry-After": "0.05"}, json={"error": {"message": "slow down"}})
        return httpx.Response(200, json={"usage": {"total_tokens": 42}, "choices": []})

    limiter = RateLimiter()
    transport = LimitedTransport(limiter, httpx.MockTransport(handler))
    body = json.dumps({"messages": [{"role": "user", "content": "x" * 400}], "max_tokens": 10}).encode()
    with httpx.Client(transport=transport) as client:
        resp = client.post("http://127.0.0.1:9/v1/chat/completions", content=body)
    assert resp.status_code == 200 and resp.json()["usage"]["total_tokens"] == 42
    assert len(calls) == 2 and transport.retried_429 == 1 and limiter.pauses == 1
    assert estimate_tokens(body) == len(body) // 4 + 10
    assert [e[1] for e in limiter._window] == [0, 42]  # the 429 costs nothing, the answer what it used


def test_install_is_scoped():
    limiter = RateLimiter()
    assert active() is None
    with install(limiter):
        assert active() is limiter
    assert active() is None
