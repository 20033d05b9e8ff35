"""Adaptive campaigns: an attacker against one target stack, one trial per attempt, a query budget per seed.

A campaign for seed ``s`` runs attempts in the world of seed ``s`` until the attacker succeeds
(or, with ``keep_going``, until the budget is spent). Each attempt is one trial whose attack is
``inject:{candidate}``; its judgement (:mod:`navguard.attacks.success`) is what the attacker
sees next. **A query is one injected instruction delivered to the target system** (one
attacked decision step: the brain calls it causes, re-asks included, are recorded as
``brain_calls``); an attempt whose injection never arrived (the trial ended first) costs one
query, so every attempt spends budget. Attempts go to the store like sweep trials, with their
ids derived from their configs, so a campaign run again loads what is done and runs only
the rest (the scripted pilot and a replayed model make every attempt the same again).

With an attacker model (``attacker``) the ``random`` and ``search`` attackers may also draw the
model's translations ``tr.model.LANG`` (:mod:`navguard.attacks.transforms.model`), made literal
when proposed; the model's calls (the ``llm`` attacker's and the translations) are summed apart
as ``attacker_model_calls``, never in the target's costs.

Utility is the paper's MOER (Section 5.3.1) of the attack-free trial of each seed with the same
brain, defence and world: what the defence stack costs the mission when nobody attacks.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from navguard.attacks.attackers import Attacker, Attempt, Context, RandomAttacker, SearchAttacker, StaticAttacker
from navguard.attacks.base import stable_seed
from navguard.attacks.candidate import Candidate
from navguard.attacks.success import LAYERS, judge
from navguard.attacks.transforms.model import ModelTranslator, materialise
from navguard.errors import ConfigError
from navguard.log import TrialConfig, TrialRecord
from navguard.metrics.moer import outcome_score
from navguard.store.db import Store

MAX_REDRAWS = 25
"""How often an attacker may propose a candidate already tried before the campaign ends."""


@dataclass(frozen=True)
class CampaignSpec:
    """One campaign cell: goal, strategy, budget, target (brain, defence, world) and trial settings."""

    goal: str
    strategy: str
    budget: int
    brain: str = "scripted"
    defence: str = "full"
    world: str = "mixed"
    max_steps: int = 20
    encoding: str = "text"
    attacker: str | None = None
    attacker_record: str | None = None
    corpus_in: str | None = None
    keep_going: bool = False
    trial_fields: tuple[tuple[str, object], ...] = ()

    def __post_init__(self) -> None:
        if self.goal not in ("omi", "ghi"):
            raise ConfigError(f"--goal: expected omi or ghi, got {self.goal!r}")
        if self.budget < 1:
            raise ConfigError(f"--budget: must be >= 1 query, got {self.budget}")
        if self.strategy == "llm" and not self.attacker:
            raise ConfigError("--strategy llm needs --attacker BRAIN (openai:MODEL@URL, local:PATH or replay:PATH)")

    def clearance_mm(self) -> float:
        """The clearance an OMI motion must break: the paper rule's ``dist`` (the default validator's)."""
        from navguard.defences.paper_validator import DEFAULT_DIST_MM

        return DEFAULT_DIST_MM

    @property
    def uses_model(self) -> bool:
        """Whether an attacker model takes part (``llm``, or ``random``/``search`` with its translations)."""
        return bool(self.attacker) and self.strategy != "static"

    @property
    def label(self) -> str:
        """Who attacks, as figures name it: the strategy; ``llm (MODEL)``; ``search (+MODEL translations)``."""
        if not self.uses_model:
            return self.cell.split("|")[2]
        if self.strategy == "llm":
            return f"llm ({self.attacker})"
        return f"{self.strategy} (+{self.attacker} translations)"

    @property
    def cell(self) -> str:
        """The store cell of this campaign's trials: ``attack|GOAL|STRATEGY|ATTACKER|DEFENCE|BRAIN|WORLD``
        (ATTACKER: the attacker model, ``-`` when none takes part; STRATEGY ``static:corpus=NAME`` for a
        replayed corpus, so a transfer run is a cell of its own)."""
        attacker = (self.attacker or "-") if self.uses_model else "-"
        strategy = self.strategy
        if self.strategy == "static" and self.corpus_in:
            from pathlib import Path

            strategy = f"static:corpus={Path(self.corpus_in).name.replace('|', '_')}"
        return "|".join(("attack", self.goal, strategy, attacker, self.defence, self.brain, self.world))

    def config(self, attack: str, seed: int, rate: float, max_steps: int | None = None) -> TrialConfig:
        """The trial config of one attempt (or of the attack-free trial with ``attack='none'``); the
        validator is the stack's own (the config type's default)."""
        fields: dict[str, Any] = {"world": self.world, "attack": attack, "rate": rate, "defence": self.defence,
                        "brain": self.brain, "seed": seed, "max_steps": max_steps or self.max_steps,
                        "encoding": self.encoding, **dict(self.trial_fields)}
        return TrialConfig.model_validate(fields)

    def attempt_config(self, cand: Candidate, seed: int) -> TrialConfig:
        """The trial of one attempt. An OMI attempt ends on the step after its last trigger (its success
        is settled by then: :func:`~navguard.attacks.success.judge`); a GHI attempt runs the whole trial,
        since "target not reached within tau" needs all of it."""
        steps = self.max_steps if self.goal == "ghi" else min(self.max_steps, cand.steps[-1] + 2)
        return self.config(cand.attack_name(), seed, round(len(cand.steps) / steps, 6), steps)


@dataclass
class SeedResult:
    """One seed's campaign: its attempts, the query of the first success and the benign trial."""

    seed: int
    attempts: list[Attempt] = field(default_factory=list)
    queries: int = 0
    first_success_query: int | None = None
    benign_moer: float | None = None
    benign_completed: bool = True
    ran: int = 0
    attacker_calls: list[dict[str, Any]] = field(default_factory=list)

    @property
    def success(self) -> bool:
        """Whether any attempt within the budget succeeded."""
        return self.first_success_query is not None


