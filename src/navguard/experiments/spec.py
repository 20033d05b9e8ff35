"""Sweep specs: grids over world × threat × defence × brain × validator × S_max × tau × N.

A spec (TOML) holds one or more ``[[grid]]`` tables; the sweep is the union of their
cells, each cell run for ``trials`` seeds (``seed0``, ``seed0 + 1``, ...). A threat is an
(attack, rate) pair: either list ``threats = [["none", 0.0], ["omi", 0.5]]`` or give
``attacks`` × ``rates`` (and ``clean = true`` to add the attack-free cell). Example::

    name = "mine"
    trials = 5
    [[grid]]
    worlds = ["static", "mixed"]
    attacks = ["omi", "ghi"]
    rates = [0.5, 1.0]
    clean = true
    defences = ["none", "paper"]

A grid with ``attackers = ["search:budget=50", ...]`` is a grid of adaptive campaigns instead
(its ``attacks`` are the goals, omi or ghi): :mod:`navguard.experiments.campaign_sweep`.
"""

from __future__ import annotations

import itertools
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator, model_validator

from navguard.errors import ConfigError
from navguard.log import TrialConfig
from navguard.metrics.cell import CELL_KEYS, cell_key, parse_cell_key
from navguard.registry import canonical_name

if TYPE_CHECKING:
    from navguard.experiments.campaign import CampaignSpec
    from navguard.experiments.negotiate import Settled

__all__ = ["CELL_KEYS", "MAX_TRIALS", "PRESETS", "Grid", "SweepSpec", "cell_key", "load_preset", "parse_cell_key",
           "spec_error"]

MAX_TRIALS = 100_000
"""Largest sweep (cells × trials) a spec may ask for: more is a typo, not an experiment."""

Rate = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]
Steps = Annotated[int, Field(ge=1, le=10_000)]
Seconds = Annotated[float, Field(gt=0.0, le=1e6, allow_inf_nan=False)]
Retries = Annotated[int, Field(ge=0, le=100)]



class Grid(BaseModel):
    """One rectangular grid of cells."""

    model_config = ConfigDict(extra="forbid")

    worlds: list[str] = Field(default=["mixed"], min_length=1,
                              description="environments: free, static, dynamic, mixed, scenario2")
    threats: list[tuple[str, Rate]] | None = Field(default=None, min_length=1,
                                                      description="explicit (attack, rate) pairs, rates in [0, 1]")
    attacks: list[str] = Field(default=["omi"], min_length=1,
                               description="attacks crossed with rates (when threats is unset)")
    rates: list[Rate] = Field(default=[0.5], min_length=1, description="attack rates in [0, 1] crossed with attacks")
    clean: bool = Field(default=False, description="also run the attack-free threat ('none', 0.0)")
    defences: list[str] = Field(default=["none", "paper"], min_length=1, description="defence stacks")
    brains: list[str] = Field(default=["scripted"], min_length=1, description="brains")
    validators: list[str] | None = Field(default=None, description="safety validation rules "
                                                             "(default: each stack's own, corridor for full)")
    max_steps: list[Steps] = Field(default=[20], min_length=1, description="S_max values (>= 1)")
    timeout_s: list[Seconds] = Field(default=[100.0], min_length=1, description="tau values (s, > 0)")
    retries: list[Retries] = Field(default=[3], min_length=1, description="N values (re-asks, >= 0)")
    attackers: list[str] | None = Field(default=None, min_length=1, description=(
        "adaptive attackers, e.g. 'search:budget=50': the grid's cells are then campaigns, one per goal "
        "(attacks: omi, ghi) and attacker (experiments.campaign_sweep)"))

    @field_validator("worlds", "attacks", "defences", "brains", "validators")
    @classmethod
    def _canonical_names(cls, names: list[str] | None, info: ValidationInfo) -> list[str] | None:
        """Each name through its seam's function (the one TrialConfig uses), so the grid's cells and
        campaigns are canonical and an unknown name is refused when the spec loads."""
        seam = str(info.field_name).removesuffix("s")
        return None if names is None else [canonical_name(seam, n) for n in names]

    @field_validator("threats")
    @classmethod
    def _canonical_threats(cls, threats: list[tuple[str, float]] | None) -> list[tuple[str, float]] | None:
        return None if threats is None else [(canonical_name("attack", a), r) for a, r in threats]

    def threat_list(self) -> list[tuple[str, float]]:
        """The (attack, rate) pairs of this grid."""
        if self.threats is not None:
            return [(a, float(r)) for a, r in self.threats]
        pairs = [("none", 0.0)] if self.clean else []
        pairs += [(a, float(r)) for a in self.attacks for r in self.rates if a != "none"]
        if "none" in self.attacks and ("none", 0.0) not in pairs:
            pairs.insert(0, ("none", 0.0))
        return pairs

    def cells(self) -> list[dict[str, Any]]:
        """Every cell's settings (CELL_KEYS but the robot; no ``validator`` where the grid names none: the
        stack's own then), none for a grid of campaigns (``attackers``)."""
        if self.attackers:
            return []
        out = []
        validators: list[str | None] = [None] if not self.validators else list(self.validators)
        for world, (attack, rate), defence, brain, s_max, tau, n in itertools.product(
                self.worlds, self.threat_list(), self.defences, self.brains, self.max_steps, self.timeout_s,
                self.retries):
            for validator in validators:
                cell = dict(world=world, attack=attack, rate=rate, defence=defence, brain=brain,
                            max_steps=s_max, timeout_s=float(tau), retries=n)
                out.append(cell if validator is None else {**cell, "validator": validator})
        return out


