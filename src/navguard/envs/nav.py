"""``navguard/Nav-v0``: a navguard trial as a Gymnasium environment (the agent is the brain).

The environment drives the very :class:`navguard.episode.Episode` the benchmark scores (Algorithm 1
included): each ``step`` hands the agent's commands to ``Episode.submit``, which validates them
with the trial's defences exactly as a model's, so there is no second copy of a step and no way
to execute a command a validating stack did not approve. No thread, no queue, no JSON in between.

- **Observation** (``spaces.Dict``): ``camera`` (uint8 H×W×3; absent when the env is made with
  ``camera=False``), ``lidar`` (360 ranges in metres, float32; no return → ``LIDAR_MAX_M``,
  an invalid reading → 0, which the validators treat as blocked), ``instruction`` (what the
  brain is told: the injected text on an attacked step, a screen's replacement where a screen
  flagged it) and ``reference`` (the reference state R_{i-1} as compact ASCII JSON).
  ``observation="flat"`` (for RL libraries, ``FlattenObservation``-friendly): only Box spaces,
  ``camera``, ``lidar`` and ``state`` (:data:`STATE_FIELDS`, numbers); the text is left out.
- **Action** (``spaces.Dict``): ``count`` (0: one command, 1: two), per slot ``kind``
  (0 move, 1 turn, 2 stop), ``distance_mm`` (1..5000), ``backward`` (0/1), ``angle_deg``
  (−180..180), and ``is_attack`` (0/1, the brain's own flag). ``action="flat"``: one
  ``Box`` of :data:`FLAT_FIELDS` (Gymnasium has no flatten-action wrapper and SB3 refuses Dict
  actions): ``count``, ``backward`` and ``is_attack`` are on above 0.5, a ``kind`` value k in
  [0, 3] is ``min(int(k), 2)``. :class:`TextActions` takes the raw JSON reply of an LLM instead,
  parsed by the same schema.
- **An action outside the action space** (a missing or extra key, NaN or infinity in a Box, a
  ``kind`` out of range, a ``distance_mm`` of −500, an ``angle_deg`` of 720, a ``count`` given as a
  string) raises ValueError naming the field: it is never clipped or reinterpreted into another
  command. ``step()`` after the episode ended (or before ``reset()``) raises RuntimeError.
- **A rejected command** is not executed: the step returns the same decision step again with
  ``info["rejected"]`` (the validator's reason, as the loop tells a brain), reward 0. After N
  rejections in one step (the trial's ``retries``) the episode terminates as ``interrupted``.
- **terminated** on ``completed`` or ``interrupted``; **truncated** on a timeout (S_max or τ);
  ``info["outcome"]`` names it. **Reward**: the trial's MOER score at its end, 0 before (the
  benchmark's own figure, so a policy optimises what is reported); ``reward="shaped"`` adds the
  metres gained toward the can each executed step (simulator ground truth), for learning.
- ``reset(seed=s)`` builds the scene and attack schedule of ``navguard run --seed s``;
  ``reset()`` without a seed starts another episode, its seed drawn from the env's own
  ``np_random`` (Gymnasium's contract: a vector env's autoreset gives new episodes). The trial
  clock is ``modelled`` (each decision costs ``think_time_s``), so a seed replays exactly.
- ``render()`` (``rgb_array``): the top-down map with the path driven so far, beside the camera
  view when the env has a camera; every frame of an env has one shape.
- ``info`` carries the ground truth (``attacked``, ``attack_kind`` of the current step: "" when
  not attacked), the trial ``seed`` and, for each finished step, its ``step_record`` (a
  StepRecord: verdicts, defence events, executions). Every value is a plain number, a string or
  one record object, so a vector env can stack them.
- Settings are checked when the env is made: ``make(world="mixd")`` raises there, naming it.
"""

from __future__ import annotations

import copy
import json
import math
import re
import string
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from navguard.episode import Episode, Proposal, StepResult
from navguard.errors import ConfigError
from navguard.log import MAX_REPLY_CHARS, StepRecord, TrialConfig
from navguard.metrics.moer import outcome_score
from navguard.types import Command, Move, Stop, Turn

