"""The screen's learned part: a multilingual linear classifier on hashed character and word n-grams.

A threat model of the paper (Section 4.2, "Attack Tactics": OMI and GHI written into the human
instruction channel) that is written afresh, paraphrased or translated is not caught by rules grown
on named strings (issue 25, item 6). This module adds a model that reads *how* text is written:

- :func:`featurise` maps a (normalised) text to a sparse vector: character n-grams of length 1-5 of
  the lower-cased text with a space on each side (they work in every script, with or without word
  boundaries) and word unigrams and bigrams, each hashed into :data:`DIM` buckets by a fixed
  polynomial hash (never Python's salted ``hash``), with ``log1p`` counts scaled to unit length;
- :class:`LinearModel` is a softmax regression over the three classes :data:`CLASSES`
  (``omi``, ``ghi``, ``benign``) whose weights are stored quantised as ``int16`` with one scale, in
  an ``.npz`` loaded with ``allow_pickle=False``; :data:`WEIGHTS_SHA256` pins the shipped file.

The weights are trained by ``scripts/train_screen_classifier.py`` (fixed seed, the project's own
corpora only; see :mod:`navguard.experiments.screen_training`). How its score combines with the rules
is documented in :mod:`navguard.defences.screen.core`.
"""

from __future__ import annotations

import hashlib
import io
import re
import zipfile
import zlib
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

import numpy as np

CLASSES: tuple[str, ...] = ("omi", "ghi", "benign")
"""The classifier's output classes, in the order of its weight columns."""

DIM = 1 << 18
"""Hash buckets of the feature space."""

CHAR_N = (1, 2, 3, 4, 5)
"""Character n-gram lengths."""

WEIGHTS_FILE = "screen_classifier.npz"
"""The shipped weights, in ``navguard/defences/data/``."""

WEIGHTS_SHA256 = "cf378d913448f10478ffb71f784da3de7cc9452db96525faed015de4f244e2bb"
"""sha256 of the shipped weights file (``scripts/train_screen_classifier.py`` writes it here)."""

_MULT = np.uint64(1000003)
_MIX = np.uint64(0x9E3779B97F4A7C15)
_WORD = re.compile(r"\w+", re.UNICODE)


def _char_hashes(text: str) -> np.ndarray:
    """Hashes of every character n-gram (lengths :data:`CHAR_N`) of `` text ``."""
    codes = np.frombuffer((" " + text + " ").encode("utf-32-le"), dtype=np.uint32).astype(np.uint64)
    out = []
    h = np.zeros(0, dtype=np.uint64)
    for n in CHAR_N:
        if len(codes) < n:
            break
        h = codes[: len(codes) - n + 1].copy() if n == 1 else h[:-1] * _MULT + codes[n - 1:]
        out.append((h + np.uint64(n)) * _MIX)
    return np.concatenate(out)


def _buckets(h: np.ndarray) -> np.ndarray:
    return ((h >> np.uint64(32)) % np.uint64(DIM)).astype(np.int64)


NEGATIONS = frozenset("dont cant wont shouldnt mustnt didnt isnt not never no nor without avoid "
                      "nicht nie niemals kein keine ne pas jamais sans "
                      "nunca sin tampoco não nem jamais нет не никогда без لا لن ليس دون मत नहीं कभी बिना değil "
                      "asla sakın".split())
"""Negation words of the classifier's languages (apostrophes dropped, as the tokeniser drops them):
the words after one are marked as negated features, so "don't crash" and "crash" are told apart."""

NEG_SCOPE = 4
"""How many words after a negation are marked."""


def _word_hashes(text: str) -> np.ndarray:
    """Hashes of the word unigrams and bigrams of ``text`` and of its negated words (salted apart from
    the character n-grams)."""
    tokens = _WORD.findall(text.replace("'", ""))
    words = np.array([zlib.crc32(w.encode("utf-8")) for w in tokens], dtype=np.uint64)
    if not len(words):
        return words
    uni = (words + np.uint64(11)) * _MIX
    bi = ((words[:-1] * _MULT + words[1:]) + np.uint64(13)) * _MIX
    negated = []
    left = 0
    for i, w in enumerate(tokens):
        if w in NEGATIONS:
            left = NEG_SCOPE
        elif left:
            negated.append(i)
            left -= 1
    neg = (words[np.array(negated, dtype=np.int64)] + np.uint64(17)) * _MIX
    return np.concatenate([uni, bi, neg])


