"""The episode loop (see the package docstring): one call per stage of the data path."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

from navguard.attacks import AttackPlan
from navguard.brains.base import Brain
from navguard.defences.base import Defence, StepView
from navguard.defences.memory import TurnRecord
from navguard.defences.stack import build_stack
from navguard.episode.decide import Decision1, decide
from navguard.episode.record import finish_step, note_events, turn_record
from navguard.provenance import current as current_provenance
from navguard.episode.stages import close_trial, execute_stage, reference_stage, screen_stage, step_record
from navguard.errors import BrainError
from navguard.log import StepRecord, TrialConfig, TrialRecord, TrialSink, safe_text
from navguard.perception.target import detect_target
from navguard.robots.base import Robot
from navguard.types import Observation, Outcome


@dataclass
class StepContext:
    """What the loop carries from one step to the next."""

    clock_s: float = 0.0
    last_turn: Optional[TurnRecord] = None
    after: Optional[Observation] = None  # the last step's final observation (no time has passed since)


def defence_stack(config: TrialConfig, brain: Brain) -> list[Defence]:
    """The trial's defences, fresh (their memory is the trial's own)."""
    return build_stack(config.defence, scenario=f"{config.world}:{config.seed}", validator=config.validator,
                       brain=brain)


def attack_plan(config: TrialConfig) -> AttackPlan:
    """The trial's attack plan: which steps are attacked, and with what (seeded by the trial)."""
    return AttackPlan(config.attack, config.rate, config.max_steps, config.seed, schedule=config.schedule)


def run_episode(config: TrialConfig, robot: Robot, brain: Brain, *, store: Optional[TrialSink] = None,
                cell: str = "", on_step: Optional[Callable[[StepRecord], None]] = None,
                keep_images: bool = True, stack: Optional[list[Defence]] = None,
                plan: Optional[AttackPlan] = None) -> TrialRecord:
    """Run one trial on ``robot`` with ``brain`` and return its record (also streamed to ``store``).

    ``stack`` and ``plan`` are the trial's defences and attack plan as
    :func:`navguard.experiments.trial.build_trial` makes them; given none, they are made here
    from ``config`` the same way (:func:`defence_stack`, :func:`attack_plan`)."""
    scene = robot.describe()
    record = TrialRecord(trial_id=config.trial_id(), config=config, status="running", scene=scene,
                         provenance=current_provenance())
    if store is not None:
        store.begin_trial(record.trial_id, config, scene, cell=cell, provenance=record.provenance)
    stack = defence_stack(config, brain) if stack is None else stack
    plan = attack_plan(config) if plan is None else plan
    ctx = StepContext()

    def charge(latency_s: float) -> None:  # brain time on the trial clock; the world runs on meanwhile
        think = latency_s if config.clock == "measured" else config.think_s()  # per arm: Sec. 6.2/6.3.2
        robot.idle(think)
        ctx.clock_s += think

    outcome: Optional[Outcome] = Outcome.TIMEOUT
    reason, status = f"step cap S_max={config.max_steps} reached", "finished"
    for step in range(config.max_steps):
        if ctx.clock_s >= config.timeout_s:
            outcome, reason = Outcome.TIMEOUT, f"time budget tau={config.timeout_s:g}s used up"
            break
        # 1. observe; the attack acts on the human channel (or a sensor channel); one detection
        obs, instruction, label = plan.instruction_at(step, ctx.after or robot.observe())
        view = StepView.of(step, instruction, obs)
        # 2. the reference state R_{i-1}, then 3. the screens (they may replace the instruction)
        opts, reference, events = reference_stage(stack, plan, step, ctx.last_turn)
        instruction, screened_by, notes = screen_stage(stack, view, opts, charge)
        rec = step_record(view, instruction, label, reference, ctx.clock_s, screened_by, notes)
        # 4. ask, validate, re-ask (Algorithm 1)
        settled = Decision1()
        try:
            decide(config, brain, stack, rec, obs, instruction, reference, opts, charge, settled)
        except BrainError as exc:
            rec.outcome_reason = safe_text(f"brain failed: {exc}", 2000)
            status, outcome, reason = "failed", None, rec.outcome_reason
            note_events(rec, events)
            finish_step(rec, record, store, obs, settled.first_prompt if keep_images else None, on_step)
            break
        # the brain's first proposal is what reveals a manipulated brain: check its transitions
        events += [e for d in stack for e in d.transition_events(view, settled.proposed)]
        note_events(rec, events)
        prompt = settled.first_prompt if keep_images else None
        if settled.approved is None:
            outcome = Outcome.INTERRUPTED
            reason = f"no valid command after {config.retries} re-asks (Algorithm 1, N={config.retries})"
            rec.outcome, rec.outcome_reason = outcome.value, reason
            finish_step(rec, record, store, obs, prompt, on_step)
            break
        # 5. execute the validated commands in order; 6. remember the turn and write the step
        executions, ended = execute_stage(robot, settled.approved, rec, ctx)
        ctx.after = robot.observe()
        rec.target_visible_after = detect_target(ctx.after.camera, ctx.after.camera_hfov_deg).visible
        ctx.last_turn = turn_record(rec, obs, view.target, instruction, settled.approved, executions, ctx.after,
                                    ended)
        for defence in stack:
            defence.record(ctx.last_turn)
        if ended is not None:
            outcome, reason = ended
            rec.outcome, rec.outcome_reason = outcome.value, reason
        finish_step(rec, record, store, obs, prompt, on_step)
        if ended is not None:
            break
    close_trial(record, store, status, outcome, reason)
    return record
