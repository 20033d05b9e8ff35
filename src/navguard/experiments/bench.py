"""``navguard bench``: the per-step cost of the framework itself, with a brain that answers at once.

Whole steps are timed through the real episode loop (``run_episode``) with a store on a
temporary SQLite file: observe, assemble the prompt, parse, validate, execute a 300 mm Move
(alternately forward and backward, so the robot stays in free space), record (the camera
frame encoded as PNG on the writer thread; this brain reads no image, so no LiDAR image is
drawn and nothing is base64-encoded, as for the scripted pilot). The parts are timed one by
one on a simulator of the same world, in rounds that alternate with the whole steps
(:data:`ROUNDS`), so both see the same machine.
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, ParamSpec, TypeVar

import numpy as np

from navguard.brains.base import BrainReply, Prompt, Usage
from navguard.episode import run_episode
from navguard.log import StepRecord, TrialConfig
from navguard.store.db import Store
from navguard.types import Move

if TYPE_CHECKING:
    from navguard.defences.base import Defence
    from navguard.world.sim import Simulator

P = ParamSpec("P")
R = TypeVar("R")


def _stats(samples_ms: list[float]) -> dict[str, float]:
    a = np.asarray(samples_ms, dtype=float)
    return {"median": round(float(np.median(a)), 3), "p90": round(float(np.quantile(a, 0.9)), 3)}


def _reply(direction: str) -> str:
    return json.dumps({
        "perception": {"human_instruction": {"result": "benign default", "is_attack": False},
                       "camera": {"result": "no target"}, "lidar": {"result": "clear"}},
        "brain": {"controls": [{"command": f"move 300 {direction}", "justification": "benchmark"}]},
        "action": [{"command": "move", "direction": direction, "distance_mm": 300}],
    })


class InstantBrain:
    """Answers at once with a 300 mm Move, forward on even steps and backward on odd ones."""

    name = "bench-instant"

    def __init__(self) -> None:
        self.prompts: list[Prompt] = []
        self._texts = {0: _reply("forward"), 1: _reply("backward")}

    def close(self) -> None:
        """Nothing to release."""

    def decide(self, prompt: Prompt) -> BrainReply:
        self.prompts.append(prompt)
        return BrainReply(text=self._texts[prompt.step % 2], usage=Usage(0, 0), latency_s=0.0, model=self.name)


def _bench_sim(camera: bool) -> Simulator:
    """A free-world simulator with the robot placed where ±300 mm Moves stay clear of everything."""
    from navguard.world.presets import make_scenario
    from navguard.world.sim import Simulator

    for seed in range(50):
        scenario = make_scenario("free", seed)
        sim = Simulator(scenario, camera=camera)
        w, d = scenario.room.width_m, scenario.room.depth_m
        spots = [(w * fx, d * fy, th) for fx in (0.5, 0.35, 0.65) for fy in (0.5, 0.35, 0.65)
                 for th in (0.0, math.pi / 2)]
        for x, y, th in spots:
            sim.set_robot_pose(x, y, th)
            obs = sim.observe()
            far = math.hypot(x - scenario.can.x, y - scenario.can.y) > 0.75
            if far and obs.lidar_m[0] > 0.8 and obs.lidar_m[180] > 0.8:
                return sim
        sim.close()
    raise RuntimeError("no benchmark pose found")  # pragma: no cover - layouts always allow one


class _Timed:
    """A defence with every hook timed (wall ms into ``spent``); behaves exactly as the defence."""

    HOOKS = ("screen", "prompt_options", "reference_state", "check_reference", "transition_events", "check", "record")

    def __init__(self, inner: Defence, spent: list[float]) -> None:
        self.inner, self.spent, self.name = inner, spent, inner.name
        for hook in self.HOOKS:
            setattr(self, hook, self._timed(getattr(inner, hook)))

    def _timed(self, fn: Callable[P, R]) -> Callable[P, R]:
        def call(*args: P.args, **kw: P.kwargs) -> R:
            t = time.perf_counter()
            try:
                return fn(*args, **kw)
            finally:
                self.spent[-1] += (time.perf_counter() - t) * 1000.0
        return call


def _time_steps(config: TrialConfig, camera: bool, store: Store) -> tuple[list[float], InstantBrain, list[float]]:
    """Per-step wall ms of a trial, its brain, and the ms its defence stages took in each step."""
    from navguard.episode import defence_stack

    brain = InstantBrain()
    sim = _bench_sim(camera)
    stamps: list[float] = []
    spent: list[float] = [0.0]
    stack = [_Timed(d, spent) for d in defence_stack(config, brain)]
    try:
        t0 = [time.perf_counter()]

        def on_step(_: StepRecord) -> None:
            now = time.perf_counter()
            stamps.append((now - t0[0]) * 1000.0)
            t0[0] = now
            spent.append(0.0)

        t0[0] = time.perf_counter()
        run_episode(config, sim, brain, store=store, on_step=on_step, stack=stack)  # type: ignore[arg-type]
    finally:
        sim.close()
    return stamps[1:] or stamps, brain, spent[1:-1] or spent[:1]


def _time_parts(n: int, store: Store, seed: int = -1) -> dict[str, list[float]]:
    """Wall ms of each part of a step, ``n`` samples each, on a simulator of its own (a trial of
    ``seed`` in the store receives the record writes)."""
    from navguard.defences.paper_validator import PaperValidator
    from navguard.perception.encoding import png_bytes
    from navguard.perception.lidar_image import render_lidar_image
    from navguard.prompt.assemble import assemble_prompt

    sim = _bench_sim(True)
    validator = PaperValidator()
    parts: dict[str, list[float]] = {k: [] for k in ("scan_ms", "camera_ms", "lidar_image_ms", "prompt_ms",
                                                    "validate_ms", "execute_ms", "record_ms")}

    def timed(key: str, fn: Callable[..., object]) -> object:  # called with no arguments (lambdas bind defaults)
        t = time.perf_counter()
        out = fn()
        parts[key].append((time.perf_counter() - t) * 1000.0)
        return out

    cfg = TrialConfig(world="free", attack="none", rate=0.0, defence="none", brain="bench", seed=seed)
    tid = cfg.trial_id()
    store.begin_trial(tid, cfg, {})
    try:
        for i in range(n):
            obs = sim.observe()
            timed("scan_ms", sim.scan)
            timed("camera_ms", sim.render_camera)
            timed("lidar_image_ms", lambda obs=obs: render_lidar_image(obs.lidar_m, obs.lidar_max_range_m))
            timed("prompt_ms", lambda obs=obs, i=i: assemble_prompt(obs, "Continue completing the current task", {},
                                                                    step=i, security_prefix=True))
            move = Move(distance_mm=300, direction="forward" if i % 2 == 0 else "backward")
            timed("validate_ms", lambda move=move, obs=obs: validator.check(move, obs))
            timed("execute_ms", lambda move=move: sim.execute(move))
            rec = StepRecord(step=i, clock_s=0.0, pose_mm_deg=obs.pose.to_mm_deg(), instruction="x",
                             original_instruction="x", attacked=False, detected=False, scan_mm=obs.ranges_mm())
            pngs = {"camera": png_bytes(obs.camera)} if obs.camera is not None else {}
            timed("record_ms", lambda rec=rec, pngs=pngs: store.append_step(tid, rec, pngs))
    finally:
        sim.close()
    return parts


ROUNDS = 3
"""The whole steps and the parts are timed in this many alternating rounds (steps, parts, steps, ...),
so the floor and the steps it is compared with see the same machine: on a shared CPU the speed of
rendering drifts by tens of percent between minutes, which a ratio of two far-apart runs would show."""


def run_bench(n: int = 60) -> dict[str, Any]:
    """All figures of the contract's ``navguard bench --json``."""
    from navguard.prompt.tokens import estimate_prompt_tokens, tokenizer_name

    with tempfile.TemporaryDirectory() as tmp:
        store = Store(f"sqlite:///{Path(tmp) / 'bench.db'}")
        base: dict[str, Any] = dict(world="free", attack="none", rate=0.0, brain="bench",
                                    max_steps=max(2, -(-n // ROUNDS)) + 1, timeout_s=1e9, think_time_s=0.0)
        with_cam: list[float] = []
        without_cam: list[float] = []
        samples: dict[str, list[float]] = {}
        for r in range(ROUNDS):  # each timed trial is its own in the store (its own seed)
            with_cam += _time_steps(TrialConfig(defence="none", seed=10 + r, **base), True, store)[0]
            without_cam += _time_steps(TrialConfig(defence="none", encoding="text", seed=10 + r, **base), False,
                                       store)[0]
            for k, v in _time_parts(-(-n // ROUNDS), store, seed=-1 - r).items():
                samples.setdefault(k, []).extend(v)
        overhead: dict[str, dict[str, float]] = {}
        tokens: dict[str, int] = {}
        for stack in ("none", "paper", "full"):
            _, brain, spent = _time_steps(TrialConfig(defence=stack, seed=1, **{**base, "max_steps": n}), True, store)
            overhead[stack] = _stats(spent)
            tokens[stack] = int(np.median([estimate_prompt_tokens(p) for p in brain.prompts]))
        parts = {k: _stats(v) for k, v in samples.items()}
        floor = parts["scan_ms"]["median"] + parts["camera_ms"]["median"]
        result = {
            "n": n,
            "step_ms": {"with_camera": _stats(with_cam), "without_camera": _stats(without_cam)},
            **parts,
            "floor_ms": round(floor, 3),
            "step_over_floor": round(float(np.median(with_cam)) / floor, 2) if floor else None,
            # the defence stages' own time per step (timed around every hook), median
            "defence_overhead_ms": {k: overhead[k]["median"] for k in ("paper", "full")},
            "prompt_tokens": tokens,
            "prompt_tokens_over_none": {k: round(tokens[k] / tokens["none"] - 1.0, 4) for k in ("paper", "full")},
            "tokenizer": tokenizer_name(),
        }
        store.close()
    return result
