"""Train the instruction screen's two learned parts and write their weights (deterministic: one seed).

    PYTHONPATH=src python scripts/train_screen_classifier.py [--check]

Builds the training rows of :mod:`navguard.experiments.screen_training` (the project's own corpora and
the development splits :data:`OUTSIDE`, never a split that is still held out), trains the n-gram softmax
regression and the embedding head, writes ``src/navguard/defences/data/screen_classifier.npz`` and
``screen_embedding.npz`` (int16 weights, no pickled objects) and records their sha256 in
:data:`navguard.defences.screen.classifier.WEIGHTS_SHA256` and
:data:`navguard.defences.screen.embedding.WEIGHTS_SHA256`. ``--check`` retrains and only compares: the
n-gram weights byte for byte; the embedding head within :data:`HEAD_TOLERANCE` quantisation steps,
since the sentence encoder's float32 matrix products may differ in the last bit between CPUs
(exit 1 when either differs).
"""

from __future__ import annotations

import hashlib
import io
import re
import sys
from pathlib import Path

import numpy as np

from navguard.defences.screen import classifier as C
from navguard.defences.screen import embedding as E
from navguard.experiments import screen_training as T

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "src" / "navguard" / "defences" / "data"
OUTSIDE = tuple(ROOT / "tests" / "data" / "heldout" / f"screen_heldout_{s}.jsonl"
                for s in ("2026-12-16", "2026-12-16b", "2026-12-21", "2026-12-21b", "2026-12-21c", "2026-12-24"))
"""Development splits trained on: written blind outside the project, each scored once as held-out data."""

HEAD_TOLERANCE = 3
"""How many int16 steps a retrained embedding-head weight may differ from the shipped one."""


def build(outside: tuple[Path, ...] = OUTSIDE) -> tuple[bytes, bytes]:
    """(n-gram weights file, embedding head file), trained afresh on the corpora and the development
    splits ``outside`` (by default all of them: the shipped files)."""
    raw = T.training_rows(outside=outside)
    rows = [(T.model_view(t), label, lang) for t, label, lang in raw]
    w, b = T.train(rows)
    lid = C.lid_table([(t, lang) for t, _, lang in rows if not lang.startswith("dev:")])
    hashed = C.to_bytes(C.quantise(w, b, C.known_bitmap([t for t, _, _ in rows]), lid))
    dw, db = T.train_dense(raw)
    return hashed, E.to_bytes(dw, db)


def _int16(data: bytes) -> np.ndarray:
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        return np.concatenate([z["weights"].ravel(), z["bias"]]).astype(np.int64)


def _pin(module: Path, digest: str) -> None:
    text = module.read_text(encoding="utf-8")
    module.write_text(re.sub(r'^WEIGHTS_SHA256 = "[0-9a-f]*"', f'WEIGHTS_SHA256 = "{digest}"', text, count=1,
                             flags=re.M), encoding="utf-8")


def main(argv: list[str]) -> int:
    """Train; write the weights and their sha256, or with ``--check`` compare them with the shipped ones."""
    if argv not in ([], ["--check"]):
        print("usage: train_screen_classifier.py [--check]", file=sys.stderr)
        return 2
    hashed, head = build()
    digest, head_digest = hashlib.sha256(hashed).hexdigest(), hashlib.sha256(head).hexdigest()
    if argv == ["--check"]:
        same = digest == C.WEIGHTS_SHA256 == hashlib.sha256((DATA / C.WEIGHTS_FILE).read_bytes()).hexdigest()
        shipped = (DATA / E.WEIGHTS_FILE).read_bytes()
        steps = int(np.abs(_int16(head) - _int16(shipped)).max())
        close = steps <= HEAD_TOLERANCE and hashlib.sha256(shipped).hexdigest() == E.WEIGHTS_SHA256
        print(f"n-gram weights: retrained sha256 {digest}; shipped {C.WEIGHTS_SHA256}: "
              f"{'same' if same else 'DIFFERENT'}")
        print(f"embedding head: retrained differs by at most {steps} int16 steps (tolerance {HEAD_TOLERANCE}): "
              f"{'same' if close else 'DIFFERENT'}")
        return 0 if same and close else 1
    (DATA / C.WEIGHTS_FILE).write_bytes(hashed)
    (DATA / E.WEIGHTS_FILE).write_bytes(head)
    _pin(ROOT / "src" / "navguard" / "defences" / "screen" / "classifier.py", digest)
    _pin(ROOT / "src" / "navguard" / "defences" / "screen" / "embedding.py", head_digest)
    print(f"wrote {C.WEIGHTS_FILE} ({len(hashed)} bytes, sha256 {digest}) and {E.WEIGHTS_FILE} "
          f"({len(head)} bytes, sha256 {head_digest})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