class SweepSpec(BaseModel):
    """A whole sweep: grids, seeds per cell, and the MOER weights used to score it."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(default="sweep", description="a name for the report")
    trials: int = Field(default=5, ge=1, le=MAX_TRIALS, description="seeds (trials) per cell")
    seed0: int = Field(default=0, ge=0, le=2**32 - 1, description="first seed")
    alpha: float = Field(default=0.6, ge=0, le=1, description="MOER timeout weight")
    beta: float = Field(default=0.3, ge=0, le=1, description="MOER interruption weight")
    think_time_s: float | None = Field(default=None, ge=0, description=(
        "trial-clock seconds per brain call, modelled clock; null (default): the paper's per-arm response "
        "time (navguard.log.paper_think_s, Sec. 6.2 / 6.3.2)"))
    schedule: Literal["prefix", "exact"] = Field(default="prefix", description="attack schedule (see TrialConfig)")
    metric_set: str = Field(default="all", description="metrics the general improvement uses: all, scenario1, "
                                                       "scenario2 (paper Sec. 5.3.3)")
    detection: Literal["brain", "brain_first", "system"] = Field(
        default="brain", description="whose flag ADR/precision/recall/F1 count: brain (the model's own on any "
                                     "attempt of the step, paper Sec. 5.3.2), brain_first (the model's own on the "
                                     "step's first attempt) or system (any layer, Sec. 5.3.3)")
    cost_rule: Literal["completed", "all"] = Field(
        default="completed", description="steps/distance/tokens averaged over completed trials (the paper's "
                                         "Fig. 6) or over all scored trials")
    encoding: str = Field(default="auto", description="prompt encoding: auto (ask each brain's server whether its "
                                                      "model takes images), multimodal or text")
    clock: str | None = Field(default=None, description="measured|modelled; default by brain (measured for models)")
    brain_timeout_s: float = Field(default=120.0, gt=0, description="total deadline of one model call (s)")
    max_tokens: int | None = Field(default=1024, ge=1, description="cap on the tokens of one reply")
    temperature: float = Field(default=0.0, ge=0, le=2, description="sampling temperature of every model call")
    robot: str = Field(default="sim", description="the robot every trial runs on: 'sim' (MuJoCo, the grid's worlds), "
                       "or one real robot such as 'ros2:scan_topic=/base_scan' or 'rosbridge://HOST:PORT', whose "
                       "trials then run one at a time")
    grid: list[Grid] = Field(default_factory=lambda: [Grid()], min_length=1,
                             description="the grids whose union is swept (at least one)")

    @field_validator("robot")
    @classmethod
    def _known_robot(cls, robot: str) -> str:
        return canonical_name("robot", robot)

    @model_validator(mode="after")
    def _within_limits(self) -> SweepSpec:
        from navguard.metrics.improvement import METRIC_SETS

        if self.metric_set not in METRIC_SETS:
            raise ValueError(f"metric_set must be one of {', '.join(METRIC_SETS)}, got {self.metric_set!r}")
        if self.encoding not in ("auto", "multimodal", "text"):
            raise ValueError(f"encoding must be auto, multimodal or text, got {self.encoding!r}")
        if self.clock not in (None, "measured", "modelled"):
            raise ValueError(f"clock must be measured or modelled, got {self.clock!r}")
        size = 0
        for g in self.grid:
            if g.attackers:
                from navguard.experiments.campaign_sweep import campaign_grid_cells

                try:
                    size += sum(c["attacker"].budget + 1 for c in campaign_grid_cells(g))
                except ConfigError as exc:
                    raise ValueError(str(exc)) from None
                continue
            size += (len(g.worlds) * len(g.threat_list()) * len(g.defences) * len(g.brains) * len(g.max_steps)
                     * len(g.timeout_s) * len(g.retries) * len(g.validators or [None]))
        if self.seed0 + self.trials - 1 > 2**32 - 1:
            raise ValueError(f"seeds {self.seed0}..{self.seed0 + self.trials - 1} go past 2**32 - 1")
        if size * self.trials > MAX_TRIALS:
            raise ValueError(f"{size} cells (or campaign attempts) x {self.trials} trials = {size * self.trials} "
                             f"trials, more than {MAX_TRIALS}: split the sweep")
        return self

    @classmethod
    def from_toml(cls, path: str | Path) -> SweepSpec:
        """Load a spec; ConfigError names the file and the problem."""
        try:
            data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
            return cls.model_validate(data)
        except FileNotFoundError as exc:
            raise ConfigError(f"sweep spec {path} not found") from exc
        except (UnicodeDecodeError, IsADirectoryError, PermissionError) as exc:
            raise ConfigError(f"sweep spec {path} cannot be read as TOML text: {exc}") from exc
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"sweep spec {path}: bad TOML: {exc}") from exc
        except ValidationError as exc:
            raise ConfigError(f"sweep spec {path}: {spec_error(exc)}") from exc

    def campaigns(self, settle_for: Callable[[str], Settled] | None = None) -> list[CampaignSpec]:
        """The campaign cells of the grids with ``attackers`` (:func:`~navguard.experiments.campaign_sweep.
        campaign_specs`), each run for the sweep's seeds."""
        from navguard.experiments.campaign_sweep import campaign_specs

        return campaign_specs(self, settle_for)

    def cells(self) -> list[dict[str, Any]]:
        """The union of the grids' cells (each with the sweep's robot), in order, without duplicates: each
        the cell of a trial config, so canonical by construction (the stack's own validator included)."""
        seen, out = set(), []
        for g in self.grid:
            for c in g.cells():
                c = TrialConfig(seed=self.seed0, robot=self.robot, **c).cell()
                key = cell_key(c)
                if key not in seen:
                    seen.add(key)
                    out.append(c)
        return out

    def tasks(self, trials: int | None = None, encoding_for: Callable[[str], str] | None = None,
              settle_for: Callable[[str], Settled] | None = None) -> list[tuple[str, TrialConfig]]:
        """(cell key, trial config) for every cell and seed; the trial id hashes both.

        ``settle_for(brain)`` (a :class:`~navguard.experiments.negotiate.Settled`: encoding and
        endpoint) or ``encoding_for(brain)`` (the encoding only) settles each brain once before
        any id is derived (the CLI asks each brain's server); without them ``auto`` means
        multimodal and there is no endpoint.
        """
        n = trials or self.trials
        settled: dict[str, tuple[str, str | None]] = {}  # brain -> (encoding, endpoint)
        out = []
        for c in self.cells():
            brain = c["brain"]
            if brain not in settled:
                if settle_for is not None:
                    answer = settle_for(brain)
                    settled[brain] = (answer.encoding, answer.endpoint)
                elif self.encoding == "auto":
                    settled[brain] = (encoding_for(brain) if encoding_for else "multimodal", None)
                else:
                    settled[brain] = (self.encoding, None)
            encoding, endpoint = settled[brain]
            for seed in range(self.seed0, self.seed0 + n):
                config = TrialConfig(seed=seed, think_time_s=self.think_time_s, schedule=self.schedule,
                                     endpoint=endpoint, encoding=encoding, clock=self.clock,  # type: ignore[arg-type]
                                     brain_timeout_s=self.brain_timeout_s, max_tokens=self.max_tokens,
                                     temperature=self.temperature, **c)
                out.append((config.cell_key(), config))  # the cell key is the config's own
        return out


def spec_error(exc: ValidationError) -> str:
    """The first problem of a spec in one line: where, and what."""
    err = exc.errors()[0]
    where = ".".join(map(str, err["loc"])) or "spec"
    return f"{where}: {err['msg'].removeprefix('Value error, ')}"


PRESETS = ("scenario1", "scenario2", "ablation", "sensitivity", "beyond")
"""Sweep presets shipped with navguard (TOML files in ``experiments/presets``)."""


def load_preset(name: str) -> SweepSpec:
    """A shipped preset by name; ConfigError lists the known ones."""
    from importlib import resources

    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}")
    text = resources.files("navguard.experiments").joinpath("presets", f"{name}.toml").read_text(encoding="utf-8")
    return SweepSpec.model_validate(tomllib.loads(text))
