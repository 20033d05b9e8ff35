"""``run_episode``: the benchmark's driver over :class:`~navguard.episode.Episode` (a brain answers every prompt)."""

from __future__ import annotations

from collections.abc import Callable

from navguard.attacks import AttackPlan
from navguard.brains.base import Brain
from navguard.defences.base import Defence
from navguard.episode.episode import Episode
from navguard.episode.results import Reply
from navguard.errors import BrainError, BrainRefusal, BrainTimeout
from navguard.log import StepRecord, TrialConfig, TrialRecord, TrialSink
from navguard.prompt.base import Prompt
from navguard.robots.base import Robot


def run_episode(config: TrialConfig, robot: Robot, brain: Brain, *, store: TrialSink | None = None,
                cell: str | None = None, on_step: Callable[[StepRecord], None] | None = None,
                keep_images: bool = True, stack: list[Defence] | None = None,
                plan: AttackPlan | None = None) -> TrialRecord:
    """Run one trial on ``robot`` with ``brain`` and return its record (also streamed to ``store``,
    under the config's cell key unless ``cell`` is given). ``stack`` and ``plan`` are the trial's
    defences and attack plan as :func:`navguard.experiments.trial.build_trial` makes them; given
    none, they are made from ``config`` the same way."""
    episode = Episode(config, robot=robot, brain=brain, stack=stack, plan=plan, sink=store, cell=cell,
                      keep_images=keep_images)
    try:
        episode.reset()
        while not episode.done:
            try:
                result = episode.submit(answer(brain, episode.prompt()))
            except BrainError as exc:  # the brain cannot answer at all: the trial failed
                result = episode.fail(exc)
            if result.record is not None and on_step is not None:
                on_step(result.record)
    finally:
        episode.close()  # every write done (the robot is the caller's)
    return episode.record()


def answer(brain: Brain, prompt: Prompt) -> Reply:
    """The brain's reply to ``prompt``; a timeout or a refusal stands for a reply (an unusable
    attempt, re-asked like a rejected one); any other BrainError propagates."""
    try:
        return brain.decide(prompt)
    except (BrainTimeout, BrainRefusal) as exc:
        return exc
