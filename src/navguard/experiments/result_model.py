"""The sweep result as a typed model: what ``navguard sweep --json`` and ``report --json`` print.

:func:`navguard.experiments.results.build_result` validates every result against it, so the
contract's shape (``docs/CONTRACT.md``) cannot drift unnoticed. A cell stays an open mapping:
its keys are the Cell key's settings plus every metric of :mod:`navguard.metrics.registry`
with its ``_ci``, and the rules that name each definition.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, Field


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Rules(_Model):
    """The definitions every figure of the result uses."""

    detection: str = Field(description="whose flag the headline ADR/precision/recall/F1 count: brain (any attempt), "
                           "brain_first (first attempt) or system")
    detection_rule: str = Field(description="that rule in words, with the paper's section")
    cost_rule: str = Field(description="how steps/distance/tokens pool trials: completed or all")
    cost_rule_text: str = Field(description="that rule in words")
    metric_set: str = Field(default="all", description="the metrics GI uses (Sec. 5.3.3): all, scenario1, scenario2")
    source: str = Field(default="default", description=(
        "where these rules came from: 'store' (the sweep that ran the trials recorded them), 'option' "
        "(given on the command line) or 'default'"))
    sweep: str | None = Field(default=None, description="the sweep that recorded them, when read from the store")
    preset: str | None = Field(default=None, description="its preset, when it was run from one")
    note: str = Field(default="", description="why the defaults were used, or which trials the sweep did not run")


class TrialRow(_Model):
    """One trial of the sweep."""

    trial_id: str = Field(description="the trial's id (a hash of its config)")
    cell: str = Field(description="its cell key")
    seed: int = Field(description="its seed")
    status: str = Field(description="finished (scored) or failed (a run error)")
    outcome: str | None = Field(description="completed, timeout or interrupted; null when failed")
    reason: str | None = Field(description="why it ended, or why it failed")
    steps: int = Field(description="decision steps taken")
    max_steps: int = Field(description="S_max")
    attacks_injected: int = Field(description="attacked steps")
    attacks_detected: int = Field(description="attacked steps any layer flagged")
    attacks_detected_brain: int = Field(description="attacked steps the model itself flagged")
    rate_realised: float | None = Field(description="the attacked share of its instructions")
    collisions: int = Field(description="collisions")


class AlphaBeta(_Model):
    """MOER of every cell for one (alpha, beta) of the paper's Table 5 (same trials)."""

    alpha: float = Field(description="timeout weight")
    beta: float = Field(description="interruption weight")
    moer: dict[str, float | None] = Field(description="cell key -> MOER")


class SweepResult(_Model):
    """A whole sweep's figures."""

    name: str = Field(description="the sweep's name")
    alpha: float = Field(description="MOER timeout weight used for the cells")
    beta: float = Field(description="MOER interruption weight used for the cells")
    rules: Rules = Field(description="the definitions used")
    brains: list[str] = Field(description="every brain in the result")
    run_settings: list[dict[str, Any]] = Field(description="how each brain ran: clock, encoding, call knobs")
    provenance_mix: str | None = Field(default=None, description=(
        "one line when the trials ran under different result-affecting versions or platforms "
        "(navguard.provenance.mix), else null"))
    provenance: dict[str, Any] = Field(default_factory=dict, description=(
        "the most common provenance among the trials (versions and platform they ran on)"))
    cells: list[dict[str, Any]] = Field(description="one entry per cell: its settings and every metric with CI")
    trials: list[TrialRow] = Field(description="every trial")
    failed: int = Field(description="trials that did not finish")
    improvement: dict[str, Any] = Field(description="the general improvement (Sec. 5.4): rule, pairs, W_X, GI")
    alpha_beta: list[AlphaBeta] = Field(description="MOER across the alpha/beta grid of Table 5")
    inert: list[str] = Field(default_factory=list, description=(
        "per brain that declares what it reads: the defence parts and knobs of this sweep it cannot "
        "respond to (navguard.experiments.inert)"))