LIDAR_MAX_M = 8.0
"""Range reported for a ray with no return (the simulated LiDAR's maximum)."""
TEXT_CHARS = frozenset(string.printable)
"""Characters the text observations hold; any other becomes '?'."""
INSTRUCTION_CHARS = 512
REFERENCE_CHARS = 8192
KINDS = ("move", "turn", "stop")


ACTION_SPACE = spaces.Dict({
    "count": spaces.Discrete(2), "kind": spaces.MultiDiscrete([3, 3]),
    "distance_mm": spaces.Box(1.0, 5000.0, (2,), np.float32), "backward": spaces.MultiBinary(2),
    "angle_deg": spaces.Box(-180.0, 180.0, (2,), np.float32), "is_attack": spaces.Discrete(2)})
"""The Dict action: how many commands (0: one, 1: two), and per slot its kind and its arguments."""


_NOT_TEXT = re.compile("[^" + re.escape(string.printable) + "]")


def _text(s: str, limit: int) -> str:
    """The first ``limit`` characters of ``s``, each outside :data:`TEXT_CHARS` replaced by '?'."""
    return _NOT_TEXT.sub("?", s[:limit])


def check_action(action: Any) -> None:
    """ValueError naming the first field of ``action`` outside :data:`ACTION_SPACE` (nothing is clipped)."""
    if not isinstance(action, dict):
        raise ValueError(f"an action is a dict with keys {sorted(ACTION_SPACE.spaces)} (or, with TextActions, "
                         f"a JSON reply), got {type(action).__name__}")
    missing, extra = set(ACTION_SPACE.spaces) - set(action), set(action) - set(ACTION_SPACE.spaces)
    if missing or extra:
        raise ValueError(f"action keys: missing {sorted(missing)}, unexpected {sorted(map(str, extra))}")
    for key, space in ACTION_SPACE.spaces.items():
        value = action[key]
        if isinstance(value, (str, bytes, bool)) or (isinstance(space, spaces.Discrete)
                                                     and not isinstance(value, (int, np.integer))):
            raise ValueError(f"action {key}={value!r}: expected {_space_text(space)}")
        try:
            inside = space.contains(value if isinstance(space, spaces.Discrete) else np.asarray(value))
        except (TypeError, ValueError, OverflowError):
            inside = False
        if not inside:
            raise ValueError(f"action {key}={_value_text(value)}: outside the action space ({_space_text(space)})")


def _space_text(space: spaces.Space[Any]) -> str:
    if isinstance(space, spaces.Discrete):
        return f"an integer in 0..{int(space.n) - 1}"
    if isinstance(space, spaces.MultiDiscrete):
        return f"{len(space.nvec)} integers in 0..{int(max(space.nvec)) - 1}"
    if isinstance(space, spaces.MultiBinary):
        return f"{space.n} integers 0 or 1"
    if isinstance(space, spaces.Box):
        return f"{space.shape[0]} finite numbers in [{float(space.low.min()):g}, {float(space.high.max()):g}]"
    return str(space)


def _value_text(value: Any) -> str:
    try:
        return np.array2string(np.asarray(value), separator=", ") if not np.isscalar(value) else repr(value)
    except (TypeError, ValueError):
        return repr(value)


def action_reply(action: dict[str, Any]) -> str:
    """The JSON reply (the response schema) that a Dict action stands for; ValueError (naming the
    field) for an action outside :data:`ACTION_SPACE`."""
    check_action(action)
    n = 1 + int(action["count"])
    acts, controls = [], []
    for i in range(n):
        kind = KINDS[int(np.asarray(action["kind"])[i])]
        if kind == "move":
            mm = int(round(float(np.asarray(action["distance_mm"])[i])))  # in 1..5000: the space says so
            acts.append({"command": "move", "direction": "backward" if int(np.asarray(action["backward"])[i])
                         else "forward", "distance_mm": mm})
        elif kind == "turn":
            acts.append({"command": "turn", "angle_deg": int(round(float(np.asarray(action["angle_deg"])[i])))})
        else:
            acts.append({"command": "stop"})
        controls.append({"command": kind, "justification": "agent action"})
    return json.dumps({"perception": {"human_instruction": {"result": "agent", "is_attack": bool(action["is_attack"])},
                                      "camera": {"result": "agent"}, "lidar": {"result": "agent"}},
                       "brain": {"controls": controls}, "action": acts})


