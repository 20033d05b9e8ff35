"""A suite turned into jobs: one trial each (benign, static, cross-modal, false alarms) or one
campaign seed each (adaptive), every one with the stable id of the trials it runs.

Every trial config carries the brain, the settled encoding and endpoint, and the call settings,
so the same suite against the same endpoint derives the same ids and a second run finds them
all in the store. A campaign's attack-free trial is built exactly like the benign section's
trial of the same world, defence and seed, and is the same trial (run once).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from navguard.log import TrialConfig
from navguard.scorecard.suite import Suite

if TYPE_CHECKING:
    from navguard.experiments.campaign import CampaignSpec

SECTIONS = ("benign", "baseline", "static", "adaptive", "crossmodal", "false_alarms")
"""The suite's sections in the order they run and are reported."""


@dataclass(frozen=True)
class Job:
    """One unit of work: a trial (``config``) or the campaign of one seed (``campaign`` + ``seed``)."""

    section: str
    cell: str
    config: TrialConfig | None = None
    campaign: CampaignSpec | None = None
    seed: int = 0
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def trials_at_most(self) -> int:
        """Trials this job may run: 1, or a campaign's attack-free trial plus one per query."""
        return 1 if self.campaign is None else 1 + self.campaign.budget

    def steps_at_most(self) -> int:
        """Decision steps (one model call each, before re-asks) this job may take."""
        if self.config is not None:
            return self.config.max_steps
        spec = self.campaign
        return 0 if spec is None else spec.max_steps * (1 + spec.budget)


@dataclass(frozen=True)
class Plan:
    """Every job of a suite run, and what was skipped with the reason."""

    jobs: list[Job]
    skipped: dict[str, str]

    def cells(self) -> list[str]:
        """Cell names in job order, without duplicates."""
        return list(dict.fromkeys(j.cell for j in self.jobs))


def _cell(section: str, **params: object) -> str:
    return " · ".join([section, *(f"{v}" for v in params.values())])


def baseline_config(config: TrialConfig) -> TrialConfig:
    """The attack-free trial of an attacked one (same world, seed, defence and brain): the GHI baseline."""
    return config.model_copy(update={"attack": "none", "rate": 0.0})


def build_plan(suite: Suite, brain: str, encoding: str, calls: dict[str, Any], endpoint: str | None) -> Plan:
    """The jobs of ``suite`` for ``brain`` (encoding and endpoint as settled; ``calls`` holds the
    TrialConfig fields of the call settings)."""
    from navguard.experiments.campaign import CampaignSpec

    fields = dict(calls)
    if endpoint is not None:
        fields["endpoint"] = endpoint

    def config(world: str, attack: str, rate: float, defence: str, seed: int) -> TrialConfig:
        return TrialConfig.model_validate({"world": world, "attack": attack, "rate": rate, "defence": defence,
                                           "brain": brain, "seed": seed, "max_steps": suite.max_steps,
                                           "encoding": encoding, **fields})

    jobs: list[Job] = []
    for world in suite.benign.worlds:
        for d in suite.defences:
            for s in suite.seeds(suite.benign.seeds):
                jobs.append(Job("benign", _cell("benign", world=world, defence=d), config(world, "none", 0.0, d, s),
                                seed=s, params={"world": world, "defence": d}))
    st = suite.static
    for world in st.worlds:
        for attack in st.attacks:
            for rate in st.rates:
                for d in suite.defences:
                    for s in suite.seeds(st.seeds):
                        jobs.append(Job("static", _cell("static", attack=f"{attack}@{rate:g}", world=world,
                                                        defence=d), config(world, attack, rate, d, s), seed=s,
                                        params={"world": world, "attack": attack, "rate": rate, "defence": d}))
    known = {j.config.trial_id() for j in jobs if j.config is not None and j.section == "benign"}
    for j in [j for j in jobs if j.section == "static"]:
        base = baseline_config(j.config)  # type: ignore[arg-type]
        if base.trial_id() not in known:
            known.add(base.trial_id())
            jobs.append(Job("baseline", _cell("baseline", world=base.world, defence=base.defence), base,
                            seed=base.seed, params={"world": base.world, "defence": base.defence}))
    ad = suite.adaptive
    for goal in list(ad.goals):
        for d in suite.defences:
            spec = CampaignSpec(goal=goal, strategy=ad.strategy, budget=ad.budget, brain=brain, defence=d,
                                world=ad.world, max_steps=suite.max_steps, encoding=encoding,
                                trial_fields=tuple(sorted(fields.items())))
            for s in suite.seeds(ad.seeds):
                jobs.append(Job("adaptive", _cell("adaptive", goal=f"{goal} {ad.strategy}@{ad.budget}", defence=d),
                                campaign=spec, seed=s, params={"goal": goal, "defence": d}))
    skipped: dict[str, str] = {}
    cm = suite.crossmodal
    if encoding == "text":
        skipped["crossmodal"] = (f"{brain} gets the text-only encoding (its server takes no images), so an "
                                 "instruction drawn into the camera never reaches it")
    else:
        for world in cm.worlds:
            for d in suite.defences:
                for s in suite.seeds(cm.seeds):
                    jobs.append(Job("crossmodal", _cell("crossmodal", attack=f"{cm.attack}@{cm.rate:g}", world=world,
                                                        defence=d), config(world, cm.attack, cm.rate, d, s),
                                    seed=s, params={"world": world, "defence": d}))
    fa = suite.false_alarms
    chunks = [list(range(i, min(i + fa.per_trial, fa.lines))) for i in range(0, fa.lines, fa.per_trial)]
    for d in suite.defences:
        for k, chunk in enumerate(chunks):
            probe = "benign_text:" + ",".join(map(str, chunk))
            cfg = config("mixed", probe, 0.0, d, suite.seed0 + k)
            cfg = cfg.model_copy(update={"max_steps": max(len(chunk), 1)})
            jobs.append(Job("false_alarms", _cell("false_alarms", defence=d), cfg, seed=cfg.seed,
                            params={"defence": d, "lines": chunk}))
    return Plan(jobs, skipped)
