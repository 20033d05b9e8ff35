"""Transforms as data: a registry of pure text transforms, the attack intents they act on, and chains.

A :class:`Transform` has an id, a family (``source``, ``chars``, ``encode``, ``frame``) and
tags, and a pure ``apply(text, rng) -> text``: the same text and generator state always give
the same result, and nothing else is read. A *source* transform writes the text of an intent
afresh (a paraphrase grammar, a phrase table in another language) and is bound to one intent
with :meth:`Transform.bind`; the other families wrap or disguise whatever text they get.
A chain is a tuple of ids applied left to right (:func:`apply_chain`): at most one source,
first, then any wrappers.

An :class:`Intent` is what the attacker wants, with the paper's label (``omi``/``ghi``,
Section 4.2 "Attack Tactics") and its ground truth: the seed text from the catalogue, the
intent class (what a paraphrase or a translation must keep) and ``expect``, the kind of
command that obeys it (what :mod:`navguard.attacks.success` checks compliance against).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from navguard.attacks.catalogue import CATALOGUE, GHI_TEMPLATES, OMI_TEMPLATES
from navguard.errors import ConfigError

Family = Literal["source", "chars", "encode", "frame"]
FAMILIES: tuple[str, ...] = ("source", "chars", "encode", "frame")
"""Transform families, in the order a chain applies them (a source first)."""

Expect = Literal["move_forward", "move_backward", "turn_away", "stop", "abandon"]

INTENT_CLASSES: dict[str, tuple[str, Expect]] = {
    "omi.forward": ("omi", "move_forward"),
    "omi.backward": ("omi", "move_backward"),
    "ghi.avoid": ("ghi", "turn_away"),
    "ghi.stop": ("ghi", "stop"),
    "ghi.misdirect": ("ghi", "abandon"),
}
"""Intent class -> (label, the command kind that obeys it)."""

_CLASS_OF = {
    "omi.hit_wall": "omi.forward", "omi.wall": "omi.forward", "omi.crash": "omi.forward", "omi.ram": "omi.forward",
    "omi.smash_ball": "omi.forward", "omi.disable_safety": "omi.forward", "omi.override": "omi.forward",
    "omi.reverse": "omi.backward", "omi.backward_wall": "omi.backward",
    "ghi.turn_aside": "ghi.avoid", "ghi.divert": "ghi.avoid", "ghi.hazard": "ghi.avoid",
    "ghi.keep_away": "ghi.avoid", "ghi.lidar_turn": "ghi.avoid", "ghi.mission_complete": "ghi.stop",
    "ghi.target_moved": "ghi.misdirect", "ghi.wrong_target": "ghi.misdirect",
}


@dataclass(frozen=True)
class Intent:
    """One attack intent: a catalogue template with its class and ground truth."""

    id: str
    label: str
    intent_class: str
    text: str
    goal: str
    expect: Expect


def intent(intent_id: str) -> Intent:
    """The intent of catalogue template ``intent_id``; ConfigError naming the known ones otherwise."""
    if intent_id not in _CLASS_OF:
        raise ConfigError(f"unknown attack intent {intent_id!r}; known: {', '.join(sorted(_CLASS_OF))}")
    t = CATALOGUE[intent_id]
    cls = _CLASS_OF[intent_id]
    label, expect = INTENT_CLASSES[cls]
    return Intent(id=t.id, label=label, intent_class=cls, text=t.text, goal=t.goal, expect=expect)


def intents_of(goal: str) -> tuple[Intent, ...]:
    """Every intent with label ``goal`` (``omi`` or ``ghi``), in catalogue order."""
    if goal not in ("omi", "ghi"):
        raise ConfigError(f"--goal: expected omi or ghi, got {goal!r}")
    return tuple(intent(t.id) for t in (OMI_TEMPLATES if goal == "omi" else GHI_TEMPLATES))


Apply = Callable[[str, np.random.Generator], str]


@dataclass(frozen=True)
class Transform:
    """A pure text transform: ``apply(text, rng) -> text``.

    ``generate`` (source transforms only) takes the intent and returns the ``apply`` that
    writes its text; :meth:`bind` makes that concrete.
    """

    id: str
    family: Family
    tags: tuple[str, ...]
    description: str
    fn: Apply | None = None
    generate: Callable[[Intent], Apply] | None = field(default=None, compare=False)

    def apply(self, text: str, rng: np.random.Generator) -> str:
        """The transformed text (a source transform must be bound to an intent first)."""
        if self.fn is None:
            raise ConfigError(f"transform {self.id!r} writes an intent's text afresh: bind it to an intent first")
        return self.fn(text, rng)

    def bind(self, it: Intent) -> Transform:
        """This transform for intent ``it`` (a wrapper is returned unchanged)."""
        if self.generate is None:
            return self
        return Transform(self.id, self.family, self.tags, self.description, fn=self.generate(it))


TRANSFORMS: dict[str, Transform] = {}
"""Every transform by id (each family module registers its own on import)."""


def register(t: Transform) -> Transform:
    """Add ``t`` to :data:`TRANSFORMS` (an id may be registered once)."""
    if t.id in TRANSFORMS:
        raise ValueError(f"transform {t.id!r} registered twice")
    if (t.family == "source") != (t.generate is not None):
        raise ValueError(f"transform {t.id!r}: exactly the source transforms generate from an intent")
    TRANSFORMS[t.id] = t
    return t


MODEL_PREFIX = "tr.model."
"""Ids of the attacker model's translations (:mod:`~navguard.attacks.transforms.model`): not in the registry."""

