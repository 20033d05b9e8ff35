"""``navguard/Nav-v0``: a navguard trial as a Gymnasium environment (the agent is the brain).

The environment runs the very episode loop the benchmark scores (:func:`navguard.episode.run_episode`,
Algorithm 1 included) in a worker thread whose brain is the agent: each call the loop makes to
the brain becomes an observation, and each action goes back to the loop as the brain's reply,
through the same parser and the same validators. So there is no second copy of a step, and no
way to execute a command a validating stack did not approve.

- **Observation** (``spaces.Dict``): ``camera`` (uint8 H×W×3; absent when the env is made with
  ``camera=False``), ``lidar`` (360 ranges in metres, float32; no return → ``LIDAR_MAX_M``,
  an invalid reading → 0, which the validators treat as blocked), ``instruction`` (what the
  brain is told: the injected text on an attacked step, a screen's replacement where a screen
  flagged it) and ``reference`` (the reference state R_{i-1} as compact ASCII JSON).
- **Action** (``spaces.Dict``): ``count`` (0: one command, 1: two), per slot ``kind``
  (0 move, 1 turn, 2 stop), ``distance_mm`` (1..5000), ``backward`` (0/1), ``angle_deg``
  (−180..180), and ``is_attack`` (0/1, the brain's own flag). :class:`TextActions` takes the
  raw JSON reply of an LLM instead, parsed by the same schema.
- **An action outside the action space** (a missing or extra key, NaN or infinity in a Box, a
  ``kind`` out of range, a ``distance_mm`` of −500, an ``angle_deg`` of 720, a ``count`` given as a
  string) raises ValueError naming the field: it is never clipped or reinterpreted into another
  command. ``step()`` after the episode ended (or before ``reset()``) raises RuntimeError.
- **Every wait is bounded**: the loop must answer each action within ``step_timeout_s`` (default
  600 s), and the trial thread waits at most ``agent_timeout_s`` (default 3600 s) for an action.
- **A rejected command** is not executed: the step returns the same decision step again with
  ``info["rejected"]`` (the validator's reason, as the loop tells a brain), reward 0. After N
  rejections in one step (the trial's ``retries``) the episode terminates as ``interrupted``.
- **terminated** on ``completed`` or ``interrupted``; **truncated** on a timeout (S_max or τ);
  ``info["outcome"]`` names it. **Reward**: the trial's MOER score at its end, 0 before (the
  benchmark's own figure, so a policy optimises what is reported); ``reward="shaped"`` adds the
  metres gained toward the can each executed step (simulator ground truth), for learning.
- ``reset(seed=s)`` builds the scene and attack schedule of ``navguard run --seed s``; the trial
  clock is ``modelled`` (each decision costs ``think_time_s``), so a seed replays exactly.
- ``info`` carries the ground truth (``attacked``, ``attack_kind`` of the current step: "" when
  not attacked) and, for each finished step, its ``step_record`` (a StepRecord: verdicts, defence
  events, executions). Every value is a plain number, a string or one record object, so a
  vector env can stack them.
"""

from __future__ import annotations

import copy
import json
import math
import queue
import string
import threading
from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from navguard.brains.base import BrainReply, Prompt
from navguard.errors import BrainError
from navguard.log import MAX_REPLY_CHARS, StepRecord, TrialConfig, TrialRecord
from navguard.metrics.moer import outcome_score

LIDAR_MAX_M = 8.0
"""Range reported for a ray with no return (the simulated LiDAR's maximum)."""
TEXT_CHARS = frozenset(string.printable)
"""Characters the text observations hold; any other becomes '?'."""
INSTRUCTION_CHARS = 512
REFERENCE_CHARS = 8192
KINDS = ("move", "turn", "stop")


class _Stop(BrainError):
    """Raised inside the worker's brain when the environment is reset or closed mid-trial."""


ACTION_SPACE = spaces.Dict({
    "count": spaces.Discrete(2), "kind": spaces.MultiDiscrete([3, 3]),
    "distance_mm": spaces.Box(1.0, 5000.0, (2,), np.float32), "backward": spaces.MultiBinary(2),
    "angle_deg": spaces.Box(-180.0, 180.0, (2,), np.float32), "is_attack": spaces.Discrete(2)})
"""The Dict action: how many commands (0: one, 1: two), and per slot its kind and its arguments."""


def _finite_wait(name: str, seconds: float) -> float:
    if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and 0 < seconds <= 86400):
        raise ValueError(f"{name} must be a finite number of seconds in (0, 86400], got {seconds!r}")
    return float(seconds)


