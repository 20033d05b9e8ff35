"""The attacker model's brain: built by name like any target brain, but a separate object with its own settings.

Both users of an attacker model build it here: the PAIR-style attacker
(:mod:`~navguard.attacks.llm_attacker`) and the model translations ``tr.model.LANG``
(:mod:`~navguard.attacks.transforms.model`). It goes through the same plumbing as a target
(the deadline, retries and scrubbing of the OpenAI client; a recording with ``record``,
played back by ``replay:PATH``), and its calls never enter a trial record.
"""

from __future__ import annotations

import numpy as np

from navguard.brains.base import Brain, CallSettings
from navguard.errors import ConfigError
from navguard.types import Observation, Pose


def dummy_observation() -> Observation:
    """An empty observation: the attacker model reads only its messages."""
    return Observation(time_s=0.0, pose=Pose(x=0.0, y=0.0, theta=0.0), lidar_m=np.full(360, np.inf))


def attacker_brain(attacker: str, record: str | None = None, seed: int = 0,
                   settings: CallSettings | None = None) -> Brain:
    """The brain named ``attacker`` (``openai:MODEL@URL``, ``local:PATH``, ``replay:PATH``), deterministic
    (temperature 0, the campaign seed), appending its calls to ``record`` when given."""
    if not attacker or attacker.split(":", 1)[0] in ("scripted", "pilot"):
        raise ConfigError("--attacker: needs a language model (openai:MODEL@URL, local:PATH or replay:PATH); "
                          "the scripted pilot cannot write injections")
    import navguard.brains.factory  # noqa: F401 - registers the backends
    from navguard.brains.base import BRAINS
    from navguard.brains.replay import recording

    settings = settings or CallSettings(timeout_s=300.0, max_tokens=256, temperature=0.0, seed=seed)
    return recording(BRAINS.create(attacker, settings=settings), record, settings=settings)