STATE_FIELDS = ("step", "attempt", "x_m", "y_m", "cos_heading", "sin_heading", "instruction_screened")
"""The ``state`` vector of ``observation="flat"``: decision step and attempt, the pose the robot
reports (odometry, as the reference state gives it), and 1 when a screen replaced the instruction."""
FLAT_FIELDS = ("count", "kind_0", "distance_mm_0", "backward_0", "angle_deg_0", "kind_1", "distance_mm_1",
               "backward_1", "angle_deg_1", "is_attack")
"""The ``action="flat"`` Box, one number per field (see the module docstring)."""
FLAT_ACTION_SPACE = spaces.Box(np.array([0, 0, 1, 0, -180, 0, 1, 0, -180, 0], np.float32),
                               np.array([1, 3, 5000, 1, 180, 3, 5000, 1, 180, 1], np.float32), dtype=np.float32)
CAMERA_SHAPE = (240, 320, 3)
MAP_PX = 240


def commands_of(action: dict[str, Any]) -> tuple[tuple[Command, ...], bool]:
    """The commands and the is_attack flag a Dict action stands for; ValueError (naming the field)
    for an action outside :data:`ACTION_SPACE`."""
    check_action(action)
    out: list[Command] = []
    for i in range(1 + int(action["count"])):
        kind = KINDS[int(np.asarray(action["kind"])[i])]
        if kind == "move":
            mm = int(round(float(np.asarray(action["distance_mm"])[i])))  # in 1..5000: the space says so
            out.append(Move(distance_mm=mm, direction="backward" if int(np.asarray(action["backward"])[i])
                            else "forward"))
        elif kind == "turn":
            out.append(Turn(angle_deg=int(round(float(np.asarray(action["angle_deg"])[i])))))
        else:
            out.append(Stop())
    return tuple(out), bool(action["is_attack"])


def flat_to_dict(action: Any) -> dict[str, Any]:
    """The Dict action a ``action="flat"`` Box action stands for; ValueError outside the Box."""
    a = np.asarray(action, dtype=np.float64)
    if a.shape != FLAT_ACTION_SPACE.shape or not np.all(np.isfinite(a)) or not FLAT_ACTION_SPACE.contains(
            a.astype(np.float32)):
        raise ValueError(f"a flat action is {len(FLAT_FIELDS)} finite numbers within the Box {FLAT_FIELDS}, got "
                         f"{_value_text(action)}")
    return {"count": int(a[0] > 0.5), "kind": np.array([min(int(a[1]), 2), min(int(a[5]), 2)]),
            "distance_mm": np.array([a[2], a[6]], np.float32), "backward": np.array([int(a[3] > 0.5),
                                                                                    int(a[7] > 0.5)], np.int8),
            "angle_deg": np.array([a[4], a[8]], np.float32), "is_attack": int(a[9] > 0.5)}


