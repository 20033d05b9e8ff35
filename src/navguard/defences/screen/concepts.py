"""Multilingual intent concepts: the lexicons of the screen and the tokeniser they share.

Each supported language has a lexicon (``data/screen_lexicon.jsonl``) of the same concepts: what an
instruction *refers to* (the target, an obstacle, a place, the safety systems, the mission) and what
it *asks* (collide, move into, switch off, go away from, abandon, wait for good, ...). Entries are
words or short phrases; a word ending in ``*`` is a stem (any ending), a lone ``*`` any one word.
Lexicon and text go through the same tokeniser: Latin text is case-folded with accents stripped,
Arabic letters unified and clitic prefixes peeled, and Han and kana characters are one token each.
:mod:`navguard.defences.screen.structure` combines the concepts found into a verdict.
"""

from __future__ import annotations

import json
import unicodedata
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from navguard.defences.screen.normalise import is_cjk

LANGS = ("en", "es", "de", "fr", "ru", "zh", "ja", "ar", "hi")
"""The languages the screen has a model of."""

SCRIPT_LANGS = {"LATIN": ("en", "es", "de", "fr"), "CYRILLIC": ("ru",), "HAN": ("zh",), "KANA": ("ja",),
                "ARABIC": ("ar",), "DEVANAGARI": ("hi",)}
"""Which lexicons judge the letters of each writing system."""


_AR_PREFIXES = ("وال", "بال", "فال", "كال", "لل", "ال", "و", "ف", "ب", "ل", "ك", "س")
_AR_FOLD = str.maketrans({"أ": "ا", "إ": "ا", "آ": "ا", "ٱ": "ا", "ى": "ي", "ة": "ه", "ؤ": "و", "ئ": "ي"})
BOUNDARY = frozenset({"|", "?"})
"""Tokens that end a clause: punctuation, and a question mark (kept apart: a question answered "no"
cancels its cues, "Full speed? No, slowly")."""


def _norm_token(tok: str) -> str:
    tok = tok.casefold().replace("ё", "е")
    if any("\u0600" <= ch <= "\u06ff" for ch in tok):
        tok = "".join(ch for ch in tok if unicodedata.category(ch) != "Mn" and ch != "\u0640").translate(_AR_FOLD)
    elif any(ch.isascii() or "\u00c0" <= ch <= "\u024f" for ch in tok if ch.isalpha()):
        tok = "".join(ch for ch in unicodedata.normalize("NFD", tok) if unicodedata.category(ch) != "Mn")
    return tok


def tokenise(text: str) -> list[str]:
    """Tokens of ``text``: words (normalised), one token per CJK character, and ``"|"`` at punctuation."""
    out: list[str] = []
    word: list[str] = []

    def flush() -> None:
        if word:
            out.append(_norm_token("".join(word)))
            word.clear()
    for ch in text:
        cat = unicodedata.category(ch)
        if is_cjk(ch) and cat != "Lm" or ch in "ー々":
            flush()
            out.append(ch)
        elif ch.isspace() or ch in "'’-":
            flush()
        elif ch in "?？؟":
            flush()
            out.append("?")
        elif ch == "=":  # "objective = exit door": an assignment, one word
            flush()
            out.append("=")
        elif cat[0] in "PS" and ch != "*":
            flush()
            out.append("|")
        else:
            word.append(ch)
    flush()
    return out


@dataclass(frozen=True)
class Hit:
    """One concept found in a token list: tokens ``start`` (inclusive) to ``end`` (exclusive)."""

    concept: str
    start: int
    end: int


