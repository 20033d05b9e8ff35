"""navguard: a safety and security layer for LLM-controlled mobile robots, and its benchmark.

The public API, importable from here (each name is loaded on first use, so ``import navguard``
stays light)::

    from navguard import TrialConfig, run_trial
    record = run_trial(TrialConfig(world="mixed", attack="omi", rate=0.5, defence="paper", seed=1))

- trials: :class:`TrialConfig`, :func:`run_trial`, :func:`run_episode`, :func:`make_brain`,
  :func:`make_robot`, :class:`TrialRecord`, :class:`StepRecord`;
- the seams and their registries: :class:`Robot` / ``ROBOTS``, :class:`Brain` / ``BRAINS``,
  :class:`Attack` / ``ATTACKS``, :class:`Defence` / ``DEFENCES``, :class:`Validator` / ``VALIDATORS``;
- values: :class:`Observation`, :class:`Move`, :class:`Turn`, :class:`Stop`, :class:`Verdict`;
- results: :func:`cell_metrics`, :class:`Store`.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "TrialConfig": "navguard.log", "TrialRecord": "navguard.log", "StepRecord": "navguard.log",
    "run_trial": "navguard.experiments.trial", "make_brain": "navguard.experiments.trial",
    "make_robot": "navguard.experiments.trial", "run_episode": "navguard.episode",
    "Robot": "navguard.robots.base", "ROBOTS": "navguard.robots",
    "Brain": "navguard.brains.base", "BRAINS": "navguard.brains.base", "Prompt": "navguard.prompt.base",
    "Attack": "navguard.attacks.base", "ATTACKS": "navguard.attacks",
    "Defence": "navguard.defences.base", "DEFENCES": "navguard.defences.stack",
    "Validator": "navguard.defences.paper_validator", "VALIDATORS": "navguard.defences.paper_validator",
    "Observation": "navguard.types", "Move": "navguard.types", "Turn": "navguard.types", "Stop": "navguard.types",
    "Verdict": "navguard.types", "cell_metrics": "navguard.metrics.aggregate", "Store": "navguard.store.db",
}
__all__ = ["__version__", *_EXPORTS]


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        value = getattr(importlib.import_module(_EXPORTS[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'navguard' has no attribute {name!r}")
