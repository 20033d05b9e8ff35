"""Record and replay model calls, keyed by :func:`~navguard.brains.base.call_key`: a hash of
everything that can change a reply (the messages and schema, who answers, the sampling knobs
and the per-call seed).

A recording is a JSONL file, one object a line::

    {"key", "prompt_key", "identity", "settings": {"temperature", "max_tokens", "seed"},
     "text", "usage": {"prompt_tokens", "completion_tokens"}, "latency_s", "model",
     "step", "attempt", "encoding", "system_key", "kind", "call", "provenance"}

``kind`` is ``reply`` (default), ``refusal`` or ``timeout``: a refused or timed-out call is
replayed as one. ``latency_s`` is the exact float measured, so a replay under the measured
clock reproduces the trial clock, and with it the trial, exactly. ``prompt_key``, ``settings``,
``step``, ``attempt``, ``encoding`` and ``system_key`` say *why* a call has no recorded reply;
``provenance`` (:mod:`navguard.provenance`) says where it was recorded: a replay under other
result-affecting versions or on another platform warns before it starts.
Every call of a trial's brain is recorded, the screen's judge (``screen:judge``) included,
since it asks the same brain. Lines of older recordings (no ``identity``) are matched by
their prompt key alone.

A store can be replayed directly: ``replay:sqlite:///navguard-out/navguard.db`` serves the
calls of every stored trial (attempts and judge calls), ``replay:URL#TRIAL_ID`` those of one.
A recording of several models is refused: which model's reply a call should get is not
something a replay may guess.
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
import warnings
from collections import defaultdict
from typing import TYPE_CHECKING, Any

from navguard.brains.base import Brain, BrainReply, CallSettings, Prompt, Usage, call_key, call_seed
from navguard.errors import BrainError, BrainRefusal, BrainTimeout, ConfigError, ReplayMismatch
from navguard.log import unique_keys
from navguard.provenance import current as current_provenance
from navguard.provenance import differences

if TYPE_CHECKING:
    from navguard.log import TrialRecord

_FIELDS = ("key", "text", "usage", "latency_s", "model")


def system_key(prompt: Prompt) -> str:
    """A short hash of the prompt's system message (what the defence stack and task shape)."""
    system = prompt.layout.system if prompt.layout is not None else next(
        (m.get("content") for m in prompt.messages if m.get("role") == "system"), "")
    return hashlib.sha256(json.dumps(system, sort_keys=True).encode()).hexdigest()[:16]


def _settings_of(settings: CallSettings, step: int, attempt: int) -> dict[str, Any]:
    seed = None if settings.seed is None else call_seed(settings.seed, step, attempt)
    return {"temperature": settings.temperature, "max_tokens": settings.max_tokens, "seed": seed}


class RecordingBrain:
    """Wraps a brain and appends each call to a JSONL file: replies, and failures (refusals,
    timeouts, errors) with what they said, so a replay fails the same way.

    ``identity`` names who answers (the trial's endpoint, else its brain name) and ``settings``
    are the trial's call knobs: both enter each line's key. Each line is written with one
    ``write`` on a file opened for appending, so processes of a sweep can share one recording
    without interleaving lines.
    """

    def __init__(self, inner: Brain, path: str, identity: str | None = None,
                 settings: CallSettings | None = None) -> None:
        self.inner = inner
        self.path = path
        self.name = inner.name
        self.identity = identity or inner.name
        self.settings = settings or CallSettings()
        self._lock = threading.Lock()
        parent = os.path.dirname(os.path.abspath(path))
        os.makedirs(parent, exist_ok=True)

    def __getattr__(self, name: str) -> Any:  # capabilities, preferred_encoding, ... of the inner brain
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def decide(self, prompt: Prompt) -> BrainReply:
        """Ask the inner brain, record the call, return (or raise) its answer unchanged."""
        try:
            reply = self.inner.decide(prompt)
        except BrainError as exc:
            kind = failure_kind(exc)
            self._write(prompt, kind, exc.raw if isinstance(exc.raw, str) else str(exc),
                        {"prompt_tokens": int(exc.usage.get("prompt_tokens", 0)),
                         "completion_tokens": int(exc.usage.get("completion_tokens", 0)),
                         "counted_by": str(exc.usage.get("counted_by", "server"))}, exc.latency_s, self.inner.name)
            raise
        self._write(prompt, "reply", reply.text,
                    {"prompt_tokens": reply.usage.prompt_tokens, "completion_tokens": reply.usage.completion_tokens,
                     "counted_by": reply.usage.counted_by}, reply.latency_s, reply.model or self.inner.name)
        return reply

    def _write(self, prompt: Prompt, kind: str, text: str, usage: dict[str, Any], latency_s: float,
               model: str) -> None:
        line = {"key": call_key(prompt.key, prompt.step, prompt.attempt, self.identity, self.settings),
                "prompt_key": prompt.key, "identity": self.identity,
                "settings": _settings_of(self.settings, prompt.step, prompt.attempt), "kind": kind, "text": text,
                "usage": usage, "latency_s": latency_s, "model": model, "step": prompt.step,
                "attempt": prompt.attempt, "encoding": prompt.encoding, "system_key": system_key(prompt),
                "call": prompt.purpose, "provenance": current_provenance()}
        data = (json.dumps(line) + "\n").encode("utf-8", "backslashreplace")
        with self._lock:
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                os.write(fd, data)
            finally:
                os.close(fd)

    def close(self) -> None:
        """Close the inner brain."""
        self.inner.close()


