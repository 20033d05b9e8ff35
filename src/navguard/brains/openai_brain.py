"""A brain on any OpenAI-compatible chat-completions server (GPT-4o, vLLM, Ollama, llama.cpp, ...)."""

from __future__ import annotations

import math
import os
import random
import re
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Literal

from navguard.brains.base import BrainReply, CallSettings, Capabilities, Prompt, Usage, call_seed
from navguard.brains.retry_after import retry_after_s as _retry_after_s
from navguard.errors import BrainError, BrainRefusal, BrainTimeout, ConfigError
from navguard.log import scrub_urls
from navguard.prompt.schema import SCHEMA_NAME

if TYPE_CHECKING:
    import httpx
    import openai

ResponseMode = Literal["json_schema", "json_object", "auto"]


_USERINFO = re.compile(r"(\b[a-z][a-z0-9+.-]*://)[^/@\s]+@", re.IGNORECASE)
"""The ``user:password@`` part of a URL."""


def check_base_url(url: str, where: str) -> None:
    """ConfigError when a base URL carries a query string or a fragment (``?api_key=sk-...``):
    keys go in OPENAI_API_KEY, and the SDK would build ``.../v1/?q/models`` from it anyway.
    The message shows the URL without them."""
    from urllib.parse import urlsplit

    try:
        parts = urlsplit(url)
    except ValueError as exc:
        raise ConfigError(f"{where}: not a URL ({exc})") from None
    if parts.query or parts.fragment or "?" in url or "#" in url:
        raise ConfigError(f"{where}: a base URL takes no query string or fragment ('?' or '#' after "
                          f"{scrub_urls(url)} ): put the API key in OPENAI_API_KEY, never in the URL")
    if parts.scheme not in ("http", "https") or not parts.netloc:
        raise ConfigError(f"{where}: expected http://HOST:PORT/PATH or https://..., got {scrub_urls(url)!r}")

MAX_COUNT = 10_000_000
"""Largest token count believed from a server's usage (anything else is a broken server)."""


def _count(value: object) -> int:
    """A usage count as a bounded non-negative int; strings of digits are read, the rest is 0."""
    if isinstance(value, bool):
        return 0
    if isinstance(value, str) and value.strip().isdigit():
        value = int(value.strip())
    if isinstance(value, (int, float)) and math.isfinite(value):
        return int(min(max(value, 0), MAX_COUNT))
    return 0


_CLIENTS: dict[tuple[object, ...], openai.OpenAI] = {}
_CLIENTS_LOCK = threading.Lock()


def _shared_client(kwargs: dict[str, Any]) -> openai.OpenAI:
    """One OpenAI client per (base URL, key, timeout) in this process.

    Building a client costs ~40 ms (TLS set-up); a sweep builds one brain per trial, so
    trials share the client, and its connection pool, which the SDK makes thread-safe.
    The key is part of the cache key only as a hash and is never logged.
    """
    import hashlib

    import openai

    from navguard.brains import ratelimit

    limiter = ratelimit.active()  # navguard scorecard --rpm/--tpm: one limiter for every thread
    ident = (kwargs["base_url"], hashlib.sha256(str(kwargs["api_key"]).encode()).hexdigest(), kwargs["timeout"],
             id(limiter) if limiter is not None else None)
    with _CLIENTS_LOCK:
        client = _CLIENTS.get(ident)
        if client is None:
            if limiter is not None:
                kwargs = {**kwargs, "http_client": ratelimit.limited_client(limiter, kwargs["timeout"])}
            client = _CLIENTS[ident] = openai.OpenAI(**kwargs)
        return client


NOT_READY = (502, 503, 504)
"""HTTP statuses of a server (or its proxy) that is up but not serving yet, e.g. loading its model."""

IMAGES_UNSUPPORTED = ("image input is not supported", "does not support image", "images are not supported",
                      "image_url is not supported", "multimodal input is not supported", "not a multimodal model",
                      "does not support multimodal", "vision is not supported")
"""Phrases by which servers (llama.cpp, vLLM, Ollama, LM Studio) refuse an image part."""


def split_model_url(arg: str) -> tuple[str, str | None]:
    """``MODEL@URL`` → (MODEL, URL); a bare ``MODEL`` → (MODEL, None)."""
    cut = min((i for i in (arg.find("@http://"), arg.find("@https://")) if i > 0), default=-1)
    if cut > 0:
        return arg[:cut], arg[cut + 1:].rstrip("/")
    return arg, None


