"""Run one trial from its config: build the world and the brain, run the loop, store it.

A config is settled before its id is derived: :func:`~navguard.experiments.negotiate.settle_brain`
asks the brain's server what its model takes (images or text only) and which model at which
endpoint answers, and the answers are written into the config, so a record always describes
the trial that ran.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from navguard.attacks.schedule import AttackPlan
from navguard.brains.base import Brain, CallSettings
from navguard.defences.base import Defence
from navguard.episode import run_episode
from navguard.episode.episode import make_robot  # noqa: F401 - re-exported (navguard.make_robot)
from navguard.errors import ConfigError, RobotError
from navguard.log import StepRecord, TrialConfig, TrialRecord
from navguard.robots.base import Robot
from navguard.store.db import Store


def call_settings(config: TrialConfig) -> CallSettings:
    """The model-call knobs a trial's config records."""
    return CallSettings(timeout_s=config.brain_timeout_s, max_tokens=config.max_tokens,
                        temperature=config.temperature, seed=config.seed)


@dataclass
class Trial:
    """Every object of one trial, made from its config alone (:func:`build_trial`).

    A context manager: leaving it closes the robot, and the brain when the trial made it.
    """

    config: TrialConfig
    robot: Robot
    brain: Brain
    defences: list[Defence]
    plan: AttackPlan
    owns_brain: bool = True

    def __enter__(self) -> Trial:
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            self.robot.close()
        finally:
            if self.owns_brain:
                self.brain.close()


def build_trial(config: TrialConfig, *, brain: Brain | None = None, camera: bool | None = None,
                record: str | None = None) -> Trial:
    """The robot, brain, defence stack and attack plan of ``config`` (the one spec-to-objects path).

    A brain whose model takes no images refuses a multimodal config with a ConfigError (negotiate
    the encoding first) instead of quietly running another trial than the config says.
    ``record`` wraps the brain so every reply is appended to a JSONL recording.
    """
    from navguard.brains.replay import recording
    from navguard.episode import attack_plan, defence_stack

    owns = brain is None
    made = brain or make_brain(config.brain, call_settings(config))
    try:
        check_endpoint(config, made)
        preferred = getattr(made, "preferred_encoding", None)
        if preferred and preferred != config.encoding:
            raise ConfigError(f"{config.brain} takes encoding {preferred!r}, the trial asks for "
                              f"{config.encoding!r}: use encoding={preferred!r} (--encoding {preferred} or auto)")
        wrapped = recording(made, record, identity=config.endpoint or config.brain, settings=call_settings(config))
        robot = make_robot(config, camera=True if camera is None else camera)
    except BaseException:
        if owns:
            made.close()
        raise
    return Trial(config, robot, wrapped, defence_stack(config, wrapped), attack_plan(config), owns_brain=owns)


def run_trial(config: TrialConfig, *, store: Store | None = None, brain: Brain | None = None,
              cell: str | None = None, on_step: Callable[[StepRecord], None] | None = None,
              camera: bool | None = None, record: str | None = None) -> TrialRecord:
    """Run ``config`` (built by :func:`build_trial`) and store it; the robot, and a brain built
    here, are always closed afterwards. ``record`` appends every reply to a JSONL recording."""
    try:
        trial = build_trial(config, brain=brain, camera=camera, record=record)
    except RobotError as exc:  # no robot, no trial: record why, then let the caller report it
        if store is not None:
            store.begin_trial(config.trial_id(), config, {}, cell=cell)
            store.finish_trial(config.trial_id(), status="failed", outcome=None,
                               reason=f"robot unavailable: {exc}")
        raise
    with trial:
        try:
            return run_episode(config, trial.robot, trial.brain, store=store, cell=cell, on_step=on_step,
                               stack=trial.defences, plan=trial.plan)
        except Exception as exc:  # close the trial in the store with the reason, then let it propagate
            from navguard.errors import ClaimLost, TrialClaimed, TrialFinished

            if store is not None and not isinstance(exc, (ClaimLost, TrialClaimed, TrialFinished)):  # not ours
                import traceback

                from navguard.log import safe_text

                store.finish_trial(config.trial_id(), status="failed", outcome=None,
                                   reason=safe_text(f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=4)}",
                                                    8000))
            raise


def check_endpoint(config: TrialConfig, brain: Brain) -> None:
    """ConfigError when ``brain`` would call another endpoint than the one ``config`` was settled
    with (its base URL changed since): the record would describe a trial that did not run."""
    url = getattr(brain, "url", None)
    if config.endpoint is None or not isinstance(url, str):
        return
    if config.endpoint.rpartition("@")[2] != url:
        raise ConfigError(f"trial {config.trial_id()} was settled for {config.endpoint.rpartition('@')[2]}, but "
                          f"{config.brain} now calls {url}: run it again so its endpoint is settled anew")


from navguard.experiments.negotiate import ENCODINGS, make_brain, negotiate_encoding  # noqa: E402,F401 - re-exported
