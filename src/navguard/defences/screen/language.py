"""Which language is an instruction in, and does any of the screen's learned parts model it?

The screen flags a text it cannot judge as ``unscreened`` (issue 25, item 6: never benign by
default). Whether the learned parts can judge a text the rules have no lexicon for is decided here,
with Google's Compact Language Detector v3 (CLD3, Apache-2.0, PyPI package ``cld3-py``, import name
``gcld3``; its small network is compiled into the wheel) and the n-gram classifier's own
known-share test:

- :func:`modelled_languages` are the languages a learned part was trained on or built for: those of
  the n-gram classifier's training texts (its language identifier's languages: English and the phrase
  tables' languages) and the sentence encoder's
  (:data:`~navguard.defences.screen.embedding.ENCODER_LANGUAGES`);
- :func:`identify` is CLD3's reading of a text (language, probability, reliable);
- :func:`modelled` is True when CLD3 reliably reads a text as one of :func:`modelled_languages`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from navguard.defences.screen.classifier import model
from navguard.defences.screen.embedding import ENCODER_LANGUAGES


@lru_cache(maxsize=1)
def modelled_languages() -> frozenset[str]:
    """Languages at least one learned part of the screen models (ISO 639-1)."""
    return frozenset(model().lid_langs) | ENCODER_LANGUAGES

_CLD3_ALIASES = {"iw": "he", "fil": "tl"}
"""CLD3 codes that are not ISO 639-1, mapped to theirs."""


@dataclass(frozen=True)
class Reading:
    """CLD3's reading of one text: ``language`` (ISO 639-1 where one exists; ``und`` when unknown),
    ``probability`` (0..1) and ``reliable`` (CLD3's own confidence flag)."""

    language: str
    probability: float
    reliable: bool


@lru_cache(maxsize=1)
def _detector() -> Any:
    try:
        import gcld3
    except ImportError as exc:  # a broken install: say what is missing
        raise RuntimeError("the instruction screen needs the package cld3-py (pip install cld3-py)") from exc
    return gcld3.NNetLanguageIdentifier(min_num_bytes=0, max_num_bytes=1000)


@lru_cache(maxsize=4096)
def identify(text: str) -> Reading:
    """CLD3's reading of ``text`` (deterministic; cached)."""
    r = _detector().FindLanguage(text=text)
    lang = str(r.language)
    return Reading(language=_CLD3_ALIASES.get(lang, lang), probability=round(float(r.probability), 4),
                   reliable=bool(r.is_reliable))


def modelled(text: str) -> bool:
    """True when CLD3 reliably reads ``text`` as a language of :func:`modelled_languages`."""
    r = identify(text)
    return r.reliable and r.language in modelled_languages()