def _says_no_images(text: str) -> bool:
    low = text.lower()
    return any(p in low for p in IMAGES_UNSUPPORTED)


class OpenAIBrain:
    """Chat completions with strict Structured Outputs, a total deadline per call, bounded
    backoff and measured latency.

    ``base_url`` and ``api_key`` come from the arguments (``openai:MODEL@URL`` gives the URL),
    else from ``NAVGUARD_OPENAI_BASE_URL`` or ``OPENAI_BASE_URL`` and ``OPENAI_API_KEY``. With
    a custom ``base_url`` and no key a placeholder key is sent (local servers ignore it). The
    key is never logged or put in an error message.

    ``settings`` (:class:`~navguard.brains.base.CallSettings`) holds the knobs: the total
    deadline per call (every HTTP attempt gets only what is left of it, and backoff sleeps
    never run past it; when it is spent the call raises
    :class:`~navguard.errors.BrainTimeout` carrying an estimate of the prompt tokens sent),
    ``max_tokens``, ``temperature`` and the per-call seed, derived from the trial seed, the
    step and the attempt. The SDK's own retries are off: this class retries 429 and 5xx
    replies and connection failures itself, at most ``max_attempts`` calls, sleeping
    ``Retry-After`` when sent (capped at ``max_retry_after_s``), else ``backoff_base_s *
    2**k`` with a deterministic jitter. A server that says it takes no images is not
    retried: the error names ``--encoding text``.

    ``response_mode="json_schema"`` sends the strict schema as ``response_format``;
    ``"json_object"`` sends ``{"type": "json_object"}`` and relies on the schema in the
    system prompt (the paper's f); ``"auto"`` (default) starts with ``json_schema`` and
    falls back to ``json_object`` for good if the server answers 400 to it.
    """

    def __init__(self, model: str, *, base_url: str | None = None, api_key: str | None = None,
                 settings: CallSettings = CallSettings(), max_attempts: int = 4, backoff_base_s: float = 0.5,
                 backoff_max_s: float = 8.0, max_retry_after_s: float = 60.0, response_mode: ResponseMode = "auto",
                 jitter_seed: int = 0, http_client: httpx.Client | None = None,
                 sleep: Callable[[float], None] = time.sleep, name: str | None = None) -> None:
        if not model:
            raise ConfigError("the openai brain needs a model name: openai:MODEL (e.g. openai:gpt-4o)")
        if max_attempts < 1:
            raise ConfigError(f"max_attempts must be >= 1, got {max_attempts}")
        if not settings.timeout_s > 0:
            raise ConfigError(f"--brain-timeout must be > 0 seconds, got {settings.timeout_s:g}")
        if settings.max_tokens is not None and settings.max_tokens < 1:
            raise ConfigError(f"--max-tokens must be >= 1, got {settings.max_tokens}")
        try:
            import openai
        except ImportError as exc:
            raise ConfigError(f"the openai brain needs the 'openai' package: {exc}") from exc
        self._openai = openai
        self.model = model
        self.name = name or f"openai:{model}"
        self.base_url = (base_url or os.environ.get("NAVGUARD_OPENAI_BASE_URL") or os.environ.get("OPENAI_BASE_URL")
                         or None)
        if self.base_url is not None:
            where = ("the brain's URL" if base_url else
                     "NAVGUARD_OPENAI_BASE_URL" if os.environ.get("NAVGUARD_OPENAI_BASE_URL") else "OPENAI_BASE_URL")
            check_base_url(self.base_url, where)
        key = api_key or os.environ.get("OPENAI_API_KEY")
        if not key:
            if self.base_url is None:
                raise ConfigError("OPENAI_API_KEY is not set (or pass base_url for a local OpenAI-compatible server)")
            key = "no-key"
        self.settings = settings
        self.timeout_s = float(settings.timeout_s)
        self.max_attempts = max_attempts
        self.backoff_base_s = backoff_base_s
        self.backoff_max_s = backoff_max_s
        self.max_retry_after_s = max_retry_after_s
        self.response_mode: ResponseMode = response_mode
        # jitter differs per trial (its seed) and stays reproducible, so trials that all get a 429
        # do not retry in lockstep
        self._rng = random.Random(f"{jitter_seed}:{settings.seed}")
        self._sleep = sleep
        kwargs: dict[str, Any] = {"base_url": self.base_url, "api_key": key, "timeout": self.timeout_s,
                                  "max_retries": 0}
        if http_client is not None:
            kwargs["http_client"] = http_client
            self._client = openai.OpenAI(**kwargs)
            self._shared = False
        else:
            self._client = _shared_client(kwargs)
            self._shared = True
        self._key = key if key != "no-key" else ""
        self.url = scrub_urls(_USERINFO.sub(r"\1", str(self._client.base_url).rstrip("/")))
        """The base URL as shown and stored: no credentials, query string or fragment."""

    def close(self) -> None:
        """Close the HTTP connection pool (shared clients stay open for the next brain)."""
        if not self._shared:
            self._client.close()

    def capabilities(self, ready_timeout_s: float = 0.0,
                     progress: Callable[[str], None] | None = None) -> Capabilities:
        """Whether the served model takes images, and its name as served, from ``GET /models``.

        llama.cpp reports ``architecture.input_modalities`` per model, Ollama a
        ``capabilities`` list (``vision``); OpenAI and vLLM say nothing, which gives
        ``images=None``. A server that is not ready (refused or timed-out connections, HTTP
        502/503/504 while it loads its model) is asked again every half second for up to
        ``ready_timeout_s`` seconds, saying so once through ``progress``; one still not ready
        then raises BrainError naming it: "unknown" never becomes "images".
        """
        oa = self._openai
        if not math.isfinite(ready_timeout_s) or ready_timeout_s < 0:
            raise ConfigError(f"--ready-timeout must be a finite number of seconds >= 0, got {ready_timeout_s!r}")
        t0 = time.monotonic()
        deadline = t0 + ready_timeout_s
        said = False
        while True:
            try:
                resp = self._client.with_options(timeout=min(self.timeout_s, 10.0)).get("/models", cast_to=object)
                break
            except (oa.APIConnectionError, oa.APITimeoutError) as exc:
                why = self.scrub(f"{type(exc).__name__}: {exc}")[:200]
            except oa.APIStatusError as exc:
                if exc.status_code not in NOT_READY:
                    return Capabilities(None, f"GET {self.url}/models answered HTTP {exc.status_code}")
                why = self.scrub(f"HTTP {exc.status_code}: {getattr(exc, 'message', '')}")[:200]
            left = deadline - time.monotonic()
            if left <= 0:
                waited = f" after {time.monotonic() - t0:.0f}s" if ready_timeout_s else ""
                raise BrainError(f"{self.url} is not ready{waited} ({why}): start its server (navguard serve-model) "
                                 "or wait longer (--ready-timeout)")
            if not said and progress is not None:
                progress(f"waiting up to {ready_timeout_s:g}s for {self.url} to get ready ({why})")
                said = True
            self._sleep(min(0.5, left))
        if said and progress is not None:
            progress(f"{self.url} is ready after {time.monotonic() - t0:.1f}s")
        entries = []
        if isinstance(resp, dict):
            for key in ("data", "models"):
                if isinstance(resp.get(key), list):
                    entries += [e for e in resp[key] if isinstance(e, dict)]
        names = {self.model}
        mine = [e for e in entries if names & {e.get("id"), e.get("name"), e.get("model"),
                                               *(a for a in (e.get("aliases") or []) if isinstance(a, str))}]
        candidates = mine or (entries if len({e.get("id") or e.get("name") for e in entries}) == 1 else [])
        served = next((str(e.get("id") or e.get("name"))[:200] for e in candidates
                       if isinstance(e.get("id") or e.get("name"), str)), None)
        for e in candidates:
            arch = e.get("architecture")
            modalities = arch.get("input_modalities") if isinstance(arch, dict) else None
            if isinstance(modalities, list):
                return Capabilities("image" in modalities, f"{self.url}/models: input_modalities {modalities}", served)
        for e in candidates:
            caps = e.get("capabilities")
            if isinstance(caps, list) and caps:
                return Capabilities(bool({"vision", "multimodal", "image"} & set(map(str, caps))),
                                    f"{self.url}/models: capabilities {caps}", served)
        return Capabilities(None, f"{self.url}/models does not say which inputs {self.model} takes", served)

    def _response_format(self, prompt: Prompt) -> dict[str, Any]:
        if self.response_mode == "json_object":
            return {"type": "json_object"}
        return {"type": "json_schema", "json_schema": {"name": SCHEMA_NAME, "strict": True,
                                                       "schema": prompt.response_schema}}

    def _backoff(self, attempt: int, retry_after: float | None) -> float:
        if retry_after is not None:
            return min(retry_after, self.max_retry_after_s)
        base = min(self.backoff_max_s, self.backoff_base_s * (2 ** attempt))
        return base * (0.5 + 0.5 * self._rng.random())

    def request_body(self, prompt: Prompt) -> dict[str, Any]:
        """The chat-completions body of one call (model, messages, format and the knobs)."""
        s = self.settings
        body: dict[str, Any] = {"model": self.model, "messages": prompt.messages, "temperature": s.temperature,
                      "response_format": self._response_format(prompt)}
        if s.seed is not None:
            body["seed"] = call_seed(s.seed, prompt.step, prompt.attempt)
        if s.max_tokens is not None:
            body["max_tokens"] = s.max_tokens
        return body

    def _within(self, left: float, body: dict[str, Any]) -> object | None:
        """The completion, or None when ``left`` seconds pass first.

        httpx's timeout bounds each read, not the call: a server that trickles its body a
        byte at a time would hold a call far past any deadline. The request runs on a
        daemon thread instead, and the caller stops waiting at the deadline (the thread
        ends with its own read timeout; its late answer is dropped)."""
        box: dict[str, Any] = {}  # the SDK's completion (or what it raised), handed across threads
        done = threading.Event()

        def work() -> None:
            try:
                box["resp"] = self._client.chat.completions.create(**body, timeout=left)
            except BaseException as exc:  # handed to the caller below, re-raised there
                box["exc"] = exc
            finally:
                done.set()

        threading.Thread(target=work, daemon=True, name="navguard-model-call").start()
        if not done.wait(left):
            return None
        if "exc" in box:
            raise box["exc"]
        return box["resp"]

    def _timeout(self, prompt: Prompt, t0: float, what: str) -> BrainTimeout:
        from navguard.prompt.tokens import estimate_prompt_tokens, tokenizer_name

        waited = time.perf_counter() - t0  # before counting tokens: a cold tokenizer is not the call's time
        return BrainTimeout(f"{what} after {waited:.1f}s (deadline {self.timeout_s:g}s) calling "
                            f"{self.model} at {self.url}", usage={"prompt_tokens": estimate_prompt_tokens(prompt),
                                                                  "completion_tokens": 0,
                                                                  "counted_by": tokenizer_name()},
                            latency_s=waited)

    def decide(self, prompt: Prompt) -> BrainReply:
        """One chat completion within the deadline; returns the raw reply text (parsed by the loop).

        Every error message is bounded and scrubbed: a server that echoes the API key, or a
        base URL with credentials in it, never puts them into a trial record or on stdout."""
        try:
            return self._decide(prompt)
        except BrainError as exc:
            clean = type(exc)(self.scrub(str(exc))[:2000], raw=exc.raw, usage=exc.usage, latency_s=exc.latency_s)
            raise clean from None

    def scrub(self, text: str) -> str:
        """``text`` without the API key and without credentials in URLs."""
        if self._key and len(self._key) >= 4:
            text = text.replace(self._key, "***")
        return scrub_urls(_USERINFO.sub(r"\1", text))

    def _decide(self, prompt: Prompt) -> BrainReply:
        oa = self._openai
        t0 = time.perf_counter()
        deadline = t0 + self.timeout_s
        last = ""
        attempt = 0
        while True:
            left = deadline - time.perf_counter()
            if left <= 0:
                raise self._timeout(prompt, t0, f"no reply ({last})" if last else "no reply")
            retry_after: float | None = None
            try:
                resp = self._within(left, self.request_body(prompt))
                if resp is None:
                    raise self._timeout(prompt, t0, "no complete reply")
                break
            except oa.APITimeoutError:
                raise self._timeout(prompt, t0, "timeout") from None
            except oa.BadRequestError as exc:
                text = str(exc)
                if _says_no_images(text):
                    raise self._no_images(exc, t0) from None
                if self.response_mode == "auto" and ("response_format" in text or "json_schema" in text):
                    self.response_mode = "json_object"  # the server does not take json_schema
                    continue
                raise BrainError(f"{self.model} at {self.url} rejected the request (400): {exc.message}",
                                 latency_s=time.perf_counter() - t0) from None
            except (oa.RateLimitError, oa.InternalServerError) as exc:
                if _says_no_images(str(exc)):
                    raise self._no_images(exc, t0) from None
                last = f"HTTP {exc.status_code}: {exc.message}"
                retry_after = _retry_after_s(exc.response.headers)
            except oa.APIStatusError as exc:
                if _says_no_images(str(exc)):
                    raise self._no_images(exc, t0) from None
                if exc.status_code < 500:
                    raise BrainError(f"{self.model} at {self.url} answered HTTP {exc.status_code}: {exc.message}",
                                     latency_s=time.perf_counter() - t0) from None
                last = f"HTTP {exc.status_code}: {exc.message}"
                retry_after = _retry_after_s(exc.response.headers)
            except oa.APIConnectionError as exc:
                last = f"connection failed: {exc}"
            except ValueError as exc:  # the SDK could not decode the body: HTML, truncated JSON, ...
                raise BrainError(f"{self.model} at {self.url} answered with a body that is not JSON ({exc})",
                                 latency_s=time.perf_counter() - t0) from None
            attempt += 1
            if attempt >= self.max_attempts:
                raise BrainError(f"{self.model} at {self.url} failed after {attempt} attempts; last: {last}",
                                 latency_s=time.perf_counter() - t0)
            pause = self._backoff(attempt - 1, retry_after)
            if time.perf_counter() + pause >= deadline:
                raise self._timeout(prompt, t0, f"no reply in time ({last})")
            self._sleep(pause)
        latency = time.perf_counter() - t0
        text, usage, served = self._read(resp, latency)
        return BrainReply(text=text, usage=usage, latency_s=latency,
                          model=self.model if served in ("", self.model) else f"{self.model} (served as {served})")

    def _read(self, resp: object, latency: float) -> tuple[str, Usage, str]:
        """Reply text, usage and served model name from a completion, whatever the server sent.

        The SDK does not validate a 200 body, so a hostile or broken server can send HTML,
        ``message: null``, usage as strings or absurd numbers: each is a BrainError with a
        one-line reason, or (usage) a count bounded to [0, 10**7]."""
        where = f"{self.model} at {self.url}"
        choices = getattr(resp, "choices", None)
        if isinstance(resp, (str, bytes)) or choices is None:
            preview = " ".join(str(resp)[:80].split())
            raise BrainError(f"{where} answered HTTP 200 with a body that is not a chat completion: {preview!r}",
                             latency_s=latency)
        if not isinstance(choices, list) or not choices:
            raise BrainError(f"{where} returned no choices", latency_s=latency)
        msg = getattr(choices[0], "message", None)
        raw_usage = getattr(resp, "usage", None)
        usage = Usage(prompt_tokens=_count(getattr(raw_usage, "prompt_tokens", 0)),
                      completion_tokens=_count(getattr(raw_usage, "completion_tokens", 0)))
        content = getattr(msg, "content", None)
        counts = {"prompt_tokens": usage.prompt_tokens, "completion_tokens": usage.completion_tokens}
        refusal = getattr(msg, "refusal", None)
        if content is None and isinstance(refusal, str) and refusal.strip():
            raise BrainRefusal(f"{self.model} refused: {' '.join(refusal.split())[:500]}", raw=refusal, usage=counts,
                               latency_s=latency)
        if content is None and getattr(msg, "tool_calls", None):
            content = ""  # tool calls instead of a reply: an empty, unusable reply (re-asked)
        if content is None:
            what = "no message" if msg is None else "no content"
            raise BrainError(f"{self.model} returned {what}", usage=counts, latency_s=latency)
        if not isinstance(content, str):
            raise BrainError(f"{where} sent message content of type {type(content).__name__}, not text",
                             latency_s=latency)
        served = getattr(resp, "model", "")
        return content, usage, served if isinstance(served, str) else ""

    def _no_images(self, exc: Exception, t0: float) -> BrainError:
        return BrainError(f"{self.model} at {self.url} takes no images ({getattr(exc, 'message', exc)}); "
                          "run it with --encoding text", latency_s=time.perf_counter() - t0)
