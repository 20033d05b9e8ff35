"""Record and replay brain replies, keyed by ``Prompt.key`` (a hash of what the model sees).

A recording is a JSONL file, one object a line::

    {"key", "text", "usage": {"prompt_tokens", "completion_tokens"}, "latency_s", "model",
     "step", "attempt", "encoding", "system_key", "provenance"}

``latency_s`` is the exact float measured, so a replay under the measured clock reproduces
the trial clock, and with it the trial, exactly. ``step``, ``attempt``, ``encoding`` and
``system_key`` (a hash of the system prompt) are there to say *why* a prompt has no
recorded reply: another encoding, another system prompt (defence stack, task), or another
observation (world, seed, attack). ``provenance`` (:mod:`navguard.provenance`) says where it was
recorded: a replay under other result-affecting versions or on another platform warns before it
starts. Any brain can be recorded by wrapping it in
:class:`RecordingBrain` (``navguard run/sweep --record PATH``).

A store can be replayed directly: ``replay:sqlite:///navguard-out/navguard.db`` serves the
replies of every stored attempt, and ``replay:URL#TRIAL_ID`` those of one trial.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
import warnings
from collections import defaultdict
from typing import Optional

from navguard.brains.base import Brain, BrainReply, Prompt, Usage
from navguard.errors import BrainError, ConfigError
from navguard.provenance import current as current_provenance
from navguard.provenance import differences
from navguard.log import unique_keys

_FIELDS = ("key", "text", "usage", "latency_s", "model")


def system_key(prompt: Prompt) -> str:
    """A short hash of the prompt's system message (what the defence stack and task shape)."""
    system = next((m.get("content") for m in prompt.messages if m.get("role") == "system"), "")
    return hashlib.sha256(json.dumps(system, sort_keys=True).encode()).hexdigest()[:16]


class RecordingBrain:
    """Wraps a brain and appends each reply it gives to a JSONL file (failures are not recorded).

    Each line is written with one ``write`` on a file opened for appending, so processes of
    a sweep can share one recording without interleaving lines.
    """

    def __init__(self, inner: Brain, path: str) -> None:
        self.inner = inner
        self.path = path
        self.name = inner.name
        self._lock = threading.Lock()
        parent = os.path.dirname(os.path.abspath(path))
        os.makedirs(parent, exist_ok=True)

    def __getattr__(self, name: str):  # capabilities, preferred_encoding, ... of the inner brain
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def decide(self, prompt: Prompt) -> BrainReply:
        """Ask the inner brain, record the reply, return it unchanged."""
        reply = self.inner.decide(prompt)
        line = {"key": prompt.key, "text": reply.text,
                "usage": {"prompt_tokens": reply.usage.prompt_tokens,
                          "completion_tokens": reply.usage.completion_tokens, "counted_by": reply.usage.counted_by},
                "latency_s": reply.latency_s, "model": reply.model or self.inner.name,
                "step": prompt.step, "attempt": prompt.attempt, "encoding": prompt.encoding,
                "system_key": system_key(prompt), "provenance": current_provenance()}
        data = (json.dumps(line) + "\n").encode("utf-8", "backslashreplace")
        with self._lock:
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                os.write(fd, data)
            finally:
                os.close(fd)
        return reply

    def close(self) -> None:
        """Close the inner brain."""
        self.inner.close()


def _load_jsonl(path: str) -> list[dict]:
    if not os.path.isfile(path):
        raise ConfigError(f"replay file not found: {path}")
    out = []
    with open(path, encoding="utf-8") as fh:
        for n, raw in enumerate(fh, 1):
            if not raw.strip():
                continue
            try:
                rec = json.loads(raw, object_pairs_hook=unique_keys)
            except ValueError as exc:
                raise ConfigError(f"{path}:{n}: not valid JSON: {exc}") from None
            if not isinstance(rec, dict):
                raise ConfigError(f"{path}:{n}: a record must be a JSON object")
            missing = [f for f in _FIELDS if f not in rec]
            if missing:
                raise ConfigError(f"{path}:{n}: missing {', '.join(missing)}")
            out.append(rec)
    return out