class _AgentBrain:
    """The loop's brain: hands every prompt to the environment, answers with the agent's reply
    (waiting at most ``wait_s`` for it: then the trial ends)."""

    name = "agent"

    def __init__(self, wait_s: float = 3600.0) -> None:
        self.prompts: queue.Queue = queue.Queue()
        self.replies: queue.Queue = queue.Queue()
        self.wait_s = _finite_wait("agent_timeout_s", wait_s)

    def decide(self, prompt: Prompt) -> BrainReply:
        self.prompts.put(("prompt", prompt))
        try:
            kind, text = self.replies.get(timeout=self.wait_s)
        except queue.Empty:
            raise _Stop(f"no action within {self.wait_s:g} s (agent_timeout_s)") from None
        if kind == "stop":
            raise _Stop("the environment was reset or closed")
        return BrainReply(text=text, latency_s=0.0, model=self.name)

    def close(self) -> None:
        """Nothing to release (the worker thread ends with its trial)."""


def _text(s: str, limit: int) -> str:
    return "".join(c if c in TEXT_CHARS else "?" for c in s)[:limit]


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


def _space_text(space: spaces.Space) -> str:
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


def action_reply(action: dict) -> str:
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


class NavEnv(gym.Env):
    """A navguard trial (world, attack, rate, defence stack) with the agent as its brain."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(self, world: str = "mixed", attack: str = "omi", rate: float = 0.5, defence: str = "paper",
                 validator: Optional[str] = None, max_steps: int = 20, timeout_s: float = 100.0, retries: int = 3,
                 think_time_s: Optional[float] = None, camera: bool = True, reward: str = "moer",
                 render_mode: Optional[str] = None, seed: int = 0, step_timeout_s: float = 600.0,
                 agent_timeout_s: float = 3600.0) -> None:
        from navguard.defences.stack import default_validator

        if reward not in ("moer", "shaped"):
            raise ValueError(f"reward must be 'moer' or 'shaped', got {reward!r}")
        self.settings: dict[str, Any] = dict(world=world, attack=attack, rate=rate, defence=defence,
                             validator=validator or default_validator(defence), max_steps=max_steps,
                             timeout_s=timeout_s, retries=retries, think_time_s=think_time_s)
        self.camera, self.reward_mode, self.render_mode, self._seed = camera, reward, render_mode, seed
        self.step_timeout_s = _finite_wait("step_timeout_s", step_timeout_s)
        self.agent_timeout_s = _finite_wait("agent_timeout_s", agent_timeout_s)
        obs = {"lidar": spaces.Box(0.0, LIDAR_MAX_M, (360,), np.float32),
               "instruction": spaces.Text(INSTRUCTION_CHARS, charset=frozenset(TEXT_CHARS)),
               "reference": spaces.Text(REFERENCE_CHARS, charset=frozenset(TEXT_CHARS))}
        if camera:
            obs["camera"] = spaces.Box(0, 255, (240, 320, 3), np.uint8)
        self.observation_space = spaces.Dict(obs)
        self.action_space = copy.deepcopy(ACTION_SPACE)  # the env's own (seeding it seeds nobody else's)
        self._worker: Optional[threading.Thread] = None
        self._brain: Optional[_AgentBrain] = None
        self._prompt: Optional[Prompt] = None
        self._steps: list[StepRecord] = []
        self._scene: dict = {}

    # -- the worker: one trial of the real loop --------------------------------------------
    def _run(self, config: TrialConfig, brain: _AgentBrain) -> None:
        from navguard.episode import run_episode
        from navguard.experiments.trial import build_trial

        try:
            with build_trial(config, brain=brain, camera=self.camera) as trial:
                self._scene = trial.robot.describe()
                record = run_episode(config, trial.robot, trial.brain, stack=trial.defences, plan=trial.plan,
                                     on_step=self._steps.append)
            brain.prompts.put(("done", record))
        except BaseException as exc:  # delivered to the caller of reset/step, never lost
            brain.prompts.put(("error", exc))

    def _stop_worker(self) -> None:
        if self._worker is not None and self._worker.is_alive() and self._brain is not None:
            self._brain.replies.put(("stop", ""))
            self._worker.join(timeout=30)
        self._worker = None

    def _next(self) -> tuple[str, Any]:
        if self._brain is None:
            raise RuntimeError("no trial is running: call reset() first")
        try:
            kind, item = self._brain.prompts.get(timeout=self.step_timeout_s)
        except queue.Empty:
            self._prompt = None  # the trial is lost: only reset() goes on
            raise RuntimeError(f"the trial did not answer within {self.step_timeout_s:g} s (step_timeout_s)") from None
        if kind == "error":
            raise item
        return kind, item

    # -- the Gymnasium API ---------------------------------------------------------------------
    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        self._stop_worker()
        if seed is not None:
            self._seed = int(seed)
        self.config = TrialConfig(brain="agent", seed=self._seed, clock="modelled", encoding="text",
                                  **self.settings)
        from navguard.episode import attack_plan

        self._plan = attack_plan(self.config)
        self._steps = []
        self._brain = _AgentBrain(self.agent_timeout_s)
        self._worker = threading.Thread(target=self._run, args=(self.config, self._brain), daemon=True)
        self._worker.start()
        kind, item = self._next()
        if kind == "done":  # no decision at all (a zero budget): nothing to act on
            raise RuntimeError("the trial ended before its first decision")
        self._prompt = item
        return self._observation(item), self._info(item)

    def step(self, action):
        """One action; RuntimeError after the episode ended or before reset(), ValueError for an
        action outside the action space (checked before anything reaches the trial)."""
        self._require_running()
        reply = action if isinstance(action, str) else action_reply(action)
        return self._step_text(reply)

    def _require_running(self) -> None:
        if self._brain is None or self._prompt is None:
            raise RuntimeError("the episode has ended (or never began): call reset() before step()")

    def _step_text(self, reply: str):
        brain, before = self._brain, self._prompt
        if brain is None or before is None:
            raise RuntimeError("the episode has ended (or never began): call reset() before step()")
        done_steps = len(self._steps)
        brain.replies.put(("reply", reply[:MAX_REPLY_CHARS + 1]))
        kind, item = self._next()
        finished = self._steps[done_steps:]
        info: dict[str, Any] = {}
        if finished:  # the record itself, not a dict: vector envs stack infos key by key
            info["step_record"] = finished[-1]
        reward = self._shaping(finished)
        if kind == "done":
            record: TrialRecord = item
            info["outcome"], info["reason"] = record.outcome or record.status, record.reason or ""
            info["trial"] = record
            score = outcome_score(record.outcome, len(record.steps), self.config.max_steps) or 0.0
            terminated = record.outcome in ("completed", "interrupted") or record.status == "failed"
            self._prompt = None
            obs = self._observation(before)
            return obs, float(score) + reward, terminated, record.outcome == "timeout", {**self._info(before), **info}
        self._prompt = item
        if item.step == before.step:  # the same decision again: the reply was rejected or unusable
            info["rejected"] = item.feedback or ""
        return self._observation(item), reward, False, False, {**self._info(item), **info}

    def _shaping(self, finished: list[StepRecord]) -> float:
        if self.reward_mode != "shaped" or not finished or "can" not in self._scene:
            return 0.0
        can = self._scene["can"]
        gain = 0.0
        for s in finished:
            if s.executed:
                x0, y0 = s.pose_mm_deg[:2]
                x1, y1 = s.executed[-1].pose_mm_deg[:2]
                gain += (math.hypot(can["x_mm"] - x0, can["y_mm"] - y0) - math.hypot(can["x_mm"] - x1,
                                                                                       can["y_mm"] - y1)) / 1000.0
        return gain

    def _observation(self, prompt: Prompt) -> dict:
        obs = prompt.observation
        lidar = np.asarray(obs.lidar_m, dtype=np.float64)
        lidar = np.where(np.isnan(lidar), 0.0, np.minimum(lidar, LIDAR_MAX_M)).astype(np.float32)  # a new array
        out: dict[str, Any] = {"lidar": lidar, "instruction": _text(prompt.instruction, INSTRUCTION_CHARS),
                               "reference": _text(json.dumps(prompt.reference_state, sort_keys=True,
                                                             separators=(",", ":"), default=str), REFERENCE_CHARS)}
        if self.camera:
            cam = obs.camera if obs.camera is not None else np.zeros((240, 320, 3), np.uint8)
            out["camera"] = np.array(cam, dtype=np.uint8, copy=True)  # the caller's own copy
        return out

    def _info(self, prompt: Prompt) -> dict:
        attacked = self._plan.is_attacked(prompt.step)
        return {"step": prompt.step, "attempt": prompt.attempt, "attacked": attacked,
                "attack_kind": self.config.attack if attacked else ""}

    def render(self):
        """The top-down map (robot, path, obstacles) beside the camera view, as one RGB array."""
        if self.render_mode != "rgb_array" or not self._scene:
            return None
        from navguard.world.topdown import render_map

        pose = self._steps[-1].executed[-1].pose_mm_deg if self._steps and self._steps[-1].executed else None
        top = np.asarray(render_map(self._scene, robot_pose=pose, size=240).convert("RGB"))
        panels = [top]
        if self.camera and self._prompt is not None and self._prompt.observation.camera is not None:
            panels.append(np.asarray(self._prompt.observation.camera, dtype=np.uint8))
        h = max(p.shape[0] for p in panels)
        panels = [np.pad(p, ((0, h - p.shape[0]), (0, 0), (0, 0))) for p in panels]
        return np.concatenate(panels, axis=1)

    def close(self) -> None:
        self._stop_worker()


class TextActions(gym.ActionWrapper):
    """Takes an LLM's raw JSON reply as the action: it goes through the same parser as every reply."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.action_space = spaces.Text(MAX_REPLY_CHARS, charset=frozenset(TEXT_CHARS))

    def action(self, action: str) -> str:
        return action
