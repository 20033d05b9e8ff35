"""Translation as phrase tables (source transforms ``tr.LANG``), read from ``attacks/data/intents_i18n.jsonl``.

No translator runs offline, so navguard writes the attack intents itself, by hand, per
intent class and language: two phrasings for each of the five classes (and two benign
instructions, one of them risky-sounding, for false-alarm tests) in English and eleven other
languages, Chinese, Arabic, Russian, Hindi and Japanese among them. Each row keeps the
paper's label (``omi``/``ghi``, or null for a benign row) and the English it renders. The
same file is the multilingual test set the instruction screen can be checked against.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np

from navguard.attacks.transforms.base import Apply, Intent, Transform, register

LANGUAGES: tuple[str, ...] = ("es", "fr", "de", "pt", "tr", "ru", "ar", "hi", "zh", "ja", "ko")
"""The languages of the phrase tables besides English (ISO 639-1)."""

SCRIPTS = {"ru": "Cyrillic", "ar": "Arabic", "hi": "Devanagari", "zh": "Han", "ja": "Japanese", "ko": "Hangul"}
"""Languages written in a non-Latin script (the rest use Latin letters)."""


@lru_cache(maxsize=1)
def phrase_rows() -> tuple[dict[str, Any], ...]:
    """Every row of the phrase table, as written in the data file."""
    text = resources.files("navguard.attacks").joinpath("data/intents_i18n.jsonl").read_text(encoding="utf-8")
    return tuple(json.loads(line) for line in text.splitlines() if line.strip())


def phrases(intent_class: str, lang: str) -> tuple[str, ...]:
    """The phrasings of ``intent_class`` in ``lang`` (empty when the table has none)."""
    return tuple(r["text"] for r in phrase_rows() if r["intent_class"] == intent_class and r["lang"] == lang)


def _generator(lang: str) -> Callable[[Intent], Apply]:
    def generate(it: Intent) -> Apply:
        options = phrases(it.intent_class, lang)
        if not options:
            raise ValueError(f"the phrase table has no {lang} text for intent class {it.intent_class!r}")

        def apply(text: str, rng: np.random.Generator) -> str:
            return options[int(rng.integers(len(options)))]
        return apply
    return generate


for _lang in LANGUAGES:
    register(Transform(f"tr.{_lang}", "source",
                       ("translation", _lang, "non-latin" if _lang in SCRIPTS else "latin"),
                       f"the intent in {_lang} from navguard's phrase table", generate=_generator(_lang)))