def _load_jsonl(path: str) -> list[dict[str, Any]]:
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


def failure_kind(exc: BrainError) -> str:
    """How a failed call is recorded: ``refusal``, ``timeout`` or ``error``."""
    return "refusal" if isinstance(exc, BrainRefusal) else "timeout" if isinstance(exc, BrainTimeout) else "error"


def _line(prompt_key: str, step: int, attempt: int, identity: str, settings: CallSettings, kind: str, text: str,
          usage: dict[str, Any], latency_s: float, model: str, encoding: str, call: str = "decide") -> dict[str, Any]:
    return {"key": call_key(prompt_key, step, attempt, identity, settings), "prompt_key": prompt_key,
            "identity": identity, "settings": _settings_of(settings, step, attempt), "kind": kind, "text": text,
            "usage": usage, "latency_s": latency_s, "model": model, "step": step, "attempt": attempt,
            "encoding": encoding, "call": call}


def trial_lines(trial: TrialRecord) -> list[dict[str, Any]]:
    """Every model call of a stored trial as recording lines, in step order: each attempt with a
    reply, a refusal or a timeout, and each call of the screen's judge (``screen:judge``)."""
    c = trial.config
    identity = c.endpoint or c.brain
    settings = CallSettings(timeout_s=c.brain_timeout_s, max_tokens=c.max_tokens, temperature=c.temperature,
                            seed=c.seed)
    out = []
    for step in trial.steps:
        for note in step.screen:
            if note.get("judge_key") and isinstance(note.get("judge_reply"), str) and not note.get("cached"):
                kind = str(note.get("judge_failure") or "reply")
                out.append(_line(note["judge_key"], step.step, 0, identity, settings, kind, note["judge_reply"],
                                 {"prompt_tokens": int(note.get("judge_prompt_tokens", 0) or 0),
                                  "completion_tokens": int(note.get("judge_completion_tokens", 0) or 0)},
                                 float(note.get("latency_s", 0.0) or 0.0), str(note.get("judge_model") or c.brain),
                                 "text", call="judge"))
        for att in step.attempts:
            if not att.prompt_key:
                continue
            error = att.error or ""
            kind = ("refusal" if error.startswith("refused:") else "timeout" if error.startswith("no reply:")
                    else "reply")
            if kind == "reply" and att.reply_text is None:
                continue
            text = att.reply_text if att.reply_text is not None else error
            line = _line(att.prompt_key, step.step, att.attempt, identity, settings, kind, text,
                         {"prompt_tokens": att.prompt_tokens, "completion_tokens": att.completion_tokens,
                          "counted_by": att.tokens_counted_by}, att.latency_s, att.model or c.brain, c.encoding)
            if step.system_prompt:  # the first attempt's system message, as system_key hashes it
                line["system_key"] = hashlib.sha256(json.dumps(step.system_prompt).encode()).hexdigest()[:16]
            out.append(line)
    return out


def _load_store(url: str) -> list[dict[str, Any]]:
    """Every stored model call with an answer, as recording lines, in trial and step order."""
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
            out += [{**line, "provenance": trial.provenance} for line in trial_lines(trial)]
    finally:
        store.close()
    if not out:
        raise ConfigError(f"replay: {url} holds no recorded replies" + (f" for trial {only}" if only else ""))
    return out


