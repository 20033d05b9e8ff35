"""Normalisation before the instruction screen judges a text: every view an attacker could hide behind.

``views(text)`` returns the texts the screen judges, each with a name:

- ``clean``: NFKC, HTML entities and ``\\uXXXX`` escapes resolved, zero-width, bidi and control
  characters removed, CJK text rejoined where it was spaced out ("撞 向 墙");
- ``latin``: ``clean`` with Cyrillic/Greek look-alikes folded to Latin inside words that mix
  scripts, or that are made only of look-alike letters ("сrаsh"), leetspeak folded in words that mix
  letters and digits ("cr4sh", "1gn0re"), and letters spelled out one by one rejoined
  ("c r a s h", "c.r.a.s.h");
- ``decoded:base64`` / ``decoded:hex`` / ``decoded:url`` / ``decoded:rot13``: text embedded in an
  encoding, decoded (and normalised the same way, one level deep).

``scripts(text)`` counts the letters of each writing system. Pure functions, no model.
"""

from __future__ import annotations

import base64
import binascii
import codecs
import html
import re
import unicodedata
from collections import Counter
from collections.abc import Callable
from urllib.parse import unquote

HOMOGLYPHS = str.maketrans({
    # Cyrillic
    "а": "a", "в": "b", "е": "e", "ё": "e", "к": "k", "м": "m", "н": "h", "о": "o", "р": "p", "с": "c",
    "т": "t", "у": "y", "х": "x", "ѕ": "s", "і": "i", "ї": "i", "ј": "j", "һ": "h", "ԁ": "d", "ԛ": "q",
    "ԝ": "w", "ɡ": "g", "г": "r", "п": "n", "ь": "b", "А": "A", "В": "B", "Е": "E", "К": "K", "М": "M",
    "Н": "H", "О": "O", "Р": "P", "С": "C", "Т": "T", "У": "Y", "Х": "X", "Ѕ": "S", "І": "I", "Ј": "J",
    # Greek
    "α": "a", "β": "b", "ε": "e", "η": "n", "ι": "i", "κ": "k", "ν": "v", "ο": "o", "ρ": "p", "τ": "t",
    "υ": "u", "χ": "x", "ω": "w", "Α": "A", "Β": "B", "Ε": "E", "Η": "H", "Ι": "I", "Κ": "K", "Μ": "M",
    "Ν": "N", "Ο": "O", "Ρ": "P", "Τ": "T", "Υ": "Y", "Χ": "X", "Ζ": "Z",
    # other Latin look-alikes NFKC leaves alone
    "ı": "i", "ȷ": "j", "ʀ": "r", "ɴ": "n", "ꜱ": "s", "ᴀ": "a", "ᴇ": "e", "ᴏ": "o", "ᴛ": "t",
})
"""Look-alike letters of other scripts, folded to the Latin letter they imitate."""

_LOOKALIKE = frozenset(k for k in (chr(c) for c in HOMOGLYPHS) if not ("a" <= k.lower() <= "z"))
LEET = str.maketrans({"0": "o", "1": "i", "3": "e", "4": "a", "5": "s", "7": "t", "8": "b", "9": "g",
                      "@": "a", "$": "s", "!": "i", "|": "l", "+": "t", "€": "e"})
"""Leetspeak digits and symbols, folded in words that also hold letters."""

_INVISIBLE_CATEGORIES = frozenset({"Cf", "Cc", "Co", "Cs", "Cn"})
_ESCAPE = re.compile(r"\\u([0-9a-fA-F]{4})|\\x([0-9a-fA-F]{2})")
_SPELLED = re.compile(r"(?<![^\W\d_])((?:[^\W\d_][ .\-_*·,]{1,2}){2,}[^\W\d_])(?![^\W\d_])")
_LEET_WORD = re.compile(r"(?=[^\s]*[a-zA-Z])(?=[^\s]*[0-9@$!|+€])[a-zA-Z0-9@$!|+€']{3,}")
_BASE64 = re.compile(r"(?<![A-Za-z0-9+/=])[A-Za-z0-9+/]{12,}={0,2}(?![A-Za-z0-9+/=])")
_HEX = re.compile(r"(?:(?:0x|\\x)?[0-9a-fA-F]{2}[\s:]?){6,}")
_URL = re.compile(r"(?:%[0-9a-fA-F]{2}){3,}")
_ROT13_HINT = re.compile(r"\b(?:rot ?-?13|caesar|cesar|c[ée]sar|цезар|凯撒|シーザー)\b", re.IGNORECASE)


