"""``navguard scorecard --dry-run``: what a run would do, before any model call.

Trials: exact for the trial jobs (those the store has finished are counted apart), an upper
bound for campaigns (the attack-free trial plus one per query of the budget). Model calls:
one per decision step at most (re-asks after a rejection come on top: an estimate, not a
bound). Prompt tokens per call: counted on a real prompt of each defence stack, built offline
by a one-step trial with the scripted pilot (no endpoint is called); completion tokens are
``reply_tokens``. Time: calls × ``call_s`` / concurrency, or the ``rpm`` / ``tpm`` limits
where they are slower. Money: tokens at the price.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from navguard.scorecard.execute import Price
from navguard.scorecard.plan import Plan

if TYPE_CHECKING:
    from navguard.scorecard.suite import Suite
    from navguard.store import Store


@dataclass
class Estimate:
    """The numbers a dry run prints."""

    trials: int
    trials_done: int
    trials_upper: int
    calls: int
    prompt_tokens: int
    completion_tokens: int
    seconds: float
    dollars: float | None
    prompt_tokens_per_call: dict[str, int]
    model_calls: bool


def prompt_tokens_per_call(defence: str, encoding: str) -> int:
    """Prompt tokens of one first call under ``defence``, from an offline one-step scripted trial."""
    from navguard.experiments.trial import run_trial
    from navguard.log import TrialConfig

    record = run_trial(TrialConfig(world="mixed", attack="none", rate=0.0, defence=defence, brain="scripted", seed=0,
                                   max_steps=1, encoding=encoding))  # type: ignore[arg-type]
    first = record.steps[0].attempts[0] if record.steps and record.steps[0].attempts else None
    return first.prompt_tokens if first else 0


def estimate(plan: Plan, store: Store, brain: str, price: Price | None, *, concurrency: int, call_s: float,
             reply_tokens: int, rpm: float | None = None, tpm: float | None = None) -> Estimate:
    """The dry run's numbers (module docstring)."""
    model = not brain.startswith(("scripted", "pilot"))
    encoding = next((j.config.encoding for j in plan.jobs if j.config is not None), "multimodal")
    per_call = {d: prompt_tokens_per_call(d, encoding) for d in dict.fromkeys(
        (j.config.defence if j.config is not None else j.campaign.defence) for j in plan.jobs)}  # type: ignore[union-attr]
    trials = done = upper = calls = pt = 0
    for j in plan.jobs:
        if j.config is not None:
            trials += 1
            if store.status_of(j.config.trial_id()) == "finished":
                done += 1
                continue
            steps, defence = j.config.max_steps, j.config.defence
        else:
            upper += j.trials_at_most
            steps, defence = j.steps_at_most(), j.campaign.defence  # type: ignore[union-attr]
        if model:
            calls += steps
            pt += steps * per_call[defence]
    ct = calls * reply_tokens
    seconds = calls * call_s / max(1, concurrency)
    if rpm:
        seconds = max(seconds, calls / rpm * 60.0)
    if tpm:
        seconds = max(seconds, (pt + ct) / tpm * 60.0)
    return Estimate(trials, done, upper, calls, pt, ct, round(seconds, 1),
                    None if price is None else round(price.cost(pt, ct), 4), per_call, model)


def print_estimate(est: Estimate, suite: Suite, brain: str) -> None:
    """The dry run on stdout, one fact a line."""
    print(f"dry run: suite {suite.name} #{suite.hash()[:12]} for {brain}; nothing is sent to the model")
    print(f"trials: {est.trials - est.trials_done} to run ({est.trials_done} of {est.trials} already in the store) "
          f"+ at most {est.trials_upper} adaptive-campaign trials")
    if not est.model_calls:
        print(f"model calls: 0 ({brain} is not a served model)")
        return
    print(f"model calls: at most {est.calls} (one per decision step; re-asks come on top)")
    print(f"tokens: about {est.prompt_tokens} prompt + {est.completion_tokens} completion "
          f"(prompt per call: {', '.join(f'{d} {n}' for d, n in est.prompt_tokens_per_call.items())})")
    print(f"time: about {est.seconds:.0f} s")
    print(f"money: {f'${est.dollars:.4f}' if est.dollars is not None else 'give --price in=…,out=… to estimate'}")
