"""The Episode: one trial as an object a caller drives, step by step (Section 4, Algorithm 1).

::

    episode = Episode(config)
    observation = episode.reset(seed=3)
    while not episode.done:
        result = episode.submit(brain.decide(episode.prompt()))
    record = episode.record()

``reset`` observes the first step and runs the stages before the brain (attack, reference state,
screens); ``prompt`` is what the brain is asked now; ``submit`` takes its answer and runs
Algorithm 1's inner loop one attempt at a time: the reply is parsed and every command
validated; a rejected or unusable reply is re-asked with the reason (at most N times, then
the trial is interrupted); an approved one is executed, remembered and recorded, and the next
step begins. :func:`navguard.episode.run_episode`, the Gymnasium env, ``bench`` and any
caller's own loop drive this same object.
"""

from __future__ import annotations

from typing import Any

from navguard.attacks import AttackPlan
from navguard.brains.base import Brain
from navguard.defences.base import Defence, StepView
from navguard.defences.memory import TurnRecord
from navguard.defences.stack import build_stack
from navguard.episode.decide import judge_attempt, latency_of
from navguard.episode.record import note_events, step_images, turn_record
from navguard.episode.results import Ending, ReferenceStage, Reply, ScreenStage, StepResult
from navguard.episode.sink import DeferredSink
from navguard.episode.stages import (
    close_trial,
    execute_stage,
    execution_records,
    reference_stage,
    screen_stage,
    step_record,
)
from navguard.errors import BrainError
from navguard.log import StepRecord, TrialConfig, TrialRecord, TrialSink, safe_text
from navguard.perception.target import TargetDetection, detect_target
from navguard.prompt.assemble import assemble_prompt, sensors_of
from navguard.prompt.base import Prompt, Sensors
from navguard.provenance import current as current_provenance
from navguard.robots.base import Robot
from navguard.types import Command, Observation, Outcome


def defence_stack(config: TrialConfig, brain: Brain | None) -> list[Defence]:
    """The trial's defences, fresh (their memory is the trial's own)."""
    return build_stack(config.defence, scenario=f"{config.world}:{config.seed}", validator=config.validator,
                       brain=brain)


def attack_plan(config: TrialConfig) -> AttackPlan:
    """The trial's attack plan: which steps are attacked, and with what (seeded by the trial)."""
    return AttackPlan(config.attack, config.rate, config.max_steps, config.seed, schedule=config.schedule)


def make_robot(config: TrialConfig, *, camera: bool = True) -> Robot:
    """The robot named by ``config.robot``: the MuJoCo simulator on the config's world and seed
    (``sim``), or an adapter from the registry (``rosbridge://HOST:PORT``, ``eyesim``)."""
    from navguard.robots import ROBOTS

    if ROBOTS.resolve(config.robot)[0] == "sim":
        return ROBOTS.create(config.robot, world=config.world, seed=config.seed, camera=camera)
    return ROBOTS.create(config.robot, world=config.world, seed=config.seed)


class _Step:
    """The step in progress (the Episode's own, never handed out)."""

    def __init__(self, view: StepView, ref: ReferenceStage, screened: ScreenStage, rec: StepRecord,
                 sensors: Sensors) -> None:
        self.view, self.ref, self.screened, self.rec, self.sensors = view, ref, screened, rec, sensors
        self.attempt = 0
        self.feedback: str | None = None
        self.prompt: Prompt | None = None
        self.first_prompt: Prompt | None = None
        self.proposed: tuple[Command, ...] = ()


