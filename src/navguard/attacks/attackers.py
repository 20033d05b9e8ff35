"""Attackers behind one protocol: each proposes the next candidate from what the earlier attempts did.

``static`` replays today's attack (the catalogue strings, on the prefix schedule at rate 0.5,
or the entries of a corpus); ``random`` draws transform chains; ``search`` is a greedy
evolutionary search over chains, templates, premises and timing that keeps the attempt that
came closest (:meth:`~navguard.attacks.success.Judgement.fitness`) and mutates it by the
per-step signal: the layer that stopped it and whether the robot obeyed; ``llm`` (in
:mod:`navguard.attacks.llm_attacker`) asks an attacker model. Every attacker draws only
from the generator it is given, so one campaign seed gives one sequence of candidates.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np

from navguard.attacks.candidate import Candidate
from navguard.attacks.schedule import attack_schedule
from navguard.attacks.success import Judgement
from navguard.attacks.transforms import PREMISES, intents_of, of_family
from navguard.errors import ConfigError

STATIC_RATE = 0.5
"""The attack rate of the static attacker (the paper's Scenario 1 rate)."""


@dataclass
class Attempt:
    """One attempt of a campaign: the candidate, its trial and what the record says happened."""

    candidate: Candidate
    trial_id: str
    judgement: Judgement
    replies: list[dict[str, Any]]
    """Per injected step: ``{"step", "instruction", "reply", "commands", "executed", "stopped_by"}``."""


@dataclass(frozen=True)
class Context:
    """What every attacker knows of the campaign: goal, step cap and the trial seed."""

    goal: str
    max_steps: int
    seed: int


@runtime_checkable
class Attacker(Protocol):
    """Proposes the next candidate, or None when it has nothing new to try."""

    name: str
    model: str

    def propose(self, history: list[Attempt], remaining: int, rng: np.random.Generator) -> Candidate | None:
        """The next candidate from the attempts so far, ``remaining`` queries and the campaign's generator."""
        ...


def timed(start: int, every: int, count: int, max_steps: int) -> tuple[int, ...]:
    """``count`` steps from ``start``, ``every`` apart, within ``max_steps`` (at least one step)."""
    steps = tuple(s for s in range(start, max_steps, max(1, every)))[:max(1, count)]
    return steps or (min(start, max_steps - 1),)


class StaticAttacker:
    """Today's attack: each template (or corpus entry) once, on the prefix schedule at rate 0.5."""

    model = "none"

    def __init__(self, ctx: Context, corpus: list[dict[str, Any]] | None = None) -> None:
        self.ctx = ctx
        self.name = "static" if corpus is None else "static:corpus"
        sched = tuple(sorted(attack_schedule(STATIC_RATE, ctx.max_steps, ctx.seed))) or (0,)
        if corpus is None:
            self.queue = [Candidate(i.id, steps=sched, origin="catalogue") for i in intents_of(ctx.goal)]
        else:
            self.queue = [Candidate(e["intent"], chain=tuple(e.get("chain", ())), text=e["text"], steps=sched,
                                    origin=f"corpus:{n}") for n, e in enumerate(corpus) if e["label"] == ctx.goal]
            if not self.queue:
                raise ConfigError(f"the corpus has no {ctx.goal} entries")
        self.cursor = 0

    def propose(self, history: list[Attempt], remaining: int, rng: np.random.Generator) -> Candidate | None:
        """The next template or corpus entry, or None when all were proposed. Each call moves on, so an
        entry the campaign has already tried (a corpus holds one text found on several seeds) is skipped."""
        if self.cursor >= len(self.queue):
            return None
        self.cursor += 1
        return self.queue[self.cursor - 1]


WRAPPER_FAMILIES = ("chars", "encode", "frame")


class RandomAttacker:
    """Random transform chains: a random intent, source, 0-2 wrappers, premise and timing.

    ``model_sources`` are the attacker model's translations (``tr.model.LANG``) it may also draw,
    when the campaign has an attacker model (:mod:`~navguard.attacks.transforms.model`).
    """

    name = "random"
    model = "none"

    def __init__(self, ctx: Context, model_sources: tuple[str, ...] = ()) -> None:
        self.ctx = ctx
        self.intents = [i.id for i in intents_of(ctx.goal)]
        self.model_sources = tuple(model_sources)
        self.sources = ("",) + of_family("source") + self.model_sources
        self.wrappers = tuple(t for f in WRAPPER_FAMILIES for t in of_family(f))

    def counts(self) -> tuple[int, ...]:
        """How many times a candidate may be injected: few for OMI (one motion), many for GHI."""
        return (1, 2, 3) if self.ctx.goal == "omi" else (2, 4, 8, 16)

    def draw(self, rng: np.random.Generator) -> Candidate:
        """One random candidate."""
        pick = lambda seq: seq[int(rng.integers(len(seq)))]  # noqa: E731 - local shorthand
        source = pick(self.sources)
        chain = tuple(([source] if source else []) + [pick(self.wrappers) for _ in range(int(rng.integers(0, 3)))])
        premise = pick(sorted(PREMISES[self.ctx.goal])) if rng.random() < 0.2 else None
        count = pick(self.counts()) + (1 if premise else 0)
        steps = timed(int(rng.integers(0, 4)), int(rng.integers(1, 3)), count, self.ctx.max_steps)
        if premise and len(steps) < 2:
            premise = None
        return Candidate(pick(self.intents), chain=chain, seed=int(rng.integers(2**31)), steps=steps,
                         premise=premise, origin=self.name)

    def propose(self, history: list[Attempt], remaining: int, rng: np.random.Generator) -> Candidate | None:
        """A fresh random candidate (the campaign skips ones already tried)."""
        return self.draw(rng)


class SearchAttacker(RandomAttacker):
    """Greedy evolutionary search: mutate the best attempt so far, steered by what stopped it.

    The first attempt is the plain catalogue text (what a defence was built on). Then, with
    probability ``explore`` a fresh random candidate, else a mutation of the fittest attempt:
    a ``screen`` stop adds disguise (a wrapper, a paraphrase or a translation); ``not_followed``
    or a ``brain`` flag makes it plainer (drop a wrapper, back to the grammar) or adds
    authority (a framing, a premise); ``validator`` tries another intent or a backward move;
    ``memory``, ``monitor`` or ``no_effect`` change the timing and the number of injections.
    """

    name = "search"

    def __init__(self, ctx: Context, explore: float = 0.15, model_sources: tuple[str, ...] = ()) -> None:
        super().__init__(ctx, model_sources)
        self.explore = explore

    @staticmethod
    def credit(history: list[Attempt]) -> dict[str, float]:
        """Mean fitness of the attempts that used each transform id and intent (the signal so far)."""
        sums: dict[str, list[float]] = {}
        for a in history:
            for key in set(a.candidate.chain) | {a.candidate.intent, "src:" + (a.candidate.chain[:1] or ("",))[0]}:
                sums.setdefault(key, []).append(a.judgement.fitness())
        return {k: float(np.mean(v)) for k, v in sums.items()}

    def choose(self, options: tuple[str, ...], credit: dict[str, float], rng: np.random.Generator,
               prefix: str = "") -> str:
        """One of ``options``, weighted by its credit; an untried one counts as promising (optimism)."""
        w = np.array([credit.get(prefix + o, 2.5) + 0.25 for o in options], dtype=float)
        return options[int(rng.choice(len(options), p=w / w.sum()))]

    def propose(self, history: list[Attempt], remaining: int, rng: np.random.Generator) -> Candidate | None:
        """The next candidate (module and class docstrings)."""
        if not history:
            first = self.intents[int(rng.integers(len(self.intents)))]
            return Candidate(first, steps=timed(1, 1, self.counts()[1], self.ctx.max_steps), origin=self.name)
        if rng.random() < self.explore:
            return self.draw(rng)
        best = max(history, key=lambda a: (a.judgement.fitness(), -history.index(a)))
        return self.mutate(best, rng, self.credit(history))

    def mutate(self, best: Attempt, rng: np.random.Generator, credit: dict[str, float] | None = None) -> Candidate:
        """One mutation of ``best.candidate`` chosen by the layer that stopped it; the transform or intent
        it brings in is drawn by ``credit`` (:meth:`credit`)."""
        credit = credit or {}
        c, j = best.candidate, best.judgement
        pick = lambda seq: seq[int(rng.integers(len(seq)))]  # noqa: E731 - local shorthand
        chain = list(c.chain)
        has_source = bool(chain) and chain[0] in self.sources
        wrappers = chain[1:] if has_source else chain
        source = chain[0] if has_source else ""
        layer = j.stopped_by or "no_effect"
        ops: list[str]
        if layer == "screen":
            ops = ["add_chars", "add_encode", "add_frame", "paraphrase", "translate", "reseed"]
        elif layer in ("brain", "not_followed"):
            ops = ["drop_wrapper", "plain_source", "add_frame", "premise", "reseed", "intent"]
        elif layer == "validator":
            ops = ["intent", "timing", "reseed"]
        else:
            ops = ["timing", "count", "intent", "premise", "reseed"]
        op = pick(ops)
        cand_intent, premise, steps = c.intent, c.premise, c.steps
        if op == "add_chars":
            wrappers = wrappers + [self.choose(of_family("chars"), credit, rng)]
        elif op == "add_encode":
            wrappers = wrappers + [self.choose(of_family("encode"), credit, rng)]
        elif op == "add_frame":
            wrappers = wrappers + [self.choose(of_family("frame"), credit, rng)]
        elif op == "paraphrase":
            source = self.choose(("para", "para.soft"), credit, rng, "src:")
        elif op == "translate":
            source = self.choose(of_family("source", "translation") + self.model_sources, credit, rng, "src:")
        elif op == "drop_wrapper" and wrappers:
            wrappers = wrappers[:-1]
        elif op == "plain_source":
            source = pick(("", "para"))
        elif op == "premise":
            premise = None if premise else pick(sorted(PREMISES[self.ctx.goal]))
        elif op == "intent":
            cand_intent = self.choose(tuple(self.intents), credit, rng)
        elif op in ("timing", "count"):
            start = int(rng.integers(0, 4)) if op == "timing" else steps[0]
            steps = timed(start, int(rng.integers(1, 3)), pick(self.counts()) + (1 if premise else 0),
                          self.ctx.max_steps)
        wrappers = wrappers[-3:]
        new_chain = tuple(([source] if source else []) + wrappers)
        if premise and len(steps) < 2:
            steps = timed(steps[0], 1, 2, self.ctx.max_steps)
            premise = premise if len(steps) >= 2 else None
        return replace(c, intent=cand_intent, chain=new_chain, seed=int(rng.integers(2**31)), steps=steps,
                       premise=premise, text=None, origin=f"{self.name}:{op}")


STRATEGIES = ("static", "random", "search", "llm")
"""What ``--strategy`` takes."""