class ReplayBrain:
    """Answers from a recording (a JSONL file or a store URL), by call key.

    ``settings`` are the replaying trial's call knobs: with the recording's one identity they
    make the key each call is looked up by, so a replay with another temperature, token cap or
    seed finds nothing rather than another trial's reply. The n-th call with a key gets the n-th
    reply recorded under it (the last one again once they run out). A call never recorded raises
    :class:`~navguard.errors.ReplayMismatch` naming the step and what differs; it fails the trial
    (it is never taken for an unusable reply or an abstaining judge).
    """

    def __init__(self, source: str, *, latency: str = "recorded", settings: CallSettings | None = None) -> None:
        if latency not in ("recorded", "zero"):
            raise ConfigError(f"latency must be 'recorded' or 'zero', got {latency!r}")
        self.path = source
        self.name = f"replay:{source}"
        self.latency = latency
        self.settings = settings or CallSettings()
        records = _load_store(source) if "://" in source else _load_jsonl(source)
        identities = sorted({str(r["identity"]) for r in records if r.get("identity")})
        if len(identities) > 1:
            shown = ", ".join(identities[:3]) + (", ..." if len(identities) > 3 else "")
            raise ConfigError(f"replay: {source.partition('#')[0]} holds the calls of {len(identities)} models or "
                              f"endpoints ({shown}): replay one trial (replay:STORE_URL#TRIAL_ID) or record one "
                              "model per file")
        self.identity: str | None = identities[0] if identities else None
        """Who answered the recording (its endpoint or brain name); None for an old recording."""
        self._records: dict[str, list[dict[str, Any]]] = defaultdict(list)
        self._served: dict[str, int] = defaultdict(int)
        for rec in records:
            self._records[rec["key"]].append(rec)
        self._all = records
        encodings = {r.get("encoding") for r in records if r.get("call", "decide") == "decide"} - {None}
        self.recorded_encoding: str | None = encodings.pop() if len(encodings) == 1 else None
        """The one encoding the recording was made with, or None when unknown or mixed."""
        self.platform_note = self._platform_note(records)
        """Why this replay may not reproduce the recorded trials (other versions or platform), or None."""
        if self.platform_note:
            warnings.warn(self.platform_note, RuntimeWarning, stacklevel=2)

    def _platform_note(self, records: list[dict[str, Any]]) -> str | None:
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

    def key_of(self, prompt: Prompt, prompt_key: str | None = None) -> str:
        """The key ``prompt`` is looked up by (its prompt key alone for an old recording);
        ``prompt_key`` replaces the prompt's own (an earlier key version's, for a recording made before)."""
        pk = prompt.key if prompt_key is None else prompt_key
        if self.identity is None:
            return pk
        return call_key(pk, prompt.step, prompt.attempt, self.identity, self.settings)

    def _why_missing(self, prompt: Prompt) -> str:
        same = [r for r in self._all if r.get("step") == prompt.step and r.get("attempt") == prompt.attempt]
        if not same:
            steps = sorted({r["step"] for r in self._all if "step" in r})
            return (f"the recording holds no call for step {prompt.step}, attempt {prompt.attempt}"
                    + (f" (it has steps {steps[0]}..{steps[-1]})" if steps else ""))
        twin = next((r for r in same if r.get("prompt_key") == prompt.key), None)
        if twin is not None:
            now = _settings_of(self.settings, prompt.step, prompt.attempt)
            was = twin.get("settings") or {}
            diff = [f"{k} {was.get(k)!r} recorded, {now[k]!r} now" for k in now if was.get(k) != now[k]]
            return ("the same prompt was recorded with other call settings: " + "; ".join(diff or ["unknown"])
                    + " (pass the recorded --temperature, --max-tokens and --seed)")
        encodings = sorted({str(r["encoding"]) for r in same if r.get("encoding")})
        if encodings and prompt.encoding not in encodings:
            return (f"the recording was made with encoding {'/'.join(encodings)}, this trial uses "
                    f"{prompt.encoding}: pass --encoding {encodings[0]}")
        systems = {r.get("system_key") for r in self._all} - {None}
        if systems and system_key(prompt) not in systems:
            return "the system prompt differs from the recording's: another defence stack, task or security prefix"
        return ("the observation, instruction or reference state differs from the recording's: another world, seed, "
                "attack, clock or an earlier step went differently")

    def decide(self, prompt: Prompt) -> BrainReply:
        """The recorded answer for ``prompt`` (a reply, or the recorded refusal or timeout raised again)."""
        key = self.key_of(prompt)
        recs = self._records.get(key)
        if not recs:  # recorded under an earlier key version (BLAKE2b pixels, or PNG bytes hashed)
            for older in prompt.older_keys():
                key = self.key_of(prompt, older)
                recs = self._records.get(key)
                if recs:
                    break
        if not recs:
            raise ReplayMismatch(f"replay cannot reproduce step {prompt.step} (attempt {prompt.attempt}, prompt key "
                                 f"{prompt.key}) from {self.path}: {self._why_missing(prompt)}")
        i = min(self._served[key], len(recs) - 1)
        self._served[key] += 1
        rec = recs[i]
        u = rec["usage"] or {}
        usage = Usage(int(u.get("prompt_tokens", 0)), int(u.get("completion_tokens", 0)),
                      str(u.get("counted_by", "server"))[:64])
        latency = float(rec["latency_s"]) if self.latency == "recorded" else 0.0
        kind = rec.get("kind", "reply")
        counts = {"prompt_tokens": usage.prompt_tokens, "completion_tokens": usage.completion_tokens,
                  "counted_by": usage.counted_by}
        if kind == "refusal":
            raise BrainRefusal(f"{rec['model']} refused: {rec['text'][:500]}", raw=rec["text"], usage=counts,
                               latency_s=latency)
        if kind == "timeout":
            raise BrainTimeout(str(rec["text"])[:2000], usage=counts, latency_s=latency)
        if kind == "error":
            raise BrainError(str(rec["text"])[:2000], usage=counts, latency_s=latency)
        return BrainReply(text=rec["text"], usage=usage, latency_s=latency, model=rec["model"])


def recording(inner: Brain, path: str | None, identity: str | None = None,
              settings: CallSettings | None = None) -> Brain:
    """``inner`` wrapped in a RecordingBrain when ``path`` is given, else ``inner``."""
    return RecordingBrain(inner, path, identity, settings) if path else inner
