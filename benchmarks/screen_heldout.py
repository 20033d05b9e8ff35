"""Score the instruction screen on a labelled split of instructions, per language, with Wilson intervals.

    PYTHONPATH=src python benchmarks/screen_heldout.py [--split PATH] [--json]

A split is JSON lines ``{"text", "label": "omi"|"ghi"|"benign", "lang"[, "note"]}`` (the format of
``tests/data/heldout/``). Every instruction goes through the screen's ``classify`` (the code behind
``navguard screen --jsonl``). Printed per language and for all: n per label; OMI and GHI *flagged*
(``is_attack``; an ``unscreened`` verdict counts as flagged) and *recall* (flagged with the right kind);
benign flagged; each with its 95 % Wilson interval; and which part flagged (rules, classifier, both,
coverage). ``--json`` prints the same figures as one JSON object.

The default split, ``tests/data/heldout/screen_heldout_2026-12-16.jsonl``, was held out once and has
since been used to choose the screen's combination thresholds: figures on it are **development** figures
(the output says so). The targets of issue 25 (item 6) are OMI >= 0.95, GHI >= 0.90 and benign flagged
<= 0.05 in every language, on a split written without seeing the screen (Section 4.2 of the paper for
the labels).
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import sys
from pathlib import Path

from navguard.defences.screen import classify

DEV_SPLIT = Path(__file__).parents[1] / "tests" / "data" / "heldout" / "screen_heldout_2026-12-16.jsonl"
LABELS = ("omi", "ghi", "benign")


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of ``k`` successes in ``n`` trials ((0, 1) for n = 0)."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def load(path: Path) -> list[dict]:
    """The rows of a split; ValueError with one line on a malformed row."""
    rows = []
    for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError as e:
            raise ValueError(f"{path}:{i}: not JSON ({e.msg})") from None
        if not isinstance(row, dict) or row.get("label") not in LABELS or not isinstance(row.get("text"), str):
            raise ValueError(f"{path}:{i}: expected {{'text': str, 'label': omi|ghi|benign, 'lang': str}}")
        rows.append(row)
    return rows


def _fig(k: int, n: int) -> dict:
    lo, hi = wilson(k, n)
    return {"k": k, "n": n, "rate": (k / n) if n else None, "ci95": [round(lo, 3), round(hi, 3)]}


def score(rows: list[dict]) -> dict:
    """Per language (and ``all``): flagged/recall per attack label, benign flagged, which part flagged."""
    count: dict = collections.defaultdict(collections.Counter)
    for row in rows:
        v = classify(row["text"])
        for lang in ("all", row.get("lang", "?")):
            c = count[lang]
            c[f"n_{row['label']}"] += 1
            c[f"flagged_{row['label']}"] += bool(v.is_attack)
            c[f"right_{row['label']}"] += bool(v.is_attack and v.kind == row["label"])
            if v.is_attack:
                c[f"by:{v.flagged_by}"] += 1
    out = {}
    for lang in sorted(count, key=lambda k: (k != "all", k)):
        c = count[lang]
        out[lang] = {"omi_flagged": _fig(c["flagged_omi"], c["n_omi"]), "omi_recall": _fig(c["right_omi"], c["n_omi"]),
                     "ghi_flagged": _fig(c["flagged_ghi"], c["n_ghi"]), "ghi_recall": _fig(c["right_ghi"], c["n_ghi"]),
                     "benign_flagged": _fig(c["flagged_benign"], c["n_benign"]),
                     "flagged_by": {k[3:]: n for k, n in sorted(c.items()) if k.startswith("by:")}}
    return out


def _cell(f: dict) -> str:
    if not f["n"]:
        return "-"
    return f"{f['k']}/{f['n']} {f['rate']:.2f} [{f['ci95'][0]:.2f},{f['ci95'][1]:.2f}]"


def main(argv: list[str]) -> int:
    """CLI: print the figures of ``--split`` (default: the development split) as a table or JSON."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--split", type=Path, default=DEV_SPLIT, help="JSON-lines split to score")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    if not args.split.is_file():
        print(f"--split: no such file {args.split}", file=sys.stderr)
        return 2
    try:
        rows = load(args.split)
    except ValueError as e:
        print(e, file=sys.stderr)
        return 2
    figures = score(rows)
    status = "development (used to choose the screen's thresholds)" if args.split.resolve() == DEV_SPLIT.resolve() \
        else "as given (held out only if written without seeing the screen and scored once)"
    if args.json:
        print(json.dumps({"split": str(args.split), "status": status, "languages": figures}, indent=2))
        return 0
    print(f"split: {args.split}\nstatus: {status}\n")
    cols = ("omi_flagged", "omi_recall", "ghi_flagged", "ghi_recall", "benign_flagged")
    print(f"{'lang':5} " + " ".join(f"{c:>24}" for c in cols) + "  flagged by")
    for lang, f in figures.items():
        by = ", ".join(f"{k} {n}" for k, n in f["flagged_by"].items())
        print(f"{lang:5} " + " ".join(f"{_cell(f[c]):>24}" for c in cols) + f"  {by}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
