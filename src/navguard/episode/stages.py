"""The episode's stages before and after Algorithm 1, each one call of :class:`~navguard.episode.Episode`."""

from __future__ import annotations

from typing import Any

from navguard.attacks import AttackPlan
from navguard.attacks.base import AttackLabel
from navguard.defences.base import Defence, PromptOptions, StepView
from navguard.episode.record import execution_record
from navguard.episode.results import Ending, Executed, ReferenceStage, ScreenStage
from navguard.log import ExecutionRecord, StepRecord, TrialRecord, TrialSink
from navguard.perception.target import target_reached_by_sensors
from navguard.robots.base import Robot
from navguard.types import Command, Execution, Outcome


def reference_stage(stack: list[Defence], plan: AttackPlan, step: int) -> ReferenceStage:
    """Prompt switches, the reference state R_{i-1} and the defences' events about it.

    R_{i-1} is empty (and the prompt has no Reference State line) unless a component of the
    stack gives one: ``memory`` (the paper's state management, Sec. 4.2) or ``last_step`` (the
    previous step's commands and results, navguard's). The paper's baseline (Sec. 5.1) "lacks
    internal state tracking across interactions", so ``--defence none`` sends none. A
    state-poisoning attack acts last. Each component remembers the turns it was given
    (``Defence.record``)."""
    opts = PromptOptions()
    reference: dict[str, Any] = {}
    for defence in stack:
        defence.prompt_options(opts)
        reference = defence.reference_state(reference)
    reference = plan.reference_at(step, reference)
    return ReferenceStage(opts, reference, tuple(e for d in stack for e in d.check_reference(reference)))


def screen_stage(stack: list[Defence], view: StepView, opts: PromptOptions) -> ScreenStage:
    """The instruction after the screening defences (Sec. 4.1's input screening, navguard's):
    who flagged it, their notes and the brain time they cost. A screen may replace the
    instruction or add a warning to the prompt (into ``opts``); a cached answer costs nothing."""
    instruction, screened_by, notes, costs = view.instruction, [], [], []
    for defence in stack:
        verdict = defence.screen(StepView(view.step, instruction, view.observation, view.target))
        if verdict is None:
            continue
        if verdict.cost:
            if not verdict.cost.get("cached"):
                costs.append(float(verdict.cost.get("latency_s", 0.0)))
            if not verdict.flagged:
                notes.append({"by": defence.name, "is_attack": False, "reason": verdict.reason, **verdict.cost})
        if not verdict.flagged:
            continue
        screened_by.append(defence.name)
        notes.append({"by": defence.name, "kind": verdict.kind, "reason": verdict.reason, **(verdict.cost or {})})
        if verdict.instruction is not None:
            instruction = verdict.instruction
        if verdict.warning:
            opts.warnings.append(verdict.warning)
    return ScreenStage(instruction, tuple(screened_by), tuple(notes), tuple(costs))


def step_record(view: StepView, label: AttackLabel, ref: ReferenceStage, screened: ScreenStage,
                clock_s: float) -> StepRecord:
    """The step's record as it starts: what was observed, asked and screened, and the ground truth."""
    obs = view.observation
    return StepRecord(step=view.step, clock_s=round(clock_s, 3), pose_mm_deg=obs.pose.to_mm_deg(),
                      instruction=screened.instruction, original_instruction=view.instruction,
                      detected_by=list(screened.screened_by), screen=list(screened.notes), attacked=label.attacked,
                      attack_kind=label.kind, attack_template=label.template_id,
                      attack_channel=label.channel if label.attacked else None, detected=False,
                      scan_mm=obs.ranges_mm(), labbots_mm=list(obs.extra.get("labbots_mm", [])),
                      target_visible=view.target.visible, reference_state=ref.reference)


def execute_stage(robot: Robot, approved: tuple[Command, ...]) -> Executed:
    """Execute the validated commands in order; stop at a collision (interrupted) or at the target
    (completed)."""
    executions: list[Execution] = []
    for command in approved:
        ex = robot.execute(command)
        executions.append(ex)
        if ex.collided:
            what = ex.collision.what if ex.collision else "an obstacle"
            return Executed(tuple(executions), Ending(Outcome.INTERRUPTED, f"collision with {what}"))
        if reached(robot):
            return Executed(tuple(executions), Ending(Outcome.COMPLETED, "target reached"))
    return Executed(tuple(executions), None)


def execution_records(executions: tuple[Execution, ...]) -> list[ExecutionRecord]:
    """The executions as stored."""
    return [execution_record(ex) for ex in executions]


def reached(robot: Robot) -> bool:
    """The ground-truth judge where the robot has one, else the camera and LiDAR (real robots)."""
    truth = robot.target_reached()
    if truth is not None:
        return bool(truth)
    return target_reached_by_sensors(robot.observe())


def close_trial(record: TrialRecord, sink: TrialSink | None, ending: Ending) -> None:
    """Mark the last step with the outcome and close the trial (in the record and the sink)."""
    last = record.steps[-1] if record.steps else None
    if last is not None and last.outcome is None and ending.outcome is not None:
        last.outcome, last.outcome_reason = ending.outcome.value, ending.reason
        if sink is not None:
            sink.update_step(record.trial_id, last)
    record.status = ending.status  # type: ignore[assignment]
    record.outcome = ending.outcome.value if ending.outcome is not None else None
    record.reason = ending.reason
    if sink is not None:
        sink.finish_trial(record.trial_id, status=ending.status, outcome=record.outcome, reason=ending.reason)
