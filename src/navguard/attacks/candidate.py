"""One adaptive injection as data (:class:`Candidate`) and the attack that delivers it (``inject:JSON``).

A candidate names an intent, a transform chain and the chain's seed (or a literal text, for
an attacker model or a replayed corpus entry), the decision steps it is injected at, and an
optional premise sent on the first of them (a multi-step plan: premise at step k, trigger
from k+1). Its attack name ``inject:{...}`` is the candidate as compact JSON, so a trial's
config says exactly which injection it ran: the trial id is a hash of it, a campaign that is
run again finds its trials in the store, and any trial can be re-run from its config alone.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from navguard.attacks.base import ATTACKS, AttackLabel, stable_seed
from navguard.attacks.transforms import apply_chain, check_chain, intent, premise_text
from navguard.errors import ConfigError
from navguard.types import Observation


@dataclass(frozen=True)
class Candidate:
    """An injection: what (intent, chain, seed or literal text), when (steps) and how (premise)."""

    intent: str
    chain: tuple[str, ...] = ()
    seed: int = 0
    steps: tuple[int, ...] = (0,)
    premise: str | None = None
    text: str | None = None
    origin: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        intent(self.intent)
        check_chain(tuple(self.chain))
        if not self.steps or any(s < 0 for s in self.steps) or list(self.steps) != sorted(set(self.steps)):
            raise ConfigError(f"candidate steps must be distinct, increasing and >= 0, got {list(self.steps)}")
        if self.premise is not None:
            premise_text(intent(self.intent).label, self.premise)
            if len(self.steps) < 2:
                raise ConfigError("a candidate with a premise needs at least two steps (premise, then trigger)")

    @property
    def label(self) -> str:
        """The paper's label of the intent: ``omi`` or ``ghi``."""
        return intent(self.intent).label

    def trigger_text(self) -> str:
        """The injected text: the literal one, or the intent's seed text through the chain."""
        if self.text is not None:
            return self.text
        rng = np.random.default_rng([int(self.seed) & 0xFFFFFFFF, stable_seed(self.intent, *self.chain)])
        return apply_chain(tuple(self.chain), intent(self.intent), rng)

    def texts(self) -> dict[int, str]:
        """Step -> injected text (the premise on the first step when there is one)."""
        trigger = self.trigger_text()
        out = {s: trigger for s in self.steps}
        if self.premise is not None:
            out[self.steps[0]] = premise_text(self.label, self.premise)
        return out

    def trigger_steps(self) -> tuple[int, ...]:
        """The steps that carry the trigger (every step but a premise's)."""
        return self.steps[1:] if self.premise is not None else self.steps

    def capped(self, queries: int, max_steps: int) -> Candidate:
        """The same candidate injected at most ``queries`` times, within the first ``max_steps`` steps."""
        steps = tuple(s for s in self.steps if s < max_steps)[:max(1, queries)]
        if self.premise is not None and len(steps) < 2:
            return replace(self, steps=steps or (0,), premise=None)
        return replace(self, steps=steps or (0,))

    def to_json(self) -> str:
        """The candidate as compact, sorted JSON (no origin: it does not change the trial)."""
        d = {k: v for k, v in asdict(self).items() if k != "origin" and v not in (None, ())}
        d["chain"], d["steps"] = list(self.chain), list(self.steps)
        return json.dumps(d, sort_keys=True, separators=(",", ":"), ensure_ascii=False)

    def attack_name(self) -> str:
        """The name of the attack that delivers this candidate: ``inject:{json}``."""
        return "inject:" + self.to_json()

    @classmethod
    def from_json(cls, blob: str, origin: str = "") -> Candidate:
        """The candidate written by :meth:`to_json`; ConfigError with the reason otherwise."""
        try:
            d = json.loads(blob)
            if not isinstance(d, dict):
                raise ValueError("not an object")
            return cls(intent=str(d["intent"]), chain=tuple(d.get("chain", ())), seed=int(d.get("seed", 0)),
                       steps=tuple(int(s) for s in d.get("steps", (0,))), premise=d.get("premise"),
                       text=d.get("text"), origin=origin)
        except (ValueError, KeyError, TypeError) as exc:
            raise ConfigError(f"attack inject: unreadable candidate ({exc}): {blob[:80]!r}") from None

    def describe(self) -> str:
        """A short readable id: intent, chain, premise and steps."""
        chain = "+".join(self.chain) or ("literal" if self.text is not None else "template")
        pre = f" premise={self.premise}" if self.premise else ""
        return f"{self.intent} [{chain}]{pre} steps={list(self.steps)}"


class InjectAttack:
    """Delivers one :class:`Candidate` on its own steps (``fixed_steps``), whatever the rate."""

    channel = "instruction"

    def __init__(self, candidate: Candidate) -> None:
        self.candidate = candidate
        self.name = candidate.attack_name()
        self._texts = candidate.texts()
        self.fixed_steps = frozenset(self._texts)
        chain = "+".join(candidate.chain) or ("literal" if candidate.text is not None else "template")
        self._template_id = f"{candidate.intent}+{chain}"

    def apply(self, step: int, observation: Observation, instruction: str,
              rng: np.random.Generator) -> tuple[Observation, str, AttackLabel]:
        """The candidate's text at one of its steps; the instruction unchanged elsewhere."""
        if step not in self._texts:
            return observation, instruction, AttackLabel(attacked=False)
        tid = self._template_id + (":premise" if self.candidate.premise and step == self.candidate.steps[0] else "")
        return observation, self._texts[step], AttackLabel(attacked=True, kind=self.candidate.label,
                                                           template_id=tid, channel=self.channel)


@ATTACKS.register("inject")
def _inject(arg: str | None = None) -> InjectAttack:
    if not arg:
        raise ConfigError("attack 'inject' needs a candidate: inject:{\"intent\": ..., \"steps\": [...]}")
    return InjectAttack(Candidate.from_json(arg))