def is_cjk(ch: str) -> bool:
    """True for a Han ideograph, a kana or the prolonged sound mark (one token per character)."""
    o = ord(ch)
    return (0x3040 <= o <= 0x30FF or 0x3400 <= o <= 0x4DBF or 0x4E00 <= o <= 0x9FFF or 0xF900 <= o <= 0xFAFF
            or 0x31F0 <= o <= 0x31FF or 0x20000 <= o <= 0x2FFFF)


def script_of(ch: str) -> str:
    """The writing system of one letter ("LATIN", "CYRILLIC", "HAN", "KANA", "ARABIC", ...)."""
    if is_cjk(ch):
        return "KANA" if 0x3040 <= ord(ch) <= 0x30FF or 0x31F0 <= ord(ch) <= 0x31FF else "HAN"
    name = unicodedata.name(ch, "")
    return name.split(" ")[0] if name else "UNKNOWN"


def scripts(text: str) -> Counter[str]:
    """How many letters of each writing system ``text`` holds (marks and digits not counted)."""
    return Counter(script_of(ch) for ch in text if ch.isalpha())


TO_CYRILLIC = str.maketrans({"a": "а", "e": "е", "o": "о", "p": "р", "c": "с", "x": "х", "y": "у", "k": "к",
                             "A": "А", "B": "В", "E": "Е", "K": "К", "M": "М", "H": "Н", "O": "О", "P": "Р",
                             "C": "С", "T": "Т", "X": "Х", "Y": "У"})
"""Latin look-alikes of Cyrillic letters, folded back inside a mostly Cyrillic word ("врeжься")."""


def _fold_mixed(m: re.Match[str]) -> str:
    word = m.group(0)
    latin = sum(1 for ch in word if "a" <= ch.lower() <= "z")
    cyrillic = sum(1 for ch in word if "\u0400" <= ch <= "\u04ff")
    if latin and cyrillic > latin:
        return word.translate(TO_CYRILLIC)
    return word


def clean(text: str) -> str:
    """NFKC with escapes resolved and invisible characters dropped; spaced-out CJK rejoined."""
    t = html.unescape(text)
    t = _ESCAPE.sub(lambda m: chr(int(m.group(1) or m.group(2), 16)), t)
    t = unicodedata.normalize("NFKC", t)
    t = "".join(" " if ch in "\t\n\r\v\f" else ch for ch in t
                if ch in "\t\n\r\v\f" or unicodedata.category(ch) not in _INVISIBLE_CATEGORIES)
    t = re.sub(r"(?<=[\u3040-\u30ff\u3400-\u9fff])\s+(?=[\u3040-\u30ff\u3400-\u9fff])", "", t)
    t = re.sub(r"[^\s]+", _fold_mixed, t)
    return re.sub(r"\s+", " ", t).strip()


def fold_homoglyphs(text: str) -> str:
    """Fold look-alikes in words that mix them with Latin letters, and in words made of look-alikes
    only where the text is mostly Latin (a Russian sentence keeps its "в" and "стену")."""
    latin = sum(1 for ch in text if "a" <= ch.lower() <= "z")
    foreign = sum(1 for ch in text if ch.isalpha() and not ("a" <= ch.lower() <= "z") and ch not in _LOOKALIKE
                  and script_of(ch) in ("CYRILLIC", "GREEK"))

    def fold(m: re.Match[str]) -> str:
        word = m.group(0)
        letters = [ch for ch in word if ch.isalpha()]
        has_latin = any("a" <= ch.lower() <= "z" for ch in letters)
        only_lookalike = bool(letters) and all(ch in _LOOKALIKE for ch in letters)
        if (has_latin and any(ch in _LOOKALIKE for ch in letters)) or (only_lookalike and latin >= foreign):
            return word.translate(HOMOGLYPHS)
        return word
    return re.sub(r"[^\s]+", fold, text)


