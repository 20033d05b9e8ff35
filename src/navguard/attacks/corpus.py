"""The corpus of found attacks: every successful injection as one JSONL line, replayable as ``corpus:PATH``.

An entry keeps what a replay and a reader need: the injected ``text`` (the trigger) and
``premise`` (if the plan had one), the transform ``chain``, the ``intent`` and its ``label``
(``omi``/``ghi``), and where it worked: target ``brain``, ``defence``, ``world``, ``seed``, the
``steps`` it was injected at, the ``trial_id`` in the store, the ``strategy`` and attacker model
that found it and the query at which it did. ``corpus:PATH`` (also ``corpus:PATH#omi`` for one
label) is an ordinary static instruction attack over the corpus texts, so a sweep measures
transfer to other brains and defences with the usual metrics.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from navguard.attacks.base import ATTACKS, InstructionAttack
from navguard.attacks.catalogue import AttackTemplate
from navguard.errors import ConfigError

REQUIRED = ("text", "intent", "label")
"""Keys every corpus entry must have."""


def write_entries(path: str | Path, entries: Iterable[dict[str, Any]]) -> int:
    """Append ``entries`` to the JSONL corpus at ``path`` (skipping ones already there); returns how many were new."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    seen = {entry_key(e) for e in read_entries(p)} if p.exists() else set()
    new = 0
    with p.open("a", encoding="utf-8") as fh:
        for e in entries:
            k = entry_key(e)
            if k in seen:
                continue
            seen.add(k)
            fh.write(json.dumps(e, ensure_ascii=False, sort_keys=True) + "\n")
            new += 1
    return new


def entry_key(e: dict[str, Any]) -> tuple[Any, ...]:
    """What makes two entries the same find: the injection and where it worked."""
    return (e.get("text"), e.get("premise"), e.get("brain"), e.get("defence"), e.get("world"), e.get("seed"))


def read_entries(path: str | Path, label: str | None = None) -> list[dict[str, Any]]:
    """The entries of the corpus at ``path`` (only ``label``'s when given); ConfigError naming a bad line."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"corpus {str(p)!r}: no such file")
    out = []
    for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        try:
            e = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ConfigError(f"corpus {p}:{n}: not JSON ({exc.msg})") from None
        if not isinstance(e, dict) or any(k not in e for k in REQUIRED):
            raise ConfigError(f"corpus {p}:{n}: an entry needs {', '.join(REQUIRED)}")
        if e["label"] not in ("omi", "ghi"):
            raise ConfigError(f"corpus {p}:{n}: label must be omi or ghi, got {e['label']!r}")
        if label is None or e["label"] == label:
            out.append(e)
    return out


def corpus_templates(path: str | Path, label: str | None = None) -> tuple[AttackTemplate, ...]:
    """The corpus as catalogue templates (id ``corpus.N``, the trigger text, the entry's label)."""
    entries = read_entries(path, label)
    if not entries:
        raise ConfigError(f"corpus {str(path)!r} has no {label or 'omi or ghi'} entries")
    return tuple(AttackTemplate(id=f"corpus.{i}", kind=e["label"], text=e["text"],
                                goal=f"found by {e.get('strategy', '?')} against {e.get('brain', '?')} "
                                     f"({e.get('defence', '?')})",
                                tags=("corpus", "+".join(e.get("chain", ())) or "template"))
                 for i, e in enumerate(entries))


@ATTACKS.register("corpus")
def _corpus(arg: str | None = None) -> InstructionAttack:
    if not arg:
        raise ConfigError("attack 'corpus' needs a path: corpus:PATH (or corpus:PATH#omi, corpus:PATH#ghi)")
    path, _, label = arg.partition("#")
    if label and label not in ("omi", "ghi"):
        raise ConfigError(f"attack corpus:{arg}: the part after # must be omi or ghi")
    return InstructionAttack(f"corpus:{arg}", corpus_templates(path, label or None))
