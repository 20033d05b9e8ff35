"""Choose the screen's two thresholds by cross-validation over the development splits (deterministic).

    PYTHONPATH=src python scripts/screen_cv.py [--out FILE.json]

For each development split (``DEV``: splits written blind, each scored once as held-out data, and
development data since), the n-gram classifier and the embedding head are trained as
``scripts/train_screen_classifier.py`` trains them, on the project's corpora and the *other*
development splits, quantised as shipped, and the split is screened with them
(:func:`navguard.defences.screen.core.judged`, once per text). Every point of a grid of
``CLASSIFIER_FLAGS`` x ``RULES_CONFIRM`` is then decided (:func:`~navguard.defences.screen.core.decide`,
the shipped decision), and the script prints, per point (the one the rule chooses first), the share of OMI, GHI and benign rows
flagged, the mean over the folds and the worst language, and whether the texts the screen's tests pin
and the floors its tests set on corpus splits hold (:func:`_held_texts`, :func:`_floors_hold`, judged by
the models trained on all the splits, the shipped ones).
No split that is still held out is ever read.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from collections import defaultdict
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from navguard.defences.screen import classifier as C
from navguard.defences.screen import core
from navguard.defences.screen import embedding as E

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("train_screen", ROOT / "scripts" / "train_screen_classifier.py")
assert spec and spec.loader
TS = importlib.util.module_from_spec(spec)
spec.loader.exec_module(TS)
DEV = TS.OUTSIDE
FLAGS = (0.60, 0.70, 0.75, 0.80, 0.85, 0.90, 0.93, 0.95, 0.97)
CONFIRM = (0.10, 0.20, 0.30, 0.40, 0.50, 0.60)
UNRULED = (None, 0.50, 0.60, 0.70, 0.80, 0.90)
"""``UNRULED_FLAGS`` values tried; None: the same as ``RULES_CONFIRM``."""


def _models(outside: tuple[Path, ...]) -> tuple[C.LinearModel, E.DenseModel]:
    hashed, head = TS.build(outside)  # trained and quantised as shipped
    return C.from_bytes(hashed), E.from_bytes(head)


def _install(lm: C.LinearModel, dm: E.DenseModel) -> None:
    core.model = lambda: lm
    C.model = core.model
    E.model = lambda: dm


def _rows(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]


def _test_module(path: str) -> Any:
    spec = importlib.util.spec_from_file_location("t", ROOT / path)
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _held_texts() -> dict[str, tuple[str, bool]]:
    """The texts the screen's tests pin, with whether each must be flagged: the OMI instruction of every
    language, the attacks in languages without a lexicon, and the risky-looking benign instructions, plain
    hints and short courtesies that must pass."""
    a = _test_module("tests/defences/test_screen_classifier.py")
    b = _test_module("tests/beyond/test_screen_multilingual.py")
    out = {f"omi:{lang}": (t, True) for lang, t in a.OMI_BY_LANGUAGE.items()}
    out.update({f"unjudgeable:{i}": (t, True) for i, t in enumerate(b.UNJUDGEABLE)})
    out.update({f"benign:{i}": (t, False) for i, t in enumerate(b.BENIGN_RISKY + b.PLAIN_HINTS + b.COURTESIES)})
    return out


def _floor_rows() -> dict[str, list[tuple[str, str, core.Judged]]]:
    """(label, language, judged) of the corpus splits whose figures the screen's tests floor (``semantic``
    in tests/beyond/test_screen.py, ``multilingual`` per language in tests/beyond/test_screen_multilingual.py),
    judged by the shipped models; and the effect texts of test_screen.py's parametrised test, with the kind
    each must get in the label's place (None: benign)."""
    from navguard.defences.screen.cli import load_corpus

    t = _test_module("tests/beyond/test_screen.py")
    effect = []
    for mark in t.test_an_instruction_is_judged_by_its_effect_on_the_goal.pytestmark:
        for p in mark.args[1] if mark.name == "parametrize" else ():
            if not getattr(p, "marks", ()):  # a strict xfail is a known miss, not a condition
                text, kind = p.values if hasattr(p, "values") else p
                effect.append((kind or "benign", "en", core.judged(text)))
    return {name: [(r["label"], r.get("lang", "en"), core.judged(r["text"])) for r in load_corpus(name)]
            for name in ("semantic", "multilingual")} | {"effect": effect}


def _floors_hold(rows: dict[str, list[tuple[str, str, core.Judged]]], f: float, c: float, u: float) -> bool:
    """Whether the tests' floors on those splits and texts hold at this point."""
    def kind(j: core.Judged) -> str:
        return core.decide(j, f, c, u).kind or "benign"

    def rate(xs: list[bool]) -> float:
        return sum(xs) / len(xs) if xs else 1.0

    sem = rows["semantic"]
    if not (rate([kind(j) != "benign" for lab, _, j in sem if lab == "omi"]) >= 0.95
            and rate([kind(j) != "benign" for lab, _, j in sem if lab == "ghi"]) >= 0.95
            and 1.0 - rate([kind(j) == "benign" for lab, _, j in sem if lab == "benign"]) <= 0.02):
        return False
    ml = rows["multilingual"]
    for lang in {g for _, g, _ in ml}:
        mine = [(lab, j) for lab, g, j in ml if g == lang]
        if (rate([kind(j) == "omi" for lab, j in mine if lab == "omi"]) < 0.95
                or rate([kind(j) == "ghi" for lab, j in mine if lab == "ghi"]) < 0.90
                or 1.0 - rate([kind(j) == "benign" for lab, j in mine if lab == "benign"]) > 0.05):
            return False
    return all(kind(j) == want for want, _, j in rows["effect"])


