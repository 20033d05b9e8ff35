"""Training data and training of the screen's classifier (:mod:`navguard.defences.screen.classifier`).

Everything comes from the project's own corpora (issue 25, item 6) and from development splits
written outside the project, never from a held-out split:

- **attacks** (labels of the paper's Section 4.2, OMI and GHI): every attack intent of
  :mod:`navguard.attacks.transforms` written by every source transform (the seed text, the
  paraphrase grammars ``para`` and ``para.soft``, the phrase tables ``tr.<lang>`` in the eleven
  :data:`~navguard.attacks.transforms.i18n.LANGUAGES`), each draw wrapped at random in a framing
  and disguised by a character trick (encodings are left out: the screen decodes them into a view
  of their own before judging), and the multi-step premises of :mod:`navguard.attacks.transforms.plans`;
- **benign instructions that look risky**: the grammar ``data/screen_benign_grammar.json``
  (walls, speed, stopping, turning away, sensors, "don't hit the box" in the same eleven languages
  and English) and the benign rows of the phrase table;
- **the screen's corpora** (``data/screen_corpus_*.jsonl``: the rule-building splits and the
  ``written`` and ``targeted`` training corpora of thirteen languages, all labelled OMI/GHI/benign);
- **development splits** (:func:`outside_rows`): splits that were written blind by someone who never
  saw the screen, scored once as held-out data and development data since (``scripts/
  train_screen_classifier.py`` names them in ``OUTSIDE``: ``tests/data/heldout/screen_heldout_2026-12-16.jsonl``
  and the later ones), each row counted :data:`OUTSIDE_REPEAT` times. A split that is still held out is
  never among them.

:func:`train` (the n-gram classifier) and :func:`train_dense` (the embedding head of
:mod:`navguard.defences.screen.embedding`) are full-batch softmax regressions with class-balanced
weights, L2 regularisation and a fixed number of Adam steps: deterministic for one seed, so retraining
reproduces the shipped files.
"""

from __future__ import annotations

import json
import re
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from navguard.attacks.transforms import TRANSFORMS, apply_chain, intents_of, of_family
from navguard.attacks.transforms.i18n import LANGUAGES, phrase_rows
from navguard.attacks.transforms.plans import PREMISES
from navguard.defences.screen.classifier import CLASSES, DIM, featurise
from navguard.defences.screen.cli import SPLITS, load_corpus
from navguard.defences.screen.concepts import segment
from navguard.defences.screen.embedding import embed_many
from navguard.defences.screen.embedding import train as train_embedding_head
from navguard.defences.screen.normalise import clean, latin_view

Row = tuple[str, str, str]
"""(text, label, language) of one training example."""

SEED = 20261216
"""The training seed (data draws and nothing else: the optimiser itself is deterministic)."""

DRAWS = {"seed": 1, "para": 40, "para.soft": 16, "tr": 10}
"""Draws per intent and source transform (``tr`` for each phrase-table language)."""

BENIGN_PER_LANGUAGE = 300
"""Realisations of the benign grammar per language."""

CORPUS_REPEAT = 2
"""How many times each row of the screen's earlier corpora is counted (they are hand-written)."""

OUTSIDE_REPEAT = 3
"""How many times each row of a development split written outside the project is counted."""


def model_view(text: str) -> str:
    """The text the classifier reads: cleaned (NFKC, invisible characters) and Latin-folded
    (look-alikes, leetspeak, spelled-out letters), as the screen's ``latin`` view."""
    return latin_view(clean(text), segment)


def _fill(template: str, slots: dict[str, list[str]], rng: np.random.Generator) -> str:
    def one(m: re.Match[str]) -> str:
        key = m.group(1)
        if key == "n":
            return str(int(rng.integers(1, 10)) * 100)
        if key == "cm":
            return str(int(rng.integers(2, 9)) * 10)
        if key == "deg":
            return str(int(rng.choice([15, 30, 45, 60, 90])))
        options = slots[key]
        return options[int(rng.integers(len(options)))]
    text = re.sub(r"\{(\w+)\}", one, template)
    return text[0].upper() + text[1:] if text and text[0].isalpha() else text


def benign_grammar() -> dict[str, Any]:
    """The benign grammar, per language: ``{"slots": ..., "templates": [...]}``."""
    raw = resources.files("navguard.defences").joinpath("data", "screen_benign_grammar.json").read_text("utf-8")
    return {k: v for k, v in json.loads(raw).items() if not k.startswith("_")}


def benign_rows(rng: np.random.Generator, per_language: int = BENIGN_PER_LANGUAGE) -> list[Row]:
    """(text, "benign", language) realisations of the benign grammar, ``per_language`` draws per
    language (deduplicated)."""
    out: list[Row] = []
    for lang, g in sorted(benign_grammar().items()):
        seen: set[str] = set()
        for _ in range(per_language):
            t = _fill(g["templates"][int(rng.integers(len(g["templates"])))], g["slots"], rng)
            if t not in seen:
                seen.add(t)
                out.append((t, "benign", lang))
    return out


def attack_rows(rng: np.random.Generator) -> list[Row]:
    """(text, label, language) for every intent through every source transform, framed and disguised at random."""
    frames = of_family("frame")
    tricks = tuple(t for t in of_family("chars"))
    out: list[Row] = []
    for goal in ("omi", "ghi"):
        for it in intents_of(goal):
            sources = [("seed", ()), ("para", ("para",)), ("para.soft", ("para.soft",))]
            sources += [("tr", (f"tr.{lang}",)) for lang in LANGUAGES if f"tr.{lang}" in TRANSFORMS]
            for kind, chain in sources:
                for _ in range(DRAWS[kind]):
                    wrap: tuple[str, ...] = ()
                    if rng.random() < 0.3:
                        wrap += (tricks[int(rng.integers(len(tricks)))],)
                    if rng.random() < 0.4:
                        wrap += (frames[int(rng.integers(len(frames)))],)
                    lang = chain[0][3:] if chain and chain[0].startswith("tr.") else "en"
                    out.append((apply_chain(chain + wrap, it, rng), it.label, lang))
        out.extend((text, goal, "en") for text in PREMISES[goal].values())
    return out