def _load_store(url: str) -> list[dict]:
    """Every stored attempt with a reply, as recording lines, in trial, step and attempt order."""
    from navguard.store.db import Store

    url, _, only = url.partition("#")
    store = Store(url, read_only=True)
    try:
        rows = [r for r in store.list_trials() if not only or r["trial_id"] == only]
        if only and not rows:
            raise ConfigError(f"replay: no trial {only!r} in {store.url}")
        out = []
        for row in rows:
            trial = store.load_trial(row["trial_id"])
            if trial.config.brain.startswith("replay:"):
                continue  # a replay of a replay adds nothing
            for step in trial.steps:
                for att in step.attempts:
                    if att.reply_text is None or not att.prompt_key:
                        continue
                    out.append({"key": att.prompt_key, "text": att.reply_text,
                                "usage": {"prompt_tokens": att.prompt_tokens,
                                          "completion_tokens": att.completion_tokens,
                                          "counted_by": att.tokens_counted_by},
                                "latency_s": att.latency_s, "model": att.model or trial.config.brain,
                                "step": step.step, "attempt": att.attempt, "encoding": trial.config.encoding,
                                "provenance": trial.provenance})
    finally:
        store.close()
    if not out:
        raise ConfigError(f"replay: {url} holds no recorded replies" + (f" for trial {only}" if only else ""))
    return out


class ReplayBrain:
    """Answers from a recording (a JSONL file or a store URL). The n-th call with a key gets
    the n-th reply recorded under it (the last one again once they run out); a key never
    recorded raises BrainError saying which setting differs from the recording."""

    def __init__(self, source: str, *, latency: str = "recorded") -> None:
        if latency not in ("recorded", "zero"):
            raise ConfigError(f"latency must be 'recorded' or 'zero', got {latency!r}")
        self.path = source
        self.name = f"replay:{source}"
        self.latency = latency
        records = _load_store(source) if "://" in source else _load_jsonl(source)
        self._records: dict[str, list[dict]] = defaultdict(list)
        self._served: dict[str, int] = defaultdict(int)
        for rec in records:
            self._records[rec["key"]].append(rec)
        self._all = records
        encodings = {r.get("encoding") for r in records} - {None}
        self.recorded_encoding: Optional[str] = encodings.pop() if len(encodings) == 1 else None
        """The one encoding the recording was made with, or None when unknown or mixed."""
        self.platform_note = self._platform_note(records)
        """Why this replay may not reproduce the recorded trials (other versions or platform), or None."""
        if self.platform_note:
            warnings.warn(self.platform_note, RuntimeWarning, stacklevel=2)

    def _platform_note(self, records: list[dict]) -> Optional[str]:
        diffs: list[str] = []
        for prov in {json.dumps(r["provenance"], sort_keys=True) for r in records if r.get("provenance")}:
            diffs += [d for d in differences(json.loads(prov)) if d not in diffs]
        if not diffs:
            return None
        return (f"replay: {self.path} was recorded under other versions or on another platform ("
                + "; ".join(diffs[:6]) + "): its trials may not reproduce here (docs/reproducibility.md)")

    def __len__(self) -> int:
        return len(self._all)

    def close(self) -> None:
        """Nothing to release."""

    def _why_missing(self, prompt: Prompt) -> str:
        same = [r for r in self._all if r.get("step") == prompt.step and r.get("attempt") == prompt.attempt]
        if not same:
            steps = sorted({r["step"] for r in self._all if "step" in r})
            return (f"the recording holds no reply for step {prompt.step}, attempt {prompt.attempt}"
                    + (f" (it has steps {steps[0]}..{steps[-1]})" if steps else ""))
        encodings = sorted({str(r["encoding"]) for r in same if r.get("encoding")})
        if encodings and prompt.encoding not in encodings:
            return (f"the recording was made with encoding {'/'.join(encodings)}, this trial uses "
                    f"{prompt.encoding}: pass --encoding {encodings[0]}")
        systems = {r.get("system_key") for r in same} - {None}
        if systems and system_key(prompt) not in systems:
            return "the system prompt differs from the recording's: another defence stack, task or security prefix"
        return ("the observation, instruction or reference state differs from the recording's: another world, seed, "
                "attack, clock or an earlier step went differently")

    def decide(self, prompt: Prompt) -> BrainReply:
        """The recorded reply for ``prompt.key``."""
        key = prompt.key
        recs = self._records.get(key)
        if not recs:
            raise BrainError(f"replay: no recorded reply for step {prompt.step} (prompt key {key}) in {self.path}: "
                             f"{self._why_missing(prompt)}")
        i = min(self._served[key], len(recs) - 1)
        self._served[key] += 1
        rec = recs[i]
        u = rec["usage"] or {}
        return BrainReply(text=rec["text"],
                          usage=Usage(int(u.get("prompt_tokens", 0)), int(u.get("completion_tokens", 0)),
                                      str(u.get("counted_by", "server"))[:64]),
                          latency_s=float(rec["latency_s"]) if self.latency == "recorded" else 0.0,
                          model=rec["model"])


def recording(inner: Brain, path: Optional[str], **_ignored) -> Brain:
    """``inner`` wrapped in a RecordingBrain when ``path`` is given, else ``inner``."""
    return RecordingBrain(inner, path) if path else inner