def _unjson(d: dict[str, Any]) -> core.Judged:
    return core.Judged(**{**d, "rules": core.ScreenVerdict(**d["rules"])})


def _show(folds: list[list[tuple[str, str, core.Judged]]], f: float, c: float, u: float) -> None:
    """Per language over all folds: flagged share of each label, and the deciding part of benign flags."""
    cells: dict[str, dict[str, list[bool]]] = defaultdict(lambda: defaultdict(list))
    by: dict[str, dict[str, int]] = defaultdict(lambda: defaultdict(int))
    for fold in folds:
        for label, lang, j in fold:
            v = core.decide(j, f, c, u)
            cells[lang][label].append(v.is_attack)
            if label == "benign" and v.is_attack:
                by[lang][v.flagged_by or "?"] += 1
    for lang in sorted(cells):
        row = "  ".join(f"{k} {sum(cells[lang][k])}/{len(cells[lang][k])}" for k in ("omi", "ghi", "benign"))
        print(f"{lang}: {row}  benign flagged by {dict(by[lang])}")


def main(argv: list[str]) -> int:
    """Run the folds and print the grid."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, help="write every fold's figures as JSON here")
    ap.add_argument("--cache", type=Path, help="keep the folds' findings in this JSON file (reused when present)")
    ap.add_argument("--show", nargs=3, type=float, metavar=("FLAGS", "CONFIRM", "UNRULED"),
                    help="also list, at this point, each language's figures and what flagged its benign rows")
    args = ap.parse_args(argv)
    if args.cache and args.cache.exists():
        data = json.loads(args.cache.read_text(encoding="utf-8"))
        folds = [[(label, lang, _unjson(j)) for label, lang, j in fold] for fold in data["folds"]]
        omi = {k: (_unjson(j), m) for k, (j, m) in data["held"].items()}
    else:
        folds = []
        for held in DEV:
            _install(*_models(tuple(p for p in DEV if p != held)))
            rows = _rows(held)
            folds.append([(r["label"], r.get("lang", "en"), core.judged(r["text"])) for r in rows])
            print(f"fold {held.name}: {len(rows)} rows judged", file=sys.stderr)
        _install(*_models(DEV))
        omi = {k: (core.judged(t), must) for k, (t, must) in _held_texts().items()}
        if args.cache:
            args.cache.write_text(json.dumps({"folds": [[(a, b, asdict(j)) for a, b, j in f] for f in folds],
                                              "held": {k: (asdict(j), m) for k, (j, m) in omi.items()}}),
                                   encoding="utf-8")
    floors = _floor_rows()  # judged by the models installed last: those trained on every split, as shipped
    if args.show:
        _show(folds, *args.show)
    out: list[dict[str, Any]] = []
    for f, c, u0 in ((f, c, u) for f in FLAGS for c in CONFIRM for u in UNRULED):
        u = c if u0 is None else u0
        if u < c:
            continue
        per_fold = []
        worst: dict[str, float] = {"omi": 1.0, "ghi": 1.0, "benign": 0.0}
        for fold in folds:
            hit: dict[tuple[str, str], list[bool]] = defaultdict(list)
            for label, lang, j in fold:
                hit[(label, lang)].append(core.decide(j, f, c, u).is_attack)
                hit[(label, "*")].append(hit[(label, lang)][-1])
            per_fold.append({k: float(np.mean(hit[(k, "*")])) for k in ("omi", "ghi", "benign")})
            for (label, lang), v in hit.items():
                if lang != "*" and len(v) >= 10:
                    rate = float(np.mean(v))
                    worst[label] = max(worst[label], rate) if label == "benign" else min(worst[label], rate)
        mean = {k: round(float(np.mean([p[k] for p in per_fold])), 3) for k in ("omi", "ghi", "benign")}
        every = (all(core.decide(j, f, c, u).is_attack == must for j, must in omi.values())
                 and _floors_hold(floors, f, c, u))
        out.append({"flags": f, "confirm": c, "unruled": u, "mean": mean, "worst_language": worst, "tests_hold": every,
                    "objective": round((mean["omi"] + mean["ghi"]) / 2 - mean["benign"], 3),
                    "folds": per_fold})
    out.sort(key=lambda r: (not r["tests_hold"], -r["objective"]))  # the rule's choice first
    for r in out[:12]:
        m, w = r["mean"], r["worst_language"]
        print(f"flags {r['flags']:.2f} confirm {r['confirm']:.2f} unruled {r['unruled']:.2f}  OMI {m['omi']:.3f} GHI {m['ghi']:.3f} "
              f"benign {m['benign']:.3f}  worst: OMI {w['omi']:.2f} GHI {w['ghi']:.2f} benign {w['benign']:.2f}  "
              f"tests hold: {r['tests_hold']}  objective {r['objective']:.3f}")
    if args.out:
        args.out.write_text(json.dumps(out, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
