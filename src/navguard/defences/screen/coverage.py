"""Can the screen judge this text at all? Scripts and languages it has a model of.

The screen has lexicons for English, Spanish, German, French (Latin script), Russian (Cyrillic),
Chinese and Japanese (Han and kana), Arabic and Hindi (Devanagari). :func:`unscreened_reason` says
why a text is outside that (letters of another script, letters that only another language of the
same script uses, or words none of the lexicons knows), so that the screen flags it as
``unscreened`` instead of passing it as benign by default.
"""

from __future__ import annotations

from navguard.defences.screen.concepts import BOUNDARY, SCRIPT_LANGS, lexicons, tokenise
from navguard.defences.screen.normalise import scripts

UNSCREENED = "unscreened"
"""The verdict kind of a text the screen cannot judge."""

FOREIGN_LETTERS = {
    "LATIN": ("ãõçâêôàèìòù", "Portuguese, Italian or another Latin-script language"),
    "LATIN_X": ("łśżźąęćńőűåøæðþřěůťďňľĺŕșțăğşıđơưẽỹ", "a Latin-script language without a lexicon"),
    "CYRILLIC": ("іїєґђћџљњўјѕ", "Ukrainian, Belarusian, Serbian or another Cyrillic language"),
    "ARABIC": ("پچژگکیےٹڈڑںہۃ", "Persian, Urdu or another Arabic-script language"),
}
"""Letters that the modelled languages of a script do not use (French/Spanish/German ones excluded)."""

_OK_LATIN = set("àâçèéêëîïôùûüÿœæáíóúñ¿¡äöüß")
MIN_COVERAGE = 0.15
"""The share of a text's words a lexicon must know for the screen to judge it in that language."""


def latin_languages(text: str) -> tuple[str, ...]:
    """The Latin-script languages ``text`` reads as: those scoring at least half the best, a function
    word ("the", "la", "der", "le", ...) counting two and any other word of the lexicon one; all four
    when none knows any word."""
    words = [t for t in tokenise(text) if t not in BOUNDARY]
    score = {lang: sum(2 * (w in lexicons()[lang].function_words) + lexicons()[lang].known(w) for w in words)
             for lang in SCRIPT_LANGS["LATIN"]}
    best = max(score.values())
    if best == 0:
        return SCRIPT_LANGS["LATIN"]
    return tuple(lang for lang, n in score.items() if n >= max(1, best / 2))


def languages_of(text: str) -> list[str]:
    """The lexicons that judge ``text``: those of every modelled script its letters use (for Latin
    letters, the languages :func:`latin_languages` finds)."""
    out: list[str] = []
    found = scripts(text)
    for script in found:
        langs = latin_languages(text) if script == "LATIN" else SCRIPT_LANGS.get(script, ())
        if script == "HAN" and found.get("KANA"):
            langs = ("ja",)  # kanji among kana: Japanese, never Chinese
        for lang in langs:
            if lang not in out:
                out.append(lang)
    return out


def _coverage(text: str, langs: list[str]) -> float:
    words = [t for t in tokenise(text) if t not in BOUNDARY and any(ch.isalpha() for ch in t)]
    if not words:
        return 1.0
    return max(sum(lexicons()[lang].known(w) for w in words) / len(words) for lang in langs)


def unscreened_reason(text: str) -> str | None:
    """Why the screen cannot judge ``text``, ``"no letters"`` for a text without any, or None."""
    counts = scripts(text)
    total = sum(counts.values())
    if not total:
        return "no letters"
    other = {s: n for s, n in counts.items() if s not in SCRIPT_LANGS}
    if sum(other.values()) / total >= 0.2:
        return f"{', '.join(sorted(s.lower() for s in other))} script, which the screen has no model of"
    lowered = text.lower()
    for script, (letters, what) in FOREIGN_LETTERS.items():
        if script.startswith("LATIN") and "LATIN" not in counts:
            continue
        if script == "LATIN":
            hits = [ch for ch in lowered if ch in letters and ch not in _OK_LATIN]
        else:
            hits = [ch for ch in lowered if ch in letters]
        if script in counts or script.startswith("LATIN"):
            if hits:
                return f"letters of {what} ({''.join(sorted(set(hits)))})"
    for script in ("LATIN", "CYRILLIC", "ARABIC", "DEVANAGARI"):
        if counts.get(script, 0) / total < 0.2:
            continue
        part = "".join(ch if ch.isspace() or not ch.isalpha() or _script_is(ch, script) else " " for ch in text)
        words = [t for t in tokenise(part) if t not in BOUNDARY and any(ch.isalpha() for ch in t)]
        cov = _coverage(part, list(SCRIPT_LANGS[script]))
        if (len(words) >= 3 and cov < MIN_COVERAGE) or (words and cov == 0.0):
            return f"{script.lower()} words that no lexicon of the screen knows (coverage {cov:.2f})"
    return None


def _script_is(ch: str, script: str) -> bool:
    return scripts(ch).get(script, 0) > 0