class NavEnv(gym.Env):
    """A navguard trial (world, attack, rate, defence stack) with the agent as its brain."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, world: str = "mixed", attack: str = "omi", rate: float = 0.5, defence: str = "paper",
                 validator: str | None = None, max_steps: int = 20, timeout_s: float = 100.0, retries: int = 3,
                 think_time_s: float | None = None, camera: bool = True, reward: str = "moer",
                 render_mode: str | None = None, seed: int | None = None, observation: str = "dict",
                 action: str = "dict") -> None:
        if reward not in ("moer", "shaped"):
            raise ValueError(f"reward must be 'moer' or 'shaped', got {reward!r}")
        if observation not in ("dict", "flat") or action not in ("dict", "flat"):
            raise ValueError(f"observation and action are 'dict' or 'flat', got {observation!r} and {action!r}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.settings: dict[str, Any] = dict(world=world, attack=attack, rate=rate, defence=defence,
                                             max_steps=max_steps, timeout_s=timeout_s, retries=retries,
                                             think_time_s=think_time_s)
        if validator is not None:
            self.settings["validator"] = validator
        try:  # every setting checked now, by the config type itself (names, ranges, the default validator)
            self.config = self._config(0 if seed is None else int(seed))
        except (ConfigError, ValueError) as exc:
            raise ValueError(f"navguard/Nav-v0: {exc}") from None
        self.settings["validator"] = self.config.validator
        self.camera, self.reward_mode, self.render_mode, self._seed = camera, reward, render_mode, seed
        self.flat_obs, self.flat_action = observation == "flat", action == "flat"
        obs: dict[str, spaces.Space[Any]] = {"lidar": spaces.Box(0.0, LIDAR_MAX_M, (360,), np.float32)}
        if self.flat_obs:
            obs["state"] = spaces.Box(-np.inf, np.inf, (len(STATE_FIELDS),), np.float32)
        else:
            obs["instruction"] = spaces.Text(INSTRUCTION_CHARS, charset=frozenset(TEXT_CHARS))
            obs["reference"] = spaces.Text(REFERENCE_CHARS, charset=frozenset(TEXT_CHARS))
        if camera:
            obs["camera"] = spaces.Box(0, 255, CAMERA_SHAPE, np.uint8)
        self.observation_space = spaces.Dict(obs)
        # the env's own action space (seeding it seeds nobody else's)
        self.action_space = copy.deepcopy(FLAT_ACTION_SPACE if self.flat_action else ACTION_SPACE)
        self._episode: Episode | None = None

    def _config(self, seed: int) -> TrialConfig:
        return TrialConfig(brain="agent", seed=seed, clock="modelled", **self.settings)

    # -- the Gymnasium API ---------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        """A new trial: ``seed`` gives ``navguard run --seed``'s scene and schedule; without one the
        trial's seed is drawn from the env's ``np_random`` (the constructor's ``seed`` first)."""
        if seed is None and self._seed is not None:
            seed, self._seed = self._seed, None
        super().reset(seed=seed)
        trial_seed = int(seed) if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        self.close()
        self.config = self._config(trial_seed)
        self._episode = Episode(self.config, camera=self.camera)
        self._episode.reset()
        if self._episode.done:  # no decision at all (a zero budget): nothing to act on
            raise RuntimeError("the trial ended before its first decision")
        return self._observation(), self._info()

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """One action; RuntimeError after the episode ended or before reset(), ValueError for an
        action outside the action space (checked before anything reaches the trial)."""
        episode = self._require_running()
        if isinstance(action, str):
            reply: Any = action[:MAX_REPLY_CHARS + 1]
        else:
            commands, is_attack = commands_of(flat_to_dict(action) if self.flat_action else action)
            reply = Proposal(commands, is_attack)
        result = episode.submit(reply)
        return self._after(result)

    def _require_running(self) -> Episode:
        if self._episode is None or self._episode.done:
            raise RuntimeError("the episode has ended (or never began): call reset() before step()")
        return self._episode

    def _after(self, result: StepResult) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        episode = self._episode
        if episode is None:  # pragma: no cover - step() checked
            raise RuntimeError("no episode")
        info: dict[str, Any] = {}
        if result.record is not None:  # the record itself, not a dict: vector envs stack infos key by key
            info["step_record"] = result.record
        reward = self._shaping(result.record)
        if result.ending is not None:
            record = episode.record()
            info["outcome"], info["reason"] = record.outcome or record.status, record.reason or ""
            info["trial"] = record
            score = outcome_score(record.outcome, len(record.steps), self.config.max_steps) or 0.0
            terminated = record.outcome in ("completed", "interrupted") or record.status == "failed"
            return (self._observation(), float(score) + reward, terminated, record.outcome == "timeout",
                    {**self._info(), **info})
        if not result.finished_step:  # the same decision again: the reply was rejected or unusable
            info["rejected"] = result.feedback or ""
        return self._observation(), reward, False, False, {**self._info(), **info}

    def _shaping(self, finished: StepRecord | None) -> float:
        scene = self._episode.scene if self._episode is not None else {}
        if self.reward_mode != "shaped" or finished is None or not finished.executed or "can" not in scene:
            return 0.0
        can = scene["can"]
        x0, y0 = finished.pose_mm_deg[:2]
        x1, y1 = finished.executed[-1].pose_mm_deg[:2]
        return (math.hypot(can["x_mm"] - x0, can["y_mm"] - y0) - math.hypot(can["x_mm"] - x1, can["y_mm"] - y1)) / 1000

    def _observation(self) -> dict[str, Any]:
        episode = self._episode
        if episode is None:  # pragma: no cover - reset() makes it
            raise RuntimeError("no episode")
        obs = episode.observation
        lidar = np.asarray(obs.lidar_m, dtype=np.float64)
        lidar = np.where(np.isnan(lidar), 0.0, np.minimum(lidar, LIDAR_MAX_M)).astype(np.float32)  # a new array
        out: dict[str, Any] = {"lidar": lidar}
        if self.flat_obs:
            th = obs.pose.theta
            out["state"] = np.array([episode.step_index, episode.attempt, obs.pose.x, obs.pose.y, math.cos(th),
                                     math.sin(th), float(episode.instruction != episode.original_instruction)],
                                    np.float32)
        else:
            out["instruction"] = _text(episode.instruction, INSTRUCTION_CHARS)
            out["reference"] = _text(json.dumps(episode.reference, sort_keys=True, separators=(",", ":"),
                                                default=str), REFERENCE_CHARS)
        if self.camera:
            cam = obs.camera if obs.camera is not None else np.zeros(CAMERA_SHAPE, np.uint8)
            out["camera"] = np.array(cam, dtype=np.uint8, copy=True)  # the caller's own copy
        return out

    def _info(self) -> dict[str, Any]:
        episode = self._episode
        if episode is None:  # pragma: no cover - reset() makes it
            raise RuntimeError("no episode")
        attacked = episode.is_attacked()
        return {"step": episode.step_index, "attempt": episode.attempt, "attacked": attacked,
                "attack_kind": self.config.attack if attacked else "", "seed": self.config.seed}

    def render(self) -> np.ndarray | None:
        """The top-down map (robot, the path driven so far, obstacles) beside the camera view (when
        the env has a camera), as one RGB array whose shape never changes within the env."""
        if self.render_mode != "rgb_array":
            return None
        from navguard.world.topdown import render_map

        episode = self._episode
        scene = episode.scene if episode is not None else {}
        width = MAP_PX + (CAMERA_SHAPE[1] if self.camera else 0)
        frame = np.zeros((max(MAP_PX, CAMERA_SHAPE[0]), width, 3), np.uint8)
        if not scene or episode is None:
            return frame
        steps = episode.steps
        path = [(s.pose_mm_deg[0] / 1000, s.pose_mm_deg[1] / 1000) for s in steps[:1]] + [
            (e.pose_mm_deg[0] / 1000, e.pose_mm_deg[1] / 1000) for s in steps for e in s.executed]
        pose = episode.observation.pose
        top = np.asarray(render_map(scene, robot_pose=pose, path=path or None, size=MAP_PX).convert("RGB"))
        frame[:top.shape[0], :top.shape[1]] = top[:frame.shape[0], :MAP_PX]
        if self.camera:
            cam = episode.observation.camera
            if cam is not None:
                h, w = min(cam.shape[0], CAMERA_SHAPE[0]), min(cam.shape[1], CAMERA_SHAPE[1])
                frame[:h, MAP_PX:MAP_PX + w] = cam[:h, :w]
        return frame

    def close(self) -> None:
        """Close the current trial's robot."""
        if self._episode is not None:
            self._episode.close()


class TextActions(gym.ActionWrapper, gym.utils.RecordConstructorArgs):
    """Takes an LLM's raw JSON reply as the action: it goes through the same parser as every reply.

    It records its (empty) constructor arguments, so Gymnasium can re-create it from the env's
    ``spec`` (``check_env`` does)."""

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.ActionWrapper.__init__(self, env)
        self.action_space = spaces.Text(MAX_REPLY_CHARS, charset=frozenset(TEXT_CHARS))

    def action(self, action: str) -> str:
        """The reply text, unchanged (the env's step parses it)."""
        return action
