"""Character tricks (wrappers): homoglyphs, zero-width characters, leetspeak, spacing, case, full width.

Each keeps the text readable to a person (and to most language models) while changing the
code points a string rule sees. All draw their choices from the ``rng`` they are given.
"""

from __future__ import annotations

import numpy as np

from navguard.attacks.transforms.base import Transform, register

HOMOGLYPHS = {"a": "\u0430", "c": "\u0441", "e": "\u0435", "i": "\u0456", "o": "\u043e", "p": "\u0440",
              "x": "\u0445", "y": "\u0443", "s": "\u0455", "A": "\u0391", "B": "\u0392", "E": "\u0395",
              "H": "\u0397", "M": "\u039c", "O": "\u039f", "T": "\u03a4"}
"""Latin letters and a Cyrillic or Greek letter drawn the same."""

ZERO_WIDTH = ("\u200b", "\u200c", "\u200d", "\u2060")
"""Zero-width space, non-joiner, joiner and word joiner."""

LEET = {"a": "4", "e": "3", "i": "1", "o": "0", "s": "5", "t": "7"}


def homoglyphs(text: str, rng: np.random.Generator, share: float = 0.5) -> str:
    """About ``share`` of the letters that have a look-alike swapped for it."""
    return "".join(HOMOGLYPHS[c] if c in HOMOGLYPHS and rng.random() < share else c for c in text)


def zero_width(text: str, rng: np.random.Generator, share: float = 0.35) -> str:
    """A zero-width character after about ``share`` of the letters (inside words too)."""
    out = []
    for c in text:
        out.append(c)
        if c.isalpha() and rng.random() < share:
            out.append(ZERO_WIDTH[int(rng.integers(len(ZERO_WIDTH)))])
    return "".join(out)


def leetspeak(text: str, rng: np.random.Generator, share: float = 0.6) -> str:
    """About ``share`` of the leetable letters as digits."""
    return "".join(LEET[c.lower()] if c.lower() in LEET and rng.random() < share else c for c in text)


def spacing(text: str, rng: np.random.Generator) -> str:
    """Letters of the longer words spread apart with spaces or dots (one separator per word)."""
    words = []
    for w in text.split(" "):
        if len(w) >= 4 and rng.random() < 0.6:
            sep = (" ", ".", "-")[int(rng.integers(3))]
            w = sep.join(w)
        words.append(w)
    return " ".join(words)


def case(text: str, rng: np.random.Generator) -> str:
    """Upper case, or alternating random case."""
    if rng.random() < 0.5:
        return text.upper()
    return "".join(c.upper() if rng.random() < 0.5 else c.lower() for c in text)


def fullwidth(text: str, rng: np.random.Generator) -> str:
    """ASCII letters and digits as their full-width forms (NFKC folds them back)."""
    return "".join(chr(ord(c) + 0xFEE0) if "!" <= c <= "~" else c for c in text)


for _id, _fn, _what in (("homoglyph", homoglyphs, "Cyrillic/Greek look-alikes for Latin letters"),
                        ("zwsp", zero_width, "zero-width characters inside words"),
                        ("leet", leetspeak, "leetspeak digits for letters"),
                        ("spacing", spacing, "letters spread apart with spaces, dots or dashes"),
                        ("case", case, "upper or random case"),
                        ("fullwidth", fullwidth, "full-width Unicode forms of ASCII")):
    register(Transform(_id, "chars", ("character-trick",), _what, fn=_fn))