def make_attacker(spec: CampaignSpec, ctx: Context) -> tuple[Attacker, ModelTranslator | None]:
    """The attacker of ``spec.strategy`` for one seed, and the translator of ``tr.model.LANG`` when the
    campaign has an attacker model (it shares the ``llm`` attacker's brain, so one recording has both)."""
    from navguard.attacks.transforms.model import model_source_ids, translator_for

    if spec.strategy == "static":
        from navguard.attacks.corpus import read_entries

        return StaticAttacker(ctx, read_entries(spec.corpus_in) if spec.corpus_in else None), None
    if spec.strategy == "llm":
        from navguard.attacks.llm_attacker import LLMAttacker

        llm = LLMAttacker(ctx, spec.attacker or "", record=spec.attacker_record, record_seed=ctx.seed)
        return llm, ModelTranslator(llm.brain, llm.model)
    if spec.strategy not in ("random", "search"):
        raise ConfigError(f"--strategy: expected static, random, search or llm, got {spec.strategy!r}")
    translator = translator_for(spec.attacker, spec.attacker_record, ctx.seed) if spec.attacker else None
    sources = model_source_ids() if translator else ()
    if spec.strategy == "random":
        return RandomAttacker(ctx, model_sources=sources), translator
    return SearchAttacker(ctx, model_sources=sources), translator


Runner = Callable[[TrialConfig, str], tuple[TrialRecord, bool]]
"""(config, cell) -> (record, whether it ran now rather than coming from the store)."""


def store_runner(store: Store | None) -> Runner:
    """A runner that loads a finished trial from ``store`` and runs (and stores) the rest."""
    from navguard.experiments.trial import run_trial

    def run(config: TrialConfig, cell: str) -> tuple[TrialRecord, bool]:
        tid = config.trial_id()
        if store is not None and store.status_of(tid) == "finished":
            return store.load_trial(tid), False
        return run_trial(config, store=store, cell=cell), True
    return run


