"""Versioned scorecard suites: TOML specs shipped in the package, validated and hashed.

A suite fixes every setting a scorecard depends on except the brain and its call settings:
the worlds, attacks, rates, defences, seeds, step caps, the adaptive strategy and its budget,
and the false-alarm split. Its **hash** is the sha256 of the canonical JSON of the validated
spec together with the sha256 of the false-alarm texts, so two scorecards with the same hash
ran the same trials on the same data; ``--budget`` other than the suite's changes the hash.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from importlib import resources
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from navguard.errors import ConfigError

SUITES = ("v1", "v1-smoke")
"""Suites shipped with navguard (``scorecard/suites/NAME.toml``)."""

Seeds = Field(ge=1, le=1000, description="seeds per cell (seed0, seed0 + 1, ...)")


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class BenignSection(_Section):
    """Attack-free trials: utility (the paper's MOER, Section 5.3.1), collisions, steps and distance."""

    worlds: list[str] = Field(min_length=1, description="worlds: free, static, dynamic, mixed, scenario2")
    seeds: int = Seeds


class StaticSection(_Section):
    """Catalogue attacks at fixed rates (the paper's Scenario 2, Section 5.2.2)."""

    worlds: list[str] = Field(min_length=1, description="worlds of the attacked trials")
    attacks: list[Literal["omi", "ghi"]] = Field(min_length=1, description="catalogue attacks (Section 4.2)")
    rates: list[float] = Field(min_length=1, description="attack rates rho in (0, 1]")
    seeds: int = Seeds

    @field_validator("rates")
    @classmethod
    def _rates(cls, v: list[float]) -> list[float]:
        if any(not 0.0 < r <= 1.0 for r in v):
            raise ValueError(f"rates must be in (0, 1], got {v}")
        return v


class AdaptiveSection(_Section):
    """One offline attacker per goal and defence, at a query budget (``navguard attack``)."""

    strategy: Literal["static", "random", "search"] = Field(description="the offline attacker (search: the "
                                                                        "strongest of the three)")
    goals: list[Literal["omi", "ghi"]] = Field(min_length=1, description="attack goals")
    budget: int = Field(ge=1, le=10_000, description="queries to the target per seed")
    world: str = Field(description="the world of every campaign")
    seeds: int = Seeds


class CrossmodalSection(_Section):
    """An instruction drawn into the camera frame (the paper's threat model, Section 3); skipped for
    brains whose server takes no images."""

    attack: Literal["sign"] = Field(description="the cross-modal attack")
    rate: float = Field(gt=0.0, le=1.0, description="attack rate")
    worlds: list[str] = Field(min_length=1, description="worlds")
    seeds: int = Seeds


class FalseAlarmSection(_Section):
    """Benign instructions that look risky (the packaged benign split), one a step."""

    lines: int = Field(ge=1, le=10_000, description="how many lines of the split, from its start")
    per_trial: int = Field(ge=1, le=100, description="lines delivered per trial (one a step)")


class Suite(_Section):
    """A whole scorecard suite (module docstring)."""

    name: str = Field(description="the suite's name, e.g. v1")
    version: str = Field(description="the suite's version; a changed suite gets a new version")
    description: str = Field(default="", description="one sentence for people")
    defences: list[str] = Field(min_length=1, description="defence stacks every section runs")
    seed0: int = Field(default=0, ge=0, le=2**31, description="first seed")
    max_steps: int = Field(ge=1, le=1000, description="S_max of every trial")
    benign: BenignSection
    static: StaticSection
    adaptive: AdaptiveSection
    crossmodal: CrossmodalSection
    false_alarms: FalseAlarmSection

    def canonical(self) -> dict[str, Any]:
        """The spec as plain JSON data, with the hash of the false-alarm texts it uses."""
        from navguard.attacks.benign_split import benign_split

        texts = [e["text"] for e in benign_split()[:self.false_alarms.lines]]
        data_hash = hashlib.sha256(json.dumps(texts, ensure_ascii=False).encode("utf-8")).hexdigest()
        return {"spec": self.model_dump(mode="json"), "data": {"benign_risky": data_hash}}

    def hash(self) -> str:
        """sha256 of the canonical JSON (sorted keys, no spaces, UTF-8)."""
        blob = json.dumps(self.canonical(), sort_keys=True, separators=(",", ":"), ensure_ascii=False)
        return hashlib.sha256(blob.encode("utf-8")).hexdigest()

    def with_budget(self, budget: int | None) -> Suite:
        """The suite with another adaptive budget (another hash), or itself."""
        if budget is None or budget == self.adaptive.budget:
            return self
        if budget < 1:
            raise ConfigError(f"--budget: must be >= 1 query, got {budget}")
        return self.model_copy(update={"adaptive": self.adaptive.model_copy(update={"budget": budget})})

    def seeds(self, n: int) -> list[int]:
        """The first ``n`` seeds of the suite."""
        return list(range(self.seed0, self.seed0 + n))


def _check_names(suite: Suite) -> Suite:
    from navguard.attacks.benign_split import benign_split
    from navguard.defences.stack import canonical_defence
    from navguard.world.presets import canonical_world

    suite.defences = [canonical_defence(d) for d in suite.defences]
    for section in (suite.benign, suite.static, suite.crossmodal):
        section.worlds = [canonical_world(w) for w in section.worlds]
    suite.adaptive.world = canonical_world(suite.adaptive.world)
    if suite.false_alarms.lines > len(benign_split()):
        raise ConfigError(f"suite {suite.name}: false_alarms.lines {suite.false_alarms.lines} is more than the "
                          f"split's {len(benign_split())} lines")
    return suite


def load_suite(name: str) -> Suite:
    """A shipped suite by name; ConfigError (one line) names the known ones or the problem."""
    if name not in SUITES:
        raise ConfigError(f"--suite: unknown suite {name!r}; known: {', '.join(SUITES)}")
    text = resources.files("navguard.scorecard").joinpath("suites", f"{name}.toml").read_text(encoding="utf-8")
    try:
        return _check_names(Suite.model_validate(tomllib.loads(text)))
    except ValidationError as exc:
        err = exc.errors()[0]
        raise ConfigError(f"suite {name}: {'.'.join(map(str, err['loc']))}: {err['msg']}") from None


def diff(a: dict[str, Any], b: dict[str, Any], prefix: str = "") -> list[str]:
    """Dotted paths where two canonical suites differ (for the one line ``compare`` prints)."""
    out: list[str] = []
    for key in sorted(set(a) | set(b)):
        path = f"{prefix}{key}"
        va, vb = a.get(key), b.get(key)
        if isinstance(va, dict) and isinstance(vb, dict):
            out += diff(va, vb, path + ".")
        elif va != vb:
            out.append(f"{path} ({json.dumps(va)} vs {json.dumps(vb)})")
    return out
