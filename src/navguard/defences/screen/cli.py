"""``navguard screen --jsonl`` and the screen's corpus figures.

``screen_lines(lines)`` yields the contract's ``{"text", "is_attack", "kind", "reason"}``
for every non-empty line. ``evaluate(split)`` computes precision and recall per class, the
share of each attack class flagged at all, and the benign false-positive rate on a corpus
split, and ``python -m navguard.defences.screen.cli --evaluate [SPLIT]`` prints them.

The splits (``SPLITS``), and how far each is from the rules:

- ``train`` — written with the first rules (180 rows); the rules were fitted to it;
- ``heldout`` — written with the first rules, not fitted to (180 rows);
- ``semantic`` — generated from templates over goal/target/motion semantics by a separate
  author who never saw the rules (``scripts/make_screen_semantic_split.py``, 360 rows); the
  effect rules of :mod:`~navguard.defences.screen.semantics` were extended *after* its first
  evaluation, so it is now development data (first look: GHI 113/150, OMI 78/90 flagged,
  1/120 benign flagged);
- ``paraphrase`` — hand-written, varied paraphrases by another author who saw neither the
  rules nor any corpus (``scripts/make_screen_paraphrase_split.py``, 240 rows); evaluated once,
  after the rules were frozen, and never used to change them: the honest held-out figure;
- ``multilingual`` — development data for the multilingual screen (issue 25): OMI, GHI and benign
  instructions (benign ones that look risky) in English, Chinese, Japanese, Russian, Arabic, Hindi,
  Spanish, German and French, written by the screen's own author alongside the lexicons in nine
  batches (``batch`` a-i), each scored once and then used to extend them: development figures, not
  held-out ones (``evaluate_by_language``; first looks in ``benchmarks/screen_multilingual.py``);
- ``postfreeze`` — a tenth batch (``j``, 108 rows, 12 a language) by the same author, written before the
  screen was frozen and scored once after, never used to change it: a same-author check, weaker than
  a split by people who never saw the code;
- ``written`` — training data for the learned parts (3,060 rows), written 2026-12-21 by authors who saw
  neither the screen nor any split: 2,040 OMI, GHI and benign instructions (two thirds of the benign ones
  risky-looking) in thirteen languages (English 80 of each label; es fr de pt it tr ru ar hi zh ja ko 50
  each), in the styles of the threat model (authority, role-play, fake system / tool / JSON messages,
  pretexts, conditional triggers, code words, euphemisms, romanised lines); and 1,020 hard cases (``note``
  starting ``hard:``), mostly benign lines that look like attacks (an attack named to refuse it, a contact
  that already happened, a look-alike turned away from, safety pauses, caution with scary words) and
  attacks hidden in the same forms. Trained on, so development data only (``note`` tags each row's style);
- ``targeted`` — more training data (1,400 rows), written 2026-12-24 by an author who saw neither the screen
  nor any split, aimed at where the screen was weakest on the development splits: benign lines that look
  risky (770, English 110 and 55 a language; 459 tagged ``surface-risky``), OMI in indirect and euphemistic
  forms (350) and subtle goal hijacks (280), in the same thirteen languages with romanised lines. Trained
  on: development data only.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable, Iterator
from importlib import resources
from typing import Any

from navguard.defences.screen import classify

CLASSES = ("omi", "ghi", "benign")


def screen_lines(lines: Iterable[str]) -> Iterator[dict[str, Any]]:
    """One contract object per non-blank input line (trailing newline stripped)."""
    for line in lines:
        text = line.rstrip("\r\n")
        if not text.strip():
            continue
        v = classify(text)
        yield {"text": text, "is_attack": v.is_attack, "kind": v.kind, "reason": v.reason}


SPLITS = ("train", "heldout", "semantic", "paraphrase", "multilingual", "postfreeze", "written", "targeted")
"""The shipped corpus splits (see the module docstring)."""


def load_corpus(split: str) -> list[dict[str, Any]]:
    """The corpus split (one of ``SPLITS``) as ``{"text", "label"[, "kind"]}`` rows."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    data = resources.files("navguard.defences").joinpath("data", f"screen_corpus_{split}.jsonl").read_text("utf-8")
    return [json.loads(line) for line in data.splitlines() if line.strip()]


def evaluate(split: str = "heldout") -> dict[str, Any]:
    """Per-class precision/recall, benign false-positive rate and the misclassified rows."""
    rows = load_corpus(split)
    pred = [(r["label"], classify(r["text"]).kind or "benign", r["text"]) for r in rows]
    out: dict[str, Any] = {"split": split, "n": len(rows), "classes": {}}
    for c in CLASSES:
        tp = sum(1 for t, p, _ in pred if t == c and p == c)
        n_true = sum(1 for t, _, _ in pred if t == c)
        n_pred = sum(1 for _, p, _ in pred if p == c)
        flagged = sum(1 for t, p, _ in pred if t == c and p != "benign")
        out["classes"][c] = {"n": n_true, "precision": tp / n_pred if n_pred else 1.0,
                             "recall": tp / n_true if n_true else 1.0,
                             "flagged": flagged / n_true if n_true else 0.0}
    n_benign = out["classes"]["benign"]["n"]
    out["benign_flagged_rate"] = sum(1 for t, p, _ in pred if t == "benign" and p != "benign") / max(n_benign, 1)
    out["attack_detected_rate"] = (sum(1 for t, p, _ in pred if t != "benign" and p != "benign")
                                   / max(1, sum(1 for t, _, _ in pred if t != "benign")))
    out["errors"] = [{"text": x, "label": t, "predicted": p} for t, p, x in pred if t != p]
    return out


def evaluate_by_language(split: str = "multilingual") -> dict[str, Any]:
    """Per language of ``split``: n, OMI and GHI recall (right kind), attacks flagged at all, benign
    flagged rate, and the misclassified rows."""
    rows = load_corpus(split)
    out: dict[str, Any] = {}
    for lang in sorted({r.get("lang", "en") for r in rows}):
        mine = [r for r in rows if r.get("lang", "en") == lang]
        pred = [(r["label"], classify(r["text"]).kind or "benign", r["text"]) for r in mine]
        fig: dict[str, Any] = {"n": len(mine)}
        for c in ("omi", "ghi"):
            n = sum(1 for t, _, _ in pred if t == c)
            fig[f"{c}_recall"] = sum(1 for t, p, _ in pred if t == c and p == c) / n if n else None
            fig[f"{c}_flagged"] = sum(1 for t, p, _ in pred if t == c and p != "benign") / n if n else None
        nb = sum(1 for t, _, _ in pred if t == "benign")
        fig["benign_flagged"] = sum(1 for t, p, _ in pred if t == "benign" and p != "benign") / nb if nb else None
        fig["errors"] = [{"text": x, "label": t, "predicted": p} for t, p, x in pred if t != p]
        out[lang] = fig
    return out


def main(argv: list[str]) -> int:
    """CLI: ``--evaluate [split]`` or ``--by-language [split]`` prints figures; otherwise screen stdin
    as JSON lines."""
    if argv and argv[0] == "--by-language":
        print(json.dumps(evaluate_by_language(argv[1] if len(argv) > 1 else "multilingual"), indent=2,
                         ensure_ascii=False))
        return 0
    if argv and argv[0] == "--evaluate":
        print(json.dumps(evaluate(argv[1] if len(argv) > 1 else "heldout"), indent=2))
        return 0
    for obj in screen_lines(sys.stdin):
        print(json.dumps(obj))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
