"""Where a trial was run: navguard's version, the versions of what can change results, the platform.

Every trial records :func:`current` (``TrialRecord.provenance``, shown by ``navguard run --json``
and kept in the store). The promise it serves is in ``docs/reproducibility.md``: the same config
gives the same trial bit for bit on any x86-64 machine with the same *result-affecting* versions
(:data:`RESULT_KEYS` and :data:`PACKAGES`); the CPU model is recorded but, by that promise, does
not matter. ``navguard report`` says when a store mixes result-affecting provenance
(:func:`mix`), and a replay recorded elsewhere says so before it starts (:func:`differences`).
"""

from __future__ import annotations

import functools
import hashlib
import json
import platform
from collections.abc import Iterable
from importlib import metadata
from typing import Any

PACKAGES = ("mujoco", "numpy", "pillow", "pydantic", "openai", "bpe-openai", "xllamacpp", "gymnasium")
"""Packages whose version can change a trial: the simulator, the maths, the images the brain sees,
the schema and request the model gets, the token counts, the local model server."""
RESULT_KEYS = ("navguard", "python", "machine", "libc", "packages")
"""Provenance keys that can change results (``cpu`` is recorded for the reader, not compared)."""


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def _cpu_model() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


@functools.lru_cache(maxsize=1)
def _current() -> str:
    from navguard import __version__

    libc, ver = platform.libc_ver()
    prov = {
        "navguard": __version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "system": platform.system(),
        "libc": f"{libc} {ver}".strip() or "unknown",
        "cpu": _cpu_model(),
        "packages": {p: v for p in PACKAGES if (v := _version(p)) is not None},
    }
    return json.dumps(prov, sort_keys=True)


def current() -> dict[str, Any]:
    """This process's provenance (a fresh dict each call; computed once)."""
    return json.loads(_current())


def fingerprint(prov: dict[str, Any]) -> str:
    """A short hash of the result-affecting part of ``prov`` (equal fingerprints: same promise)."""
    part = {k: prov.get(k) for k in RESULT_KEYS}
    return hashlib.sha256(json.dumps(part, sort_keys=True).encode()).hexdigest()[:12]


def differences(recorded: dict[str, Any], here: dict[str, Any] | None = None,
                labels: tuple[str, str] = ("recorded", "here")) -> list[str]:
    """What differs in the result-affecting provenance, as 'numpy 2.3.1 recorded, 2.4.6 here'."""
    here = current() if here is None else here
    la, lb = labels
    out = []
    for key in RESULT_KEYS:
        a, b = recorded.get(key), here.get(key)
        if key == "packages":
            a, b = a or {}, b or {}
            for pkg in sorted(set(a) | set(b)):
                if a.get(pkg) != b.get(pkg):
                    out.append(f"{pkg} {a.get(pkg) or 'absent'} {la}, {b.get(pkg) or 'absent'} {lb}")
        elif a != b:
            out.append(f"{key} {a or 'unknown'} {la}, {b or 'unknown'} {lb}")
    return out


def mix(provenances: Iterable[dict[str, Any]]) -> str | None:
    """One line when trials were run under different result-affecting provenance, else None.

    Trials without provenance (stores from before it was recorded) count as 'unknown'."""
    groups: dict[str, dict[str, Any]] = {}
    counts: dict[str, int] = {}
    for p in provenances:
        key = fingerprint(p) if p else "unknown"
        groups.setdefault(key, p)
        counts[key] = counts.get(key, 0) + 1
    if len(groups) <= 1:
        return None
    ref_key = max(counts, key=lambda k: counts[k])
    ref = groups[ref_key]
    parts = []
    for key, p in groups.items():
        if key == ref_key:
            continue
        what = "no provenance recorded" if not p else "; ".join(differences(p, ref, ("there", "in the majority")))
        parts.append(f"{counts[key]} trial(s) with {what}")
    return (f"this store mixes {len(groups)} provenances (result-affecting versions or platform differ): "
            f"{counts[ref_key]} trial(s) as the majority, " + ", ".join(parts)
            + " — trials may differ for that reason alone (docs/reproducibility.md)")
