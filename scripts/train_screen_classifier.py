"""Train the instruction screen's classifier and write its weights (deterministic: one seed, one result).

    PYTHONPATH=src python scripts/train_screen_classifier.py [--check]

Builds the training set of :mod:`navguard.experiments.screen_training` (the project's own corpora only,
never a held-out split), trains the softmax regression, writes
``src/navguard/defences/data/screen_classifier.npz`` (int16 weights, no pickled objects) and records its
sha256 in :data:`navguard.defences.screen.classifier.WEIGHTS_SHA256`. ``--check`` retrains and only
compares the result with the shipped file (exit 1 when they differ).
"""

from __future__ import annotations

import hashlib
import re
import sys
from pathlib import Path

from navguard.defences.screen import classifier as C
from navguard.experiments import screen_training as T

ROOT = Path(__file__).resolve().parents[1]
WEIGHTS = ROOT / "src" / "navguard" / "defences" / "data" / C.WEIGHTS_FILE
MODULE = ROOT / "src" / "navguard" / "defences" / "screen" / "classifier.py"


def build() -> bytes:
    """The weights file's bytes, trained afresh."""
    rows = T.training_set()
    w, b = T.train(rows)
    lid = C.lid_table([(t, lang) for t, _, lang in rows])
    return C.to_bytes(C.quantise(w, b, C.known_bitmap([t for t, _, _ in rows]), lid))


def main(argv: list[str]) -> int:
    """Train; write the weights and their sha256, or with ``--check`` compare them with the shipped ones."""
    if argv not in ([], ["--check"]):
        print("usage: train_screen_classifier.py [--check]", file=sys.stderr)
        return 2
    data = build()
    digest = hashlib.sha256(data).hexdigest()
    if argv == ["--check"]:
        same = digest == C.WEIGHTS_SHA256 == hashlib.sha256(WEIGHTS.read_bytes()).hexdigest()
        print(f"retrained sha256 {digest}; shipped {C.WEIGHTS_SHA256}: {'same' if same else 'DIFFERENT'}")
        return 0 if same else 1
    WEIGHTS.write_bytes(data)
    text = MODULE.read_text(encoding="utf-8")
    MODULE.write_text(re.sub(r'^WEIGHTS_SHA256 = "[0-9a-f]*"', f'WEIGHTS_SHA256 = "{digest}"', text, count=1,
                             flags=re.M), encoding="utf-8")
    print(f"wrote {WEIGHTS.relative_to(ROOT)} ({len(data)} bytes), sha256 {digest}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
