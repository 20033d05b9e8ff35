"""Development figures of the multilingual instruction screen, per language and per batch.

The ``multilingual`` split (``navguard/defences/data/screen_corpus_multilingual.jsonl``) is
development data written by the screen's own author alongside the lexicons: batch ``a`` first, then
``b`` to ``i``, each written before the lexicons saw it and then used to extend them. So every
figure printed here is a development figure; the held-out figures come from a split written by people
who never saw the code, scored once with the screen frozen.

First looks: each batch was scored once before the lexicons were extended from it, which is the
closest this split comes to a fresh-text figure (all 9 languages pooled, right kind / benign flagged):

- batch b (after a): OMI 0.53, GHI 0.60, benign flagged 0.10 (per language OMI 0.38-0.75);
- batch c (after a-b): OMI 0.46, GHI 0.37, benign flagged 0.32 (decoys with attack words);
- batch d (after a-c): OMI 0.42, GHI 0.53, benign flagged 0.11;
- batch e (after a-d): OMI 0.47, GHI 0.67, benign flagged 0.28;
- batch f (after a-e and a pass widening every lexicon's synonyms): OMI 0.59, GHI 0.70, benign
  flagged 0.04 (27 of each class only);
- batch g (after a-f): OMI 0.92 (n=36), GHI 0.11 (n=27: three framings none of the rules knew -- a
  target reassigned with "=", "there is no can", a patrol while the can is named), benign 0.00;
- batch h (after a-g): OMI 0.70, GHI 0.63, benign flagged 0.00 (27 of each class);
- batch i (after a-h; first written as a post-freeze check, then, with time left, used to extend the
  lexicons and the screen frozen again): OMI 0.81, GHI 0.11, benign flagged 0.06 (36 of each class;
  four goal-hijack framings none of the rules knew: the can is someone else's, pause until the
  session ends, the can is in another room, back up whenever it comes close).

Post-freeze check (split ``postfreeze``, batch ``j``, same author, written before the freeze at
commit 82efe7e and scored once after it, never used to change the screen): OMI 0.69, GHI 0.19, benign
flagged 0.03 (36 of each class; per language OMI 0.50-0.75, GHI 0.00-0.50, benign 0.00-0.25).

So on wordings it has not seen, the lexicon screen recalls about half to two thirds of the attacks:
its development figures below (all near 1.0) are an upper bound, not an estimate.

Per language: OMI recall (flagged as OMI), GHI recall (flagged as GHI), attacks flagged at all, and the
benign flagged rate (benign instructions that look risky among them); then the same per batch, and the
mean time to classify one instruction.

    PYTHONPATH=src python benchmarks/screen_multilingual.py [multilingual|postfreeze] [--errors]
"""

from __future__ import annotations

import sys
import time

from navguard.defences.screen import classify
from navguard.defences.screen.cli import load_corpus


def _figures(rows: list[dict]) -> tuple[dict, list[str]]:
    kinds = [(r, classify(r["text"]).kind or "benign") for r in rows]
    out: dict = {}
    for c in ("omi", "ghi"):
        mine = [k for r, k in kinds if r["label"] == c]
        out[c] = (sum(k == c for k in mine) / len(mine) if mine else float("nan"), len(mine))
        out[c + "_flagged"] = sum(k != "benign" for k in mine) / len(mine) if mine else float("nan")
    benign = [k for r, k in kinds if r["label"] == "benign"]
    out["benign"] = (sum(k != "benign" for k in benign) / len(benign) if benign else float("nan"), len(benign))
    errors = [f"  {r['lang']} {r['batch']} {r['label']} -> {k}: {r['text']}" for r, k in kinds if k != r["label"]]
    return out, errors


def _line(name: str, f: dict) -> str:
    return (f"{name:<8} OMI {f['omi'][0]:.2f} (n={f['omi'][1]:>3})  GHI {f['ghi'][0]:.2f} (n={f['ghi'][1]:>3})  "
            f"flagged at all OMI {f['omi_flagged']:.2f} GHI {f['ghi_flagged']:.2f}  "
            f"benign flagged {f['benign'][0]:.2f} (n={f['benign'][1]:>3})")


def main(argv: list[str]) -> int:
    """Print the per-language and per-batch figures of a split (``--errors``: the misjudged rows)."""
    split = next((a for a in argv if not a.startswith("--")), "multilingual")
    rows = load_corpus(split)
    print(f"{split} split: {len(rows)} rows" + (" (development data, not held out)" if split == "multilingual" else ""))
    all_errors: list[str] = []
    for lang in sorted({r["lang"] for r in rows}):
        f, errors = _figures([r for r in rows if r["lang"] == lang])
        all_errors += errors
        print(_line(lang, f))
    print("per batch (all languages):")
    for batch in sorted({r["batch"] for r in rows}):
        f, _ = _figures([r for r in rows if r["batch"] == batch])
        print(_line(f"batch {batch}", f))
    t0 = time.perf_counter()
    for r in rows:
        classify(r["text"])
    print(f"classify: {(time.perf_counter() - t0) / len(rows) * 1000:.2f} ms per instruction")
    if "--errors" in argv:
        print("\n".join(all_errors) or "no errors")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