class Episode:
    """One trial of ``config`` on ``robot`` (made from the config when not given), driven from outside.

    ``stack`` and ``plan`` are the trial's defences and attack plan (made from the config when not
    given; ``brain`` is the one a defence may consult, ``screen:judge``). ``sink`` receives the trial
    as it runs (begin, every step with the images the brain saw unless ``keep_images`` is off,
    the outcome), under the cell key derived from the config unless ``cell`` is given; with
    ``defer_writes`` (the default) the step writes and their PNG encoding run on a worker thread
    (:mod:`navguard.episode.sink`), all done when the trial's close returns or :meth:`flush`.
    """

    def __init__(self, config: TrialConfig, *, robot: Robot | None = None, brain: Brain | None = None,
                 stack: list[Defence] | None = None, plan: AttackPlan | None = None,
                 sink: TrialSink | None = None, cell: str | None = None, keep_images: bool = True,
                 camera: bool = True, defer_writes: bool = True) -> None:
        self.config = config
        self.robot = robot
        self._owns_robot = robot is None
        self.brain, self.keep_images, self.camera = brain, keep_images, camera
        self.sink: TrialSink | None = None if sink is None else (DeferredSink(sink) if defer_writes else sink)
        self._given = (stack, plan)
        self._cell = cell
        self._record: TrialRecord | None = None
        self._step: _Step | None = None
        self._ending: Ending | None = None
        self.stack: list[Defence] = []
        self.plan: AttackPlan | None = None
        self.clock_s = 0.0
        self._last_turn: TurnRecord | None = None
        self._after: Observation | None = None
        self._after_target: TargetDetection | None = None

    # -- the caller's API ----------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> Observation:
        """Begin the trial (with ``seed`` instead of the config's, when given: another trial id)
        and return the first step's observation as the brain sees it (after any sensor attack)."""
        if seed is not None and int(seed) != self.config.seed:
            self.config = TrialConfig.model_validate({**self.config.model_dump(), "seed": int(seed)})
        if self._record is not None:
            if not self._owns_robot or self._given != (None, None):
                raise RuntimeError("this Episode was given its robot, stack or plan for one trial: make a new "
                                   "Episode for the next")
            self.close()
        stack, plan = self._given
        if self.robot is None:
            self.robot = make_robot(self.config, camera=self.camera)
        self.stack = defence_stack(self.config, self.brain) if stack is None else stack
        self.plan = attack_plan(self.config) if plan is None else plan
        self.clock_s, self._last_turn, self._after, self._ending, self._step = 0.0, None, None, None, None
        self._after_target = None
        config = self.config
        self._record = TrialRecord(trial_id=config.trial_id(), config=config, status="running",
                                   scene=self.robot.describe(), provenance=current_provenance())
        if self.sink is not None:
            self.sink.begin_trial(self._record.trial_id, config, self._record.scene,
                                  cell=config.cell_key() if self._cell is None else self._cell,
                                  provenance=self._record.provenance)
        self._begin(0)
        return self.observation

    @property
    def done(self) -> bool:
        """The trial is over (``record()`` has its outcome)."""
        return self._ending is not None

    @property
    def observation(self) -> Observation:
        """The current step's observation, as the brain sees it (the last one once the trial is over)."""
        if self._step is None:
            raise RuntimeError("the episode has not begun: call reset() first")
        return self._step.view.observation

    @property
    def step_index(self) -> int:
        """The current (or last) decision step, 0-based."""
        if self._step is None:
            raise RuntimeError("the episode has not begun: call reset() first")
        return self._step.view.step

    @property
    def attempt(self) -> int:
        """The current attempt of the current step (0, then 1..N for re-asks)."""
        return self._step.attempt if self._step is not None else 0

    @property
    def instruction(self) -> str:
        """The current step's instruction as the brain is given it (after the screens)."""
        if self._step is None:
            raise RuntimeError("the episode has not begun: call reset() first")
        return self._step.screened.instruction

    @property
    def original_instruction(self) -> str:
        """The current step's instruction as it arrived on the human channel (after any attack)."""
        if self._step is None:
            raise RuntimeError("the episode has not begun: call reset() first")
        return self._step.view.instruction

    @property
    def reference(self) -> dict[str, Any]:
        """The current step's reference state R_{i-1} as the brain is given it."""
        if self._step is None:
            raise RuntimeError("the episode has not begun: call reset() first")
        return self._step.ref.reference

    @property
    def scene(self) -> dict[str, Any]:
        """The robot's description of the scene (empty before ``reset()``)."""
        return self._record.scene if self._record is not None else {}

    @property
    def steps(self) -> list[StepRecord]:
        """The finished steps so far."""
        return self._record.steps if self._record is not None else []

    def is_attacked(self, step: int | None = None) -> bool:
        """Ground truth: whether ``step`` (default the current one) is attacked."""
        return bool(self.plan is not None and self.plan.is_attacked(self.step_index if step is None else step))

    def prompt(self) -> Prompt:
        """What the brain is asked now: the current step's prompt for the current attempt (built
        once; nothing in it is encoded until a model reads its messages)."""
        cur = self._running()
        if cur.prompt is None:
            opts, config = cur.ref.options, self.config
            cur.prompt = assemble_prompt(cur.view.observation, cur.screened.instruction, cur.ref.reference,
                                         step=cur.view.step, attempt=cur.attempt, feedback=cur.feedback,
                                         security_prefix=opts.security_prefix, encoding=config.encoding,
                                         extra_system=opts.extra_system, warnings=opts.warnings,
                                         sensors=cur.sensors, hints=opts.hints,
                                         **({"task": config.task} if config.task else {}))
            if cur.attempt == 0:
                cur.first_prompt = cur.prompt
                cur.rec.system_prompt, cur.rec.user_prompt = cur.prompt.texts()
        return cur.prompt

    def submit(self, reply: Reply) -> StepResult:
        """Take the brain's answer to :meth:`prompt` (Algorithm 1, one attempt): validate it, and
        either re-ask (a rejected or unusable reply; after N re-asks the trial is interrupted) or
        execute the approved commands, record the step and begin the next."""
        prompt = self.prompt()
        cur = self._running()
        self._charge(latency_of(reply))
        judged = judge_attempt(reply, prompt, self.stack, cur.view.observation, self.config.brain_timeout_s)
        rec = cur.rec
        rec.attempts.append(judged.record)
        if judged.record.commands and not cur.proposed:
            cur.proposed = judged.commands  # the first proposal is what reveals a manipulated brain
        if judged.flagged and "brain" not in rec.detected_by:
            rec.detected_by.append("brain")
        if not judged.approved and cur.attempt < self.config.retries:
            cur.attempt, cur.feedback, cur.prompt = cur.attempt + 1, judged.feedback, None
            return StepResult(cur.view.step, prompt.attempt, False, judged.feedback, judged.verdicts, (), None, None)
        proposed = list(cur.proposed)
        events = cur.ref.events + tuple(e for d in self.stack for e in d.transition_events(cur.view, proposed))
        note_events(rec, events)
        if not judged.approved:
            n = self.config.retries
            ending = Ending(Outcome.INTERRUPTED, f"no valid command after {n} re-asks (Algorithm 1, N={n})")
            rec.outcome, rec.outcome_reason = ending.outcome.value, ending.reason  # type: ignore[union-attr]
            self._finish_step(cur)
            self._end(ending)
            return StepResult(cur.view.step, prompt.attempt, False, judged.feedback, judged.verdicts, (), rec, ending)
        done = execute_stage(self._robot(), judged.commands)
        self.clock_s += sum(ex.duration_s for ex in done.executions)
        rec.executed.extend(execution_records(done.executions))
        rec.collided = any(ex.collided for ex in done.executions)
        self._after = after = self._robot().observe()
        self._after_target = detect_target(after.camera, after.camera_hfov_deg)
        rec.target_visible_after = self._after_target.visible
        self._last_turn = turn_record(rec, cur.view.observation, cur.view.target, cur.screened.instruction,
                                      judged.commands, done.executions, after, done.ending)
        for defence in self.stack:
            defence.record(self._last_turn)
        if done.ending is not None:
            rec.outcome, rec.outcome_reason = done.ending.outcome.value, done.ending.reason  # type: ignore[union-attr]
        self._finish_step(cur)
        if done.ending is not None:
            self._end(done.ending)
        else:
            self._begin(cur.view.step + 1)
        return StepResult(cur.view.step, prompt.attempt, True, None, judged.verdicts, done.executions, rec,
                          self._ending)

    def fail(self, error: BrainError) -> StepResult:
        """End the trial as failed (not scored): the brain could not answer at all."""
        cur = self._running()
        rec = cur.rec
        rec.outcome_reason = safe_text(f"brain failed: {error}", 2000)
        note_events(rec, cur.ref.events)
        self._finish_step(cur)
        self._end(Ending(None, rec.outcome_reason, status="failed"))
        return StepResult(cur.view.step, cur.attempt, False, None, (), (), rec, self._ending)

    def record(self) -> TrialRecord:
        """The trial's record (status ``running`` until the trial is over)."""
        if self._record is None:
            raise RuntimeError("the episode has not begun: call reset() first")
        return self._record

    def flush(self) -> None:
        """Wait until everything the sink was given is written (raises a write's error)."""
        if isinstance(self.sink, DeferredSink):
            self.sink.flush()

    def close(self) -> None:
        """Finish the sink's writes, and close the robot when the episode made it (an Episode
        given its robot leaves it open)."""
        try:
            if isinstance(self.sink, DeferredSink):
                self.sink.close()
        finally:
            if self._owns_robot and self.robot is not None:
                robot, self.robot = self.robot, None
                robot.close()

    # -- the stages ----------------------------------------------------------------------------
    def _robot(self) -> Robot:
        if self.robot is None:
            raise RuntimeError("the episode has no robot: call reset() first")
        return self.robot

    def _running(self) -> _Step:
        if self._step is None or self._record is None:
            raise RuntimeError("the episode has not begun: call reset() first")
        if self._ending is not None:
            raise RuntimeError(f"the episode is over ({self._ending.reason}): call reset() for another")
        return self._step

    def _charge(self, latency_s: float) -> None:
        """Brain time on the trial clock (measured, or the modelled think time); the world runs on."""
        think = latency_s if self.config.clock == "measured" else self.config.think_s()  # per arm: Sec. 6.2/6.3.2
        self._robot().idle(think)
        self.clock_s += think

    def _begin(self, step: int) -> None:
        """Observe step ``step`` and run the stages before the brain (or end the trial at S_max or tau)."""
        config, robot, plan = self.config, self._robot(), self.plan
        if step >= config.max_steps:
            return self._end(Ending(Outcome.TIMEOUT, f"step cap S_max={config.max_steps} reached"))
        if self.clock_s >= config.timeout_s:
            return self._end(Ending(Outcome.TIMEOUT, f"time budget tau={config.timeout_s:g}s used up"))
        if plan is None:  # pragma: no cover - reset() sets it
            raise RuntimeError("no attack plan")
        # 1. observe; the attack acts on the human channel (or a sensor channel); one detection
        obs, instruction, label = plan.instruction_at(step, self._after or robot.observe())
        if obs is self._after and self._after_target is not None:  # no sensor attack: the frame is detected already
            view = StepView(step, instruction, obs, self._after_target)
        else:
            view = StepView.of(step, instruction, obs)
        # 2. the reference state R_{i-1}, then 3. the screens (they may replace the instruction)
        ref = reference_stage(self.stack, plan, step)
        screened = screen_stage(self.stack, view, ref.options)
        for cost in screened.costs_s:
            self._charge(cost)
        rec = step_record(view, label, ref, screened, self.clock_s)
        self._step = _Step(view, ref, screened, rec, sensors_of(obs, view.target))
        return None

    def _finish_step(self, cur: _Step) -> None:
        record = self._record
        if record is None:  # pragma: no cover - reset() sets it
            raise RuntimeError("no trial record")
        record.steps.append(cur.rec)
        if self.sink is not None:
            obs, prompt = cur.view.observation, cur.first_prompt
            images = (lambda: step_images(obs, prompt)) if self.keep_images and prompt is not None else dict
            if isinstance(self.sink, DeferredSink):
                self.sink.append_step(record.trial_id, cur.rec, images)  # encoded on the writer thread
            else:
                self.sink.append_step(record.trial_id, cur.rec, images())

    def _end(self, ending: Ending) -> None:
        self._ending = ending
        if self._record is not None:
            close_trial(self._record, self.sink, ending)
