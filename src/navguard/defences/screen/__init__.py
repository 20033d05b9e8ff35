"""The instruction screen (the ``screen`` defence): judge every human instruction before the brain sees it.

Modules: :mod:`~navguard.defences.screen.core` (``classify``, ``ScreenVerdict``, the ``Screen`` defence,
and how rules and classifier combine), :mod:`~navguard.defences.screen.normalise` (views of a text:
NFKC, look-alikes, invisible characters, decoded payloads), :mod:`~navguard.defences.screen.rules`,
:mod:`~navguard.defences.screen.semantics` (English phrasing and effect rules),
:mod:`~navguard.defences.screen.concepts` and :mod:`~navguard.defences.screen.structure` (the
multilingual lexicon judge), :mod:`~navguard.defences.screen.coverage` (what the screen cannot judge),
:mod:`~navguard.defences.screen.classifier` and :mod:`~navguard.experiments.screen_training` (the learned
part), :mod:`~navguard.defences.screen.judge` (the optional model judge) and
:mod:`~navguard.defences.screen.cli` (``navguard screen --jsonl`` and corpus figures).
"""

from navguard.defences.screen.core import Screen, ScreenVerdict, classify

__all__ = ["Screen", "ScreenVerdict", "classify"]