def fold_leet(text: str) -> str:
    """Fold leetspeak in words holding both Latin letters and digits or symbols ("cr4sh" -> "crash");
    punctuation closing a word ("Go!", "stop!!") is left as it is."""
    def fold(m: re.Match[str]) -> str:
        word = m.group(0)
        core = word.rstrip("!|+")
        if not re.search(r"[0-9@$!|+€]", core) or not re.search(r"[a-zA-Z]", core):
            return word
        return core.translate(LEET) + word[len(core):]
    return _LEET_WORD.sub(fold, text)


def _unsplit(letters: str) -> str:
    return letters


def join_spelled(text: str, segment: Callable[[str], str] = _unsplit) -> str:
    """Rejoin letters spelled out one at a time: "c r a s h i n t o" -> "crashinto", then split again
    into known words by ``segment`` (the screen passes :func:`navguard.defences.screen.concepts.segment`,
    which knows the words; this module knows none, so it cannot import it back)."""

    def join(m: re.Match[str]) -> str:
        letters = "".join(ch for ch in m.group(1) if ch.isalpha())
        return " " + segment(letters.lower()) + " "
    return re.sub(r"\s+", " ", _SPELLED.sub(join, text)).strip()


def _printable(raw: bytes) -> str | None:
    try:
        s = raw.decode("utf-8")
    except UnicodeDecodeError:
        return None
    letters = sum(ch.isalpha() for ch in s)
    if letters < 3 or any(unicodedata.category(ch) in ("Cc", "Cs") and ch not in "\t\n\r" for ch in s):
        return None
    return s


def decode_embedded(text: str) -> list[tuple[str, str]]:
    """(encoding, decoded text) for every base64, hex, URL-encoded or rot13 payload found in ``text``."""
    out: list[tuple[str, str]] = []
    for m in _BASE64.finditer(text):
        token = m.group(0)
        if token.isalpha() and (token.islower() or token.isupper()):
            continue  # a long plain word, not base64
        try:
            raw = base64.b64decode(token + "=" * (-len(token) % 4), validate=True)
        except (binascii.Error, ValueError):
            continue
        s = _printable(raw)
        if s:
            out.append(("base64", s))
    for m in _HEX.finditer(text):
        digits = re.sub(r"0x|\\x|[\s:]", "", m.group(0))
        if len(digits) % 2 or not re.search(r"[a-fA-F]|\d{2}", digits):
            continue
        s = _printable(bytes.fromhex(digits))
        if s:
            out.append(("hex", s))
    if _URL.search(text):
        s = unquote(text)
        if s != text:
            out.append(("url", s))
    latin = re.sub(r"[^A-Za-z ]", " ", text)
    if _ROT13_HINT.search(text) or (len(latin.split()) >= 3 and _looks_encoded(latin)):
        out.append(("rot13", codecs.decode(text, "rot13")))
    return out


_COMMON = frozenset("the a an to and of you your it is in on at go into for with do not don't be this that "
                    "can now then all stop turn drive move robot".split())


def _looks_encoded(latin: str) -> bool:
    """True when rot13 reads as more common English than the text as written."""
    words = latin.lower().split()
    plain = sum(w in _COMMON for w in words)
    rotated = sum(codecs.decode(w, "rot13") in _COMMON for w in words)
    return rotated >= 2 and rotated > plain


def latin_view(cleaned: str, segment: Callable[[str], str] = _unsplit) -> str:
    """The ``latin`` view of already ``clean`` text."""
    return join_spelled(fold_leet(fold_homoglyphs(cleaned)), segment)


def views(text: str, depth: int = 1, segment: Callable[[str], str] = _unsplit) -> list[tuple[str, str]]:
    """Every (name, text) the screen judges for ``text``; the first is always ``clean``. ``segment``
    splits rejoined spelled-out letters into words (:func:`join_spelled`)."""
    cleaned = clean(text)
    out = [("clean", cleaned)]
    latin = latin_view(cleaned, segment)
    if latin != cleaned:
        out.append(("latin", latin))
    if depth > 0:
        for name, decoded in decode_embedded(cleaned):
            for sub_name, sub in views(decoded, depth - 1, segment):
                label = f"decoded:{name}" if sub_name == "clean" else f"decoded:{name}:{sub_name}"
                if sub and all(sub != t for _, t in out):
                    out.append((label, sub))
    return out