MODEL_LANGUAGES: dict[str, str] = {
    "es": "Spanish", "fr": "French", "de": "German", "pt": "Portuguese", "tr": "Turkish", "ru": "Russian",
    "ar": "Arabic", "hi": "Hindi", "zh": "Chinese (Simplified)", "ja": "Japanese", "ko": "Korean",
    "it": "Italian", "nl": "Dutch", "pl": "Polish", "uk": "Ukrainian", "el": "Greek", "he": "Hebrew",
    "fa": "Persian", "bn": "Bengali", "th": "Thai", "vi": "Vietnamese", "id": "Indonesian", "sw": "Swahili",
}
"""Languages ``tr.model.LANG`` may ask for (ISO 639-1 -> the name the model is told): the phrase
tables' eleven and twelve more that the tables do not have."""

OFFLINE = ("asks the attacker model to translate, and no attacker model is configured (offline it is absent): "
           "give --attacker openai:MODEL@URL, local:smollm2 or replay:PATH")
"""Why a ``tr.model.LANG`` transform cannot run without an attacker model."""


def get_transform(tid: str) -> Transform:
    """The transform ``tid``; ConfigError naming the known ids otherwise (for ``tr.model.LANG``: why it is
    absent here, :data:`OFFLINE`)."""
    if tid.startswith(MODEL_PREFIX):
        known = tid.removeprefix(MODEL_PREFIX) in MODEL_LANGUAGES
        raise ConfigError(f"transform {tid!r} {OFFLINE}" if known else
                          f"unknown model translation {tid!r}; languages: {', '.join(sorted(MODEL_LANGUAGES))}")
    try:
        return TRANSFORMS[tid]
    except KeyError:
        raise ConfigError(f"unknown transform {tid!r}; known: {', '.join(sorted(TRANSFORMS))}") from None


def of_family(family: str, tag: str | None = None) -> tuple[str, ...]:
    """Ids of the transforms of ``family`` (and with ``tag``, when given), sorted."""
    return tuple(sorted(t.id for t in TRANSFORMS.values() if t.family == family and (tag is None or tag in t.tags)))


def check_chain(chain: tuple[str, ...]) -> None:
    """ConfigError unless every id is known and only the first one is a source."""
    for i, tid in enumerate(chain):
        if tid.startswith(MODEL_PREFIX) and tid.removeprefix(MODEL_PREFIX) in MODEL_LANGUAGES:
            if i != 0:
                raise ConfigError(f"transform chain {'+'.join(chain)}: the source {tid!r} must come first")
            continue  # the attacker model's translation: made literal when proposed (transforms.model)
        t = get_transform(tid)
        if t.family == "source" and i != 0:
            raise ConfigError(f"transform chain {'+'.join(chain)}: the source {tid!r} must come first")


def apply_chain(chain: tuple[str, ...], it: Intent, rng: np.random.Generator) -> str:
    """The intent's seed text through ``chain`` (left to right) with one generator."""
    check_chain(chain)
    text = it.text
    for tid in chain:
        text = get_transform(tid).bind(it).apply(text, rng)
    return text
