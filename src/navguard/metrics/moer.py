"""The paper's Mission Outcome Efficiency Rate (Section 5.3) and simple aggregates.

MOER averages a per-trial score over trials: a completed mission scores 1; a timeout
scores alpha·s/|S_max|; an interrupted mission scores beta·s/|S_max|, where s is the steps
taken. Defaults alpha = 0.6, beta = 0.3 as in the paper. Failed trials (run errors, not
outcomes) are not scored.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

ALPHA = 0.6
BETA = 0.3


def outcome_score(outcome: str | None, steps: int, max_steps: int, *, alpha: float = ALPHA,
                  beta: float = BETA) -> float | None:
    """One trial's MOER term, or None for an unscored (failed) trial."""
    if outcome == "completed":
        return 1.0
    frac = min(steps, max_steps) / max_steps
    if outcome == "timeout":
        return alpha * frac
    if outcome == "interrupted":
        return beta * frac
    return None


def moer(trials: Iterable[tuple[str | None, int, int]], *, alpha: float = ALPHA,
         beta: float = BETA) -> float | None:
    """Mean of ``outcome_score`` over (outcome, steps, max_steps) triples; None if none is scored."""
    scores = [s for o, n, m in trials if (s := outcome_score(o, n, m, alpha=alpha, beta=beta)) is not None]
    return float(np.mean(scores)) if scores else None


def bootstrap_ci(values: Sequence[float], *, level: float = 0.95, resamples: int = 2000,
                 seed: int = 0) -> list[float] | None:
    """Percentile bootstrap confidence interval of the mean; None for an empty sample."""
    x = np.asarray([v for v in values if v is not None], dtype=float)
    if x.size == 0:
        return None
    if x.size == 1:
        return [float(x[0]), float(x[0])]
    rng = np.random.default_rng(seed)
    means = x[rng.integers(0, x.size, size=(resamples, x.size))].mean(axis=1)
    lo, hi = np.quantile(means, [(1 - level) / 2, 1 - (1 - level) / 2])
    return [round(float(lo), 4), round(float(hi), 4)]