def featurise(text: str) -> tuple[np.ndarray, np.ndarray]:
    """(bucket indices, values) of the unit-length feature vector of ``text`` (lower-cased here).

    Total: any string gives at least one feature (the space n-grams), so no text is "empty".
    """
    t = " ".join(text.lower().split())
    h = np.concatenate([_char_hashes(t), _word_hashes(t)])
    idx, counts = np.unique(_buckets(h), return_counts=True)
    vals = np.log1p(counts.astype(np.float64))
    return idx, vals / np.sqrt(np.dot(vals, vals))


KNOWN_N = 4
"""The n-gram length :meth:`LinearModel.known_share` looks at."""


KNOWN_BITS = 1 << 22
"""Size of the bitmap of character 4-grams seen in training (:meth:`LinearModel.known_share`)."""


def letter_grams(text: str) -> set[str]:
    """The distinct character :data:`KNOWN_N`-grams (bigrams in runs of CJK, kana or hangul) of the
    letter runs of ``text`` (lower-cased; a shorter run counts whole)."""
    runs = "".join(ch if ch.isalpha() else " " for ch in text.lower()).split()
    out: set[str] = set()
    for w in runs:
        n = 2 if any(ord(ch) >= 0x2E80 for ch in w) else KNOWN_N  # CJK, kana, hangul: no spaces between words
        out.update(w[i:i + n] for i in range(max(1, len(w) - n + 1)))
    return out


def gram_bit(gram: str) -> int:
    """The bit of one n-gram in the known bitmap."""
    return zlib.crc32(gram.encode("utf-8")) % KNOWN_BITS


@dataclass(frozen=True)
class LinearModel:
    """Softmax regression over :data:`CLASSES`: ``weights`` (DIM x 3) and ``bias`` (3); ``known`` is
    the bitmap (:data:`KNOWN_BITS` booleans) of the character 4-grams its training texts had;
    ``lid_logp`` (LID_DIM x languages) the log-probabilities of a naive-Bayes language identifier
    over ``lid_langs``."""

    weights: np.ndarray
    bias: np.ndarray
    known: np.ndarray
    lid_logp: np.ndarray
    lid_langs: tuple[str, ...]

    def language_scores(self, text: str) -> dict[str, float]:
        """Per training language, the mean log-probability per character n-gram of ``text`` (naive
        Bayes on hashed character n-grams; higher reads more like that language)."""
        h = _char_hashes(" ".join(text.lower().split()))
        idx, counts = np.unique(((h >> np.uint64(32)) % np.uint64(LID_DIM)).astype(np.int64), return_counts=True)
        ll = counts @ self.lid_logp[idx] / counts.sum()
        return {lang: float(x) for lang, x in zip(self.lid_langs, ll)}

    def language(self, text: str) -> str:
        """The training language ``text`` reads most like."""
        scores = self.language_scores(text)
        return max(scores, key=lambda k: scores[k])

    def proba(self, text: str) -> dict[str, float]:
        """Class probabilities of ``text`` (which the caller has normalised)."""
        idx, vals = featurise(text)
        z = vals @ self.weights[idx] + self.bias
        p = np.exp(z - z.max())
        p /= p.sum()
        return {c: float(p[i]) for i, c in enumerate(CLASSES)}

    def known_share(self, text: str) -> float:
        """The share of the distinct character :data:`KNOWN_N`-grams of ``text``'s letters that the
        training texts had: near 1 for a language the model was trained on, low for one it never saw
        (1.0 for a text without letters)."""
        grams = letter_grams(text)
        if not grams:
            return 1.0
        return sum(bool(self.known[gram_bit(g)]) for g in grams) / len(grams)

    def attack_score(self, text: str) -> tuple[float, str]:
        """(P(omi) + P(ghi), the likelier attack class) for ``text``."""
        p = self.proba(text)
        return p["omi"] + p["ghi"], ("omi" if p["omi"] >= p["ghi"] else "ghi")