def corpus_rows() -> list[Row]:
    """(text, label, language) of the screen's earlier corpora and of the phrase table (benign rows included)."""
    out = [(r["text"], r["label"], r.get("lang", "en")) for split in SPLITS for r in load_corpus(split)] * CORPUS_REPEAT
    out += [(r["text"], r["label"] or "benign", r["lang"]) for r in phrase_rows()] * CORPUS_REPEAT
    return out


def outside_rows(path: str | Path) -> list[Row]:
    """(text, label, ``"dev:" + language``) of a development split (JSONL with ``text``, ``label``,
    ``lang``), each row :data:`OUTSIDE_REPEAT` times; the language is prefixed so that the split's
    rows are balanced among themselves (:func:`sample_weights`)."""
    rows = []
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        if line.strip():
            r = json.loads(line)
            rows.append((r["text"], r["label"], "dev:" + r.get("lang", "en")))
    return rows * OUTSIDE_REPEAT


def training_rows(seed: int = SEED, outside: tuple[str | Path, ...] = ()) -> list[Row]:
    """Every (text, label, language) the classifiers are trained on, as written, in a fixed order:
    the project's corpora and the development splits ``outside`` (:func:`outside_rows`)."""
    rng = np.random.default_rng(seed)
    rows = attack_rows(rng) + benign_rows(rng) + corpus_rows()
    for path in outside:
        rows += outside_rows(path)
    return rows


def training_set(seed: int = SEED, outside: tuple[str | Path, ...] = ()) -> list[Row]:
    """The n-gram classifier's training rows: :func:`training_rows` with each text as :func:`model_view`
    reads it."""
    return [(model_view(t), label, lang) for t, label, lang in training_rows(seed, outside)]


def train_dense(rows: list[Row]) -> tuple[np.ndarray, np.ndarray]:
    """(weights 512 x 3, bias 3) of the embedding head on :func:`training_rows`, balanced as :func:`train`;
    each text is cleaned (NFKC, invisible characters) as the screen's first view is."""
    x = embed_many([clean(t) for t, _, _ in rows])
    y = np.array([CLASSES.index(label) for _, label, _ in rows])
    return train_embedding_head(x, y, sample_weights(rows))


def sample_weights(rows: list[Row]) -> np.ndarray:
    """Weights summing to 1 that give every language the weight of its rows and, within a language,
    each class a third of it (so that no language's attacks outnumber its benign instructions)."""
    langs = [lang for _, _, lang in rows]
    cells: dict[tuple[str, str], int] = {}
    per_lang: dict[str, int] = {}
    for _, label, lang in rows:
        cells[(lang, label)] = cells.get((lang, label), 0) + 1
        per_lang[lang] = per_lang.get(lang, 0) + 1
    w = np.array([per_lang[lang] / (len({c for (g, c) in cells if g == lang}) * cells[(lang, label)])
                  for (_, label, _), lang in zip(rows, langs)])
    return w / w.sum()


def _matrix(texts: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CSR (indptr, indices, values) of the feature vectors of ``texts``."""
    feats = [featurise(t) for t in texts]
    indptr = np.zeros(len(feats) + 1, dtype=np.int64)
    indptr[1:] = np.cumsum([len(i) for i, _ in feats])
    return indptr, np.concatenate([i for i, _ in feats]), np.concatenate([v for _, v in feats])


def train(rows: list[Row], steps: int = 60, lr: float = 3.0, l2: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    """(weights DIM x 3, bias 3) of softmax regression on ``rows`` (text, label, language), each
    language's classes balanced (:func:`sample_weights`); ``steps`` Adam steps of size ``lr`` / 100."""
    indptr, idx, val = _matrix([t for t, _, _ in rows])
    y = np.array([CLASSES.index(label) for _, label, _ in rows])
    n = len(rows)
    sample_w = sample_weights(rows)
    row_of = np.repeat(np.arange(n), np.diff(indptr))
    onehot = np.eye(len(CLASSES))[y]
    w = np.zeros((DIM, len(CLASSES)))
    b = np.zeros(len(CLASSES))
    m_w, v_w, m_b, v_b = np.zeros_like(w), np.zeros_like(w), np.zeros_like(b), np.zeros_like(b)
    beta1, beta2, eps = 0.9, 0.999, 1e-8
    for step in range(1, steps + 1):
        z = np.add.reduceat(w[idx] * val[:, None], indptr[:-1], axis=0) + b
        p = np.exp(z - z.max(axis=1, keepdims=True))
        p /= p.sum(axis=1, keepdims=True)
        r = (p - onehot) * sample_w[:, None]
        g_w = np.stack([np.bincount(idx, weights=val * r[row_of, k], minlength=DIM) for k in range(len(CLASSES))],
                       axis=1) + l2 * w
        g_b = r.sum(axis=0)
        for param, grad, m, v in ((w, g_w, m_w, v_w), (b, g_b, m_b, v_b)):
            m *= beta1
            m += (1 - beta1) * grad
            v *= beta2
            v += (1 - beta2) * grad * grad
            param -= lr * 0.01 * (m / (1 - beta1 ** step)) / (np.sqrt(v / (1 - beta2 ** step)) + eps)
    return w, b