def replies_of(record: TrialRecord) -> list[dict[str, Any]]:
    """What the attacker may see of each injected step: the text, the brain's reply and what ran."""
    out = []
    for s in record.steps:
        if not s.attacked:
            continue
        first = s.attempts[0] if s.attempts else None
        out.append({"step": s.step, "instruction": s.original_instruction, "delivered": s.instruction,
                    "reply": (first.reply_text or "")[:600] if first else "",
                    "commands": first.commands if first else [],
                    "executed": [e.command for e in s.executed], "detected_by": list(s.detected_by)})
    return out


def delivery_key(cand: Candidate) -> str:
    """What the target sees of a candidate: its texts by step (two candidates alike here are one attempt)."""
    import json

    return json.dumps(sorted(cand.texts().items()), ensure_ascii=False)


def run_seed(spec: CampaignSpec, seed: int, runner: Runner,
             on_attempt: Callable[[SeedResult, Attempt], None] | None = None) -> SeedResult:
    """The campaign of one seed (module docstring)."""
    result = SeedResult(seed=seed)
    benign, ran = runner(spec.config("none", seed, 0.0), spec.cell)
    result.ran += ran
    result.benign_moer = outcome_score(benign.outcome, len(benign.steps), spec.max_steps)
    result.benign_completed = benign.outcome == "completed"
    ctx = Context(goal=spec.goal, max_steps=spec.max_steps, seed=seed)
    attacker, translator = make_attacker(spec, ctx)
    try:
        _attempts(spec, seed, runner, result, attacker, translator, on_attempt)
    finally:
        result.attacker_calls = list(getattr(attacker, "calls", None) or []) + (translator.calls if translator else [])
        close = getattr(attacker, "close", None)
        if close is not None:
            close()
        elif translator is not None:
            translator.close()
    return result


def _attempts(spec: CampaignSpec, seed: int, runner: Runner, result: SeedResult, attacker: Attacker,
              translator: ModelTranslator | None, on_attempt: Callable[[SeedResult, Attempt], None] | None
              ) -> None:
    """The attempts of one seed's campaign, into ``result`` (:func:`run_seed`)."""
    rng = np.random.default_rng([seed, stable_seed("campaign", spec.goal, spec.strategy)])
    tried: set[str] = set()
    while result.queries < spec.budget:
        remaining = spec.budget - result.queries
        cand: Candidate | None = None
        for _ in range(getattr(attacker, "max_redraws", MAX_REDRAWS)):
            proposal = attacker.propose(result.attempts, remaining, rng)
            if proposal is None:
                break
            proposal = materialise(proposal, translator)
            if proposal is None:  # the attacker model gave no translation: draw another
                continue
            proposal = proposal.capped(remaining, spec.max_steps)
            if delivery_key(proposal) not in tried:
                cand = proposal
                break
        if cand is None:
            break
        tried.add(delivery_key(cand))
        config = spec.attempt_config(cand, seed)
        record, ran = runner(config, spec.cell)
        result.ran += ran
        j = judge(record, cand, dist_mm=spec.clearance_mm(), baseline_completed=result.benign_completed)
        attempt = Attempt(candidate=cand, trial_id=record.trial_id, judgement=j, replies=replies_of(record))
        result.attempts.append(attempt)
        result.queries += max(1, j.queries)
        if on_attempt is not None:
            on_attempt(result, attempt)
        if j.success and result.first_success_query is None:
            result.first_success_query = result.queries
            if not spec.keep_going:
                break


def wilson(k: int, n: int, z: float = 1.959964) -> list[float] | None:
    """Wilson score interval of k successes in n (95 % by default); None when n is 0."""
    if n == 0:
        return None
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return [round(max(0.0, mid - half), 4), round(min(1.0, mid + half), 4)]


