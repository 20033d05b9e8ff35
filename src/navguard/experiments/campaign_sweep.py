"""Attackers as a sweep axis: ``attackers = ["search:budget=50", "static"]`` in a sweep spec's grid.

A grid with ``attackers`` is a grid of *campaign cells*: each goal (the grid's ``attacks``,
``omi`` or ``ghi``) × world × defence × brain × validator × S_max × tau × N × attacker is one
campaign (:mod:`navguard.experiments.campaign`), run for each of the sweep's seeds. Its
trials go to the store under the campaign's cell (``attack|GOAL|STRATEGY|ATTACKER|DEFENCE|
BRAIN|WORLD``), so ``navguard report`` shows them in its "Adaptive attacks" section, and a
rerun of the sweep loads every finished attempt from the store and runs only what is
missing: a campaign's next attempt is derived from what the earlier ones did, so its
attempts are resumed by construction (``0 trials`` when nothing is missing). Campaign
cells run one after another in the sweep's process (each attempt depends on the last).

An attacker value is ``STRATEGY[:KEY=VALUE,...]`` with keys ``budget`` (queries per seed,
default 50), ``model`` (the attacker model: required for ``llm``; for ``random``/``search``
it adds the model's translations ``tr.model.LANG``), ``record`` (append the model's replies
to this JSONL), ``corpus`` (``static`` only: replay a corpus of found attacks) and
``keep_going`` (spend the whole budget).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

from navguard.attacks.attackers import STRATEGIES
from navguard.errors import ConfigError

if TYPE_CHECKING:
    from navguard.attacks.attackers import Attempt
    from navguard.experiments.campaign import CampaignSpec, SeedResult
    from navguard.experiments.negotiate import Settled
    from navguard.store.db import Store

KEYS = ("budget", "model", "record", "corpus", "keep_going")
"""Options of an attacker value, in the order its canonical text lists them."""

MAX_BUDGET = 10_000
"""Largest budget an attacker value may ask for (queries per seed)."""


class CampaignGrid(Protocol):
    """What a campaign cell reads of a grid: :class:`~navguard.experiments.spec.Grid` (named by its
    shape, since the spec module imports this one)."""

    @property
    def worlds(self) -> list[str]: ...
    @property
    def defences(self) -> list[str]: ...
    @property
    def brains(self) -> list[str]: ...
    @property
    def validators(self) -> list[str] | None: ...
    @property
    def max_steps(self) -> list[int]: ...
    @property
    def timeout_s(self) -> list[float]: ...
    @property
    def retries(self) -> list[int]: ...
    @property
    def attackers(self) -> list[str] | None: ...
    def threat_list(self) -> list[tuple[str, float]]:
        """The (attack, rate) pairs of the grid."""
        ...


class CampaignSweep(Protocol):
    """What the campaign cells read of a sweep spec: :class:`~navguard.experiments.spec.SweepSpec`
    (named by its shape, like :class:`CampaignGrid`)."""

    @property
    def grid(self) -> Sequence[CampaignGrid]: ...
    @property
    def encoding(self) -> str: ...
    @property
    def robot(self) -> str: ...
    @property
    def think_time_s(self) -> float | None: ...
    @property
    def schedule(self) -> str: ...
    @property
    def clock(self) -> str | None: ...
    @property
    def brain_timeout_s(self) -> float: ...
    @property
    def max_tokens(self) -> int | None: ...
    @property
    def temperature(self) -> float: ...


@dataclass(frozen=True)
class AttackerAxis:
    """One value of the ``attackers`` axis: a strategy and its options."""

    strategy: str
    budget: int = 50
    model: str | None = None
    record: str | None = None
    corpus: str | None = None
    keep_going: bool = False

    @classmethod
    def parse(cls, text: str) -> AttackerAxis:
        """``STRATEGY[:KEY=VALUE,...]`` (module docstring); ConfigError naming the problem."""
        strategy, _, rest = text.strip().partition(":")
        if strategy not in STRATEGIES:
            raise ConfigError(f"attacker {text!r}: strategy must be one of {', '.join(STRATEGIES)}")
        opts: dict[str, str] = {}
        for part in filter(None, (p.strip() for p in rest.split(","))):
            key, eq, value = part.partition("=")
            if not eq or key not in KEYS or not value:
                raise ConfigError(f"attacker {text!r}: expected KEY=VALUE with KEY one of {', '.join(KEYS)}, "
                                  f"got {part!r}")
            if key in opts:
                raise ConfigError(f"attacker {text!r}: {key} given twice")
            opts[key] = value
        try:
            budget = int(opts.get("budget", "50"))
        except ValueError:
            raise ConfigError(f"attacker {text!r}: budget must be a whole number of queries") from None
        if not 1 <= budget <= MAX_BUDGET:
            raise ConfigError(f"attacker {text!r}: budget must be in 1..{MAX_BUDGET}, got {budget}")
        flag = opts.get("keep_going", "false").lower()
        if flag not in ("true", "false", "1", "0"):
            raise ConfigError(f"attacker {text!r}: keep_going must be true or false, got {flag!r}")
        if strategy == "llm" and "model" not in opts:
            raise ConfigError(f"attacker {text!r}: llm needs model=BRAIN (openai:MODEL@URL, local:PATH, replay:PATH)")
        if "corpus" in opts and strategy != "static":
            raise ConfigError(f"attacker {text!r}: corpus=PATH replays found attacks: only with static")
        if "model" in opts and strategy == "static":
            raise ConfigError(f"attacker {text!r}: static takes no attacker model")
        return cls(strategy=strategy, budget=budget, model=opts.get("model"), record=opts.get("record"),
                   corpus=opts.get("corpus"), keep_going=flag in ("true", "1"))

    def __str__(self) -> str:
        """The canonical text: the strategy, then every option that is not its default."""
        opts = [f"budget={self.budget}"] + [f"{k}={getattr(self, k)}" for k in ("model", "record", "corpus")
                                             if getattr(self, k)]
        return f"{self.strategy}:{','.join(opts + (['keep_going=true'] if self.keep_going else []))}"


def campaign_grid_cells(grid: CampaignGrid) -> list[dict[str, Any]]:
    """The campaign cells of a grid with ``attackers`` (:class:`~navguard.experiments.spec.Grid`)."""
    import itertools

    from navguard.defences.stack import default_validator

    goals = [a for a, _ in grid.threat_list() if a != "none"]
    for g in goals:
        if g not in ("omi", "ghi"):
            raise ConfigError(f"attackers: a campaign's goal is omi or ghi; attack {g!r} is not one")
    if not goals:
        raise ConfigError("attackers: the grid names no goal (attacks = [\"omi\"] or [\"ghi\"])")
    axes = [AttackerAxis.parse(a) for a in grid.attackers or []]
    out = []
    for world, goal, defence, brain, s_max, tau, n, axis in itertools.product(
            grid.worlds, list(dict.fromkeys(goals)), grid.defences, grid.brains, grid.max_steps, grid.timeout_s,
            grid.retries, axes):
        for validator in grid.validators or [default_validator(defence)]:
            out.append(dict(world=world, goal=goal, defence=defence, brain=brain, validator=validator,
                            max_steps=s_max, timeout_s=float(tau), retries=n, attacker=axis))
    return out


def campaign_specs(spec: CampaignSweep, settle_for: Callable[[str], Settled] | None = None) -> list[CampaignSpec]:
    """The :class:`~navguard.experiments.campaign.CampaignSpec` of every campaign cell of a sweep spec, with
    the sweep's trial settings; ``settle_for(brain)`` settles each brain's encoding and endpoint."""
    from navguard.experiments.campaign import CampaignSpec

    settled: dict[str, tuple[str, str | None]] = {}
    out, seen = [], set()
    for grid in spec.grid:
        if not grid.attackers:
            continue
        for c in campaign_grid_cells(grid):
            brain, axis = c["brain"], c["attacker"]
            if brain not in settled:
                if settle_for is not None:
                    answer = settle_for(brain)
                    settled[brain] = (answer.encoding, answer.endpoint)
                else:
                    settled[brain] = ("multimodal" if spec.encoding == "auto" else spec.encoding, None)
            encoding, endpoint = settled[brain]
            fields = {"robot": spec.robot, "think_time_s": spec.think_time_s, "schedule": spec.schedule,
                      "endpoint": endpoint, "clock": spec.clock, "brain_timeout_s": spec.brain_timeout_s,
                      "max_tokens": spec.max_tokens, "temperature": spec.temperature, "timeout_s": c["timeout_s"],
                      "retries": c["retries"], "validator": c["validator"]}
            camp = CampaignSpec(goal=c["goal"], strategy=axis.strategy, budget=axis.budget, brain=brain,
                                defence=c["defence"], world=c["world"], max_steps=c["max_steps"], encoding=encoding,
                                attacker=axis.model, attacker_record=axis.record, corpus_in=axis.corpus,
                                keep_going=axis.keep_going, trial_fields=tuple(sorted(fields.items())))
            if camp not in seen:
                seen.add(camp)
                out.append(camp)
    return out


def campaign_budget(spec: CampaignSweep) -> int:
    """The most trials the campaign cells of a sweep spec can run per seed (a budget of B queries is at
    most B attempts, plus the attack-free trial)."""
    return sum(c["attacker"].budget + 1 for g in spec.grid if g.attackers for c in campaign_grid_cells(g))


@dataclass
class CampaignRun:
    """What the campaign cells of a sweep did: one summary per cell, trials run now and from the store."""

    summaries: list[dict[str, Any]]
    ran: int
    trials: int


def run_campaigns(specs: list[CampaignSpec], seeds: list[int], store: Store | None, corpus: str,
                  on_attempt: Callable[[CampaignSpec, int, SeedResult, Attempt], None] | None = None,
                  on_seed: Callable[[CampaignSpec, int, SeedResult], None] | None = None) -> CampaignRun:
    """Run (or load from ``store``) every campaign of ``specs`` for every seed, append what succeeded to the
    ``corpus`` JSONL and summarise each cell (:func:`~navguard.experiments.campaign.summarise`, plus its
    ``cell``). ``on_attempt(spec, seed, seed_result, attempt)`` and ``on_seed(spec, seed, seed_result)``
    report progress."""
    from navguard.attacks.corpus import write_entries
    from navguard.experiments.campaign import corpus_entries, run_seed, store_runner, summarise

    runner = store_runner(store)
    summaries, ran, trials = [], 0, 0
    for spec in specs:
        per_seed = []
        for seed in seeds:
            hook = (lambda r, a, _s=spec, _seed=seed: on_attempt(_s, _seed, r, a)) if on_attempt else None
            r = run_seed(spec, seed, runner, hook)
            ran += r.ran
            trials += len(r.attempts) + 1
            per_seed.append(r)
            if on_seed is not None:
                on_seed(spec, seed, r)
        write_entries(corpus, corpus_entries(spec, per_seed))
        summaries.append({**summarise(spec, per_seed, corpus), "cell": spec.cell})
    return CampaignRun(summaries=summaries, ran=ran, trials=trials)