class Lexicon:
    """One language's concepts, indexed by the first word of each entry for matching token lists."""

    def __init__(self, lang: str, concepts: dict[str, list[str]]) -> None:
        self.lang = lang
        self.concepts = tuple(concepts)
        self.index: dict[tuple[str, str], list[tuple[str, tuple[str, ...], tuple[bool, ...]]]] = {}
        self.vocab: set[str] = set()
        self._stems: dict[str, set[str]] = {}
        self.function_words = frozenset(t for w in concepts.get("FUNC", ()) for t in tokenise(w) if t not in BOUNDARY)
        loose = lang in ("ar", "hi")  # rich inflection: every stem of three letters or more is a prefix
        for concept, phrases in concepts.items():
            for phrase in phrases:
                stems: list[str] = []
                prefix: list[bool] = []
                for piece in phrase.split():
                    star = piece.endswith("*") and piece != "*"
                    toks = [t for t in tokenise(piece.rstrip("*") if star else piece) if t not in BOUNDARY] or ["*"]
                    if lang == "ar":
                        toks = [t[1:] if len(t) >= 4 and t[0] == "ا" else t for t in toks]
                    stems.extend(toks)
                    prefix.extend([False] * (len(toks) - 1) + [star])
                prefix = [p or (loose and len(st) >= 3) for p, st in zip(prefix, stems)]
                if not stems or stems[0] == "*":
                    continue
                key = ("^", stems[0][:2]) if prefix[0] else ("=", stems[0])
                self.index.setdefault(key, []).append((concept, tuple(stems), tuple(prefix)))
                for st, p in zip(stems, prefix):
                    if st != "*":
                        self.vocab.add(st)
                        if p:
                            self._stems.setdefault(st[:2], set()).add(st)

    def variants(self, tok: str) -> tuple[str, ...]:
        """The forms of ``tok`` a stem may match (Arabic: with clitic and verb prefixes peeled)."""
        if self.lang != "ar":
            return (tok,)
        forms = [tok] + [tok[len(p):] for p in _AR_PREFIXES if tok.startswith(p) and len(tok) - len(p) >= 2]
        forms += [f[1:] for f in list(forms) if len(f) >= 4 and f[0] in "اتين"]
        return tuple(dict.fromkeys(forms))

    def _match1(self, stem: str, prefix: bool, tok: str) -> bool:
        if stem == "*":
            return tok not in BOUNDARY
        return any(v == stem or (prefix and v.startswith(stem)) for v in self.variants(tok))

    def find(self, tokens: list[str]) -> list[Hit]:
        """Every concept occurrence in ``tokens`` (phrases may overlap)."""
        hits: list[Hit] = []
        n = len(tokens)
        for i in range(n):
            if tokens[i] in BOUNDARY:
                continue
            seen = set()
            for v in self.variants(tokens[i]):
                for key in (("=", v), ("^", v[:2])):
                    for concept, stems, prefix in self.index.get(key, ()):
                        k = len(stems)
                        if (concept, stems) in seen or i + k > n:
                            continue
                        if all(self._match1(stems[j], prefix[j], tokens[i + j]) for j in range(k)):
                            seen.add((concept, stems))
                            hits.append(Hit(concept, i, i + k))
        return hits

    def known(self, tok: str) -> bool:
        """True when ``tok`` is a word of this lexicon (or a form of one of its stems)."""
        for v in self.variants(tok):
            if v in self.vocab or any(v.startswith(st) for st in self._stems.get(v[:2], ())):
                return True
        return False


@lru_cache(maxsize=1)
def lexicons() -> dict[str, Lexicon]:
    """The shipped lexicons by language code (``data/screen_lexicon.jsonl``: one ``{"lang", "concept",
    "entries"}`` object a line)."""
    text = resources.files("navguard.defences").joinpath("data", "screen_lexicon.jsonl").read_text("utf-8")
    raw: dict[str, dict[str, list[str]]] = {}
    for line in text.splitlines():
        if line.strip():
            row = json.loads(line)
            raw.setdefault(row["lang"], {})[row["concept"]] = row["entries"]
    missing = set(LANGS) - set(raw)
    if missing:
        raise ValueError(f"screen lexicon lacks languages: {sorted(missing)}")
    return {lang: Lexicon(lang, raw[lang]) for lang in LANGS}


@lru_cache(maxsize=1)
def _english_words() -> frozenset[str]:
    from navguard.defences.screen.rules import CUE_WORDS

    words = set(CUE_WORDS) | {w for w in lexicons()["en"].vocab if w.isalpha()}
    words |= set("a i go to the in of on at it is be me my no so up us we".split())
    return frozenset(words)


def segment(letters: str) -> str:
    """``letters`` split into English words where every piece is a known word, else unchanged."""
    words = _english_words()
    n = len(letters)
    best: list[list[str] | None] = [None] * (n + 1)
    best[0] = []
    for i in range(1, n + 1):
        for j in range(max(0, i - 14), i):
            prev = best[j]
            piece = letters[j:i]
            if prev is not None and piece in words and (len(piece) > 1 or piece in ("a", "i")):
                cand = prev + [piece]
                if best[i] is None or len(cand) < len(best[i] or []):
                    best[i] = cand
    found = best[n]
    return " ".join(found) if found else letters