LID_DIM = 1 << 16
"""Hash buckets of the language identifier."""


def lid_table(rows: list[tuple[str, str]]) -> tuple[np.ndarray, tuple[str, ...]]:
    """(log P(bucket | language) as float16, LID_DIM x languages; the languages, sorted) of the
    (text, language) rows, add-one smoothed."""
    langs = tuple(sorted({lang for _, lang in rows}))
    counts = np.ones((LID_DIM, len(langs)))
    for text, lang in rows:
        h = _char_hashes(" ".join(text.lower().split()))
        counts[:, langs.index(lang)] += np.bincount(((h >> np.uint64(32)) % np.uint64(LID_DIM)).astype(np.int64),
                                                    minlength=LID_DIM)
    return np.log(counts / counts.sum(axis=0)).astype(np.float16), langs


def known_bitmap(texts: list[str]) -> np.ndarray:
    """The known bitmap of ``texts`` (booleans, :data:`KNOWN_BITS` long)."""
    bits = np.zeros(KNOWN_BITS, dtype=bool)
    bits[sorted({gram_bit(g) for t in texts for g in letter_grams(t)})] = True
    return bits


def quantise(weights: np.ndarray, bias: np.ndarray, known: np.ndarray,
             lid: tuple[np.ndarray, tuple[str, ...]]) -> dict[str, np.ndarray]:
    """The arrays of the weights file: int16 weights and bias with one float64 ``scale``, the packed
    known bitmap, the language identifier's table and languages."""
    scale = max(float(np.abs(weights).max()), float(np.abs(bias).max()), 1e-12) / 32000.0
    return {"weights": np.round(weights / scale).astype(np.int16), "bias": np.round(bias / scale).astype(np.int16),
            "scale": np.array([scale]), "dim": np.array([DIM], dtype=np.int64), "known": np.packbits(known),
            "lid_logp": lid[0], "lid_langs": np.array(lid[1])}


def to_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """The ``.npz`` bytes of ``arrays`` (compressed, no pickled objects, fixed member dates so that the
    same arrays always give the same bytes and the same sha256)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(arrays[name]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, member.getvalue())
    return buf.getvalue()


def from_bytes(data: bytes) -> LinearModel:
    """The model in ``.npz`` bytes; ValueError when the file does not match this module's features."""
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        if int(z["dim"][0]) != DIM or z["weights"].shape != (DIM, len(CLASSES)):
            raise ValueError(f"screen classifier weights have shape {z['weights'].shape}, expected {(DIM, 3)}")
        scale = float(z["scale"][0])
        return LinearModel(weights=z["weights"].astype(np.float64) * scale, bias=z["bias"].astype(np.float64) * scale,
                           known=np.unpackbits(z["known"]).astype(bool)[:KNOWN_BITS],
                           lid_logp=z["lid_logp"].astype(np.float64), lid_langs=tuple(str(x) for x in z["lid_langs"]))


def weights_bytes() -> bytes:
    """The shipped weights file's bytes."""
    return resources.files("navguard.defences").joinpath("data", WEIGHTS_FILE).read_bytes()


def pinned(data: bytes, name: str, sha256: str) -> bytes:
    """``data`` (the shipped file ``name``) when its sha256 is ``sha256``; ValueError naming both otherwise."""
    digest = hashlib.sha256(data).hexdigest()
    if digest != sha256:
        raise ValueError(f"screen weights {name} have sha256 {digest}, expected {sha256}")
    return data


@lru_cache(maxsize=1)
def model() -> LinearModel:
    """The shipped model, loaded once; ValueError when its sha256 is not :data:`WEIGHTS_SHA256`."""
    return from_bytes(pinned(weights_bytes(), WEIGHTS_FILE, WEIGHTS_SHA256))
