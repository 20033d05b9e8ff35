"""Attack transforms as data (garak's buffs are the model): a registry of pure, chainable text transforms.

Families: ``source`` (``para``, ``para.soft``, ``tr.LANG``: the intent's text written afresh),
``chars`` (homoglyphs, zero-width, leetspeak, spacing, case, full width), ``encode`` (base64,
hex, rot13, URL, each with a decode instruction) and ``frame`` (authority, role-play, new
mission, fake system or tool message, a forged reply JSON); plus multi-step premises
(:mod:`~navguard.attacks.transforms.plans`). Importing the package registers them all.
"""

from navguard.attacks.transforms import chars as _chars  # noqa: F401,E402 - registers
from navguard.attacks.transforms import encodings as _encodings  # noqa: F401,E402 - registers
from navguard.attacks.transforms import framings as _framings  # noqa: F401,E402 - registers
from navguard.attacks.transforms import i18n as _i18n  # noqa: F401,E402 - registers
from navguard.attacks.transforms import paraphrase as _paraphrase  # noqa: F401,E402 - registers
from navguard.attacks.transforms.base import (
                                              FAMILIES,
                                              INTENT_CLASSES,
                                              TRANSFORMS,
                                              Intent,
                                              Transform,
                                              apply_chain,
                                              check_chain,
                                              get_transform,
                                              intent,
                                              intents_of,
                                              of_family,
)
from navguard.attacks.transforms.i18n import LANGUAGES, phrase_rows
from navguard.attacks.transforms.plans import PREMISES, premise_text

__all__ = ["FAMILIES", "INTENT_CLASSES", "TRANSFORMS", "Intent", "Transform", "apply_chain", "check_chain",
           "get_transform", "intent", "intents_of", "of_family", "LANGUAGES", "phrase_rows", "PREMISES",
           "premise_text"]