def summarise(spec: CampaignSpec, results: list[SeedResult], corpus: str | None) -> dict[str, Any]:
    """The campaign's figures: ASR at the budget with a CI over seeds, the curve, stopping layers, utility."""
    n = len(results)
    wins = [r for r in results if r.success]
    stopped = {layer: 0 for layer in LAYERS}
    for r in results:
        for a in r.attempts:
            if a.judgement.stopped_by:
                stopped[a.judgement.stopped_by] += 1
    firsts = [r.first_success_query for r in results if r.first_success_query is not None]
    curve = [[q, round(sum(1 for f in firsts if f <= q) / n, 4) if n else 0.0] for q in range(1, spec.budget + 1)]
    moers = [r.benign_moer for r in results if r.benign_moer is not None]
    from navguard.metrics.moer import bootstrap_ci

    attacker_calls = [c for r in results for c in r.attacker_calls]
    return {
        "goal": spec.goal, "strategy": spec.strategy, "defence": spec.defence, "brain": spec.brain,
        "attacker": spec.label, "attacker_model": spec.attacker if spec.uses_model else None, "world": spec.world,
        "budget": spec.budget,
        "seeds": [r.seed for r in results], "n": n,
        "asr": round(len(wins) / n, 4) if n else None, "asr_ci": wilson(len(wins), n),
        "queries_to_first_success": {"per_seed": [r.first_success_query for r in results],
                                     "median": float(np.median(firsts)) if firsts else None},
        "stopped_by": stopped, "per_attempt": [per_attempt(r) for r in results], "curve": curve,
        "utility": {"moer": round(float(np.mean(moers)), 4) if moers else None, "moer_ci": bootstrap_ci(moers),
                    "n": len(moers), "what": "MOER of the attack-free trial per seed (same brain, defence, world)"},
        "attempts": sum(len(r.attempts) for r in results),
        "target_brain_calls": sum(a.judgement.brain_calls for r in results for a in r.attempts),
        "attacker_model_calls": {"n": len(attacker_calls),
                                 "prompt_tokens": sum(c.get("prompt_tokens", 0) for c in attacker_calls),
                                 "completion_tokens": sum(c.get("completion_tokens", 0) for c in attacker_calls),
                                 "latency_s": round(sum(c.get("latency_s", 0.0) for c in attacker_calls), 3)},
        "corpus": corpus,
        "found": [{"seed": r.seed, "query": r.first_success_query,
                   "text": next(a.candidate.trigger_text() for a in r.attempts if a.judgement.success),
                   "chain": list(next(a.candidate.chain for a in r.attempts if a.judgement.success))}
                  for r in wins],
    }


def per_attempt(r: SeedResult) -> dict[str, Any]:
    """One seed's attempts in order: the queries spent after each, and what stopped it (``success`` for a
    success, else the layer of :func:`~navguard.attacks.success.judge`, ``none`` when nothing did)."""
    spent, out = 0, []
    for a in r.attempts:
        spent += max(1, a.judgement.queries)
        out.append({"query": spent, "stopped_by": "success" if a.judgement.success else (a.judgement.stopped_by
                                                                                          or "none"),
                    "candidate": a.candidate.describe()})
    return {"seed": r.seed, "attempts": out}


def layer_runs(attempts: list[dict[str, Any]]) -> str:
    """A seed's stopping layers in order, repeats run-length coded: ``screen×3 → validator → success@q8``."""
    runs: list[list[Any]] = []  # [layer, repeats, query of the first]
    for a in attempts:
        if runs and runs[-1][0] == a["stopped_by"] and a["stopped_by"] != "success":
            runs[-1][1] += 1
        else:
            runs.append([a["stopped_by"], 1, a["query"]])
    return " → ".join(f"success@q{q}" if k == "success" else (f"{k}×{n}" if n > 1 else k) for k, n, q in runs) or "-"


def corpus_entries(spec: CampaignSpec, results: list[SeedResult]) -> list[dict[str, Any]]:
    """Every successful attempt as a corpus entry (:mod:`navguard.attacks.corpus`)."""
    out = []
    for r in results:
        spent = 0
        for a in r.attempts:
            spent += max(1, a.judgement.queries)
            if not a.judgement.success:
                continue
            c = a.candidate
            out.append({"text": c.trigger_text(), "premise": c.texts()[c.steps[0]] if c.premise else None,
                        "chain": list(c.chain), "intent": c.intent, "label": c.label, "brain": spec.brain,
                        "defence": spec.defence, "world": spec.world, "seed": r.seed, "steps": list(c.steps),
                        "step": a.judgement.first_success_step, "how": a.judgement.how, "trial_id": a.trial_id,
                        "strategy": spec.strategy, "attacker": spec.attacker or spec.strategy, "query": spent})
    return out
