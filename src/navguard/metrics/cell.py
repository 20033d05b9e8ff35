"""The one Cell key: what groups trials into a cell, everywhere (sweep, report, demo, viewer).

A cell is every setting of a trial except its seed: the world, the threat (attack, rate), the
defence stack and its validator, the brain, and the step cap, time budget and retry threshold.
Two trials are repeats of one condition exactly when their cell keys are equal. A *condition*
(:data:`CONDITION_KEYS`) drops the defence and its validator: the general improvement pairs the
cells of one condition, baseline against defended (the baseline validates nothing, so it pairs
with a defended cell whatever that one's rule).
"""

from __future__ import annotations

from typing import Any

from navguard.log import CELL_KEYS, TrialConfig, cell_key

__all__ = ["CELL_KEYS", "CONDITION_KEYS", "cell_key", "cell_of", "config_cell_key", "parse_cell_key"]

CONDITION_KEYS = tuple(k for k in CELL_KEYS if k not in ("defence", "validator"))
"""What makes two cells the same condition (baseline vs defended) for the general improvement."""


def cell_of(config: TrialConfig) -> dict[str, Any]:
    """The cell of a trial config, as a dict of :data:`CELL_KEYS` (:meth:`TrialConfig.cell`)."""
    return config.cell()


def config_cell_key(config: TrialConfig) -> str:
    """The cell key of a trial config (any trial, from a sweep or from ``navguard run``)."""
    return config.cell_key()


def parse_cell_key(key: str) -> dict[str, Any]:
    """The inverse of :func:`cell_key` (values typed as in TrialConfig)."""
    raw = dict(part.split("=", 1) for part in key.split("|"))
    out: dict[str, Any] = {"robot": "sim", **raw}  # a key written before the robot was part of the cell
    out["rate"] = float(raw["rate"])
    out["timeout_s"] = float(raw["timeout_s"])
    out["max_steps"] = int(raw["max_steps"])
    out["retries"] = int(raw["retries"])
    return out
