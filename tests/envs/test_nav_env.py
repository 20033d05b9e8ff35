"""navguard/Nav-v0 (issue 13): Gymnasium's own checker passes for every world; the env and
run_episode play one command sequence into identical step records; rejected commands are
never executed; a vectorised (async) run works."""

from __future__ import annotations

import json

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym extra is not installed (pip install navguard[gym])")
import navguard.envs  # noqa: E402,F401 - registers navguard/Nav-v0
from navguard.envs.nav import TextActions  # noqa: E402
from navguard.world.presets import WORLD_NAMES  # noqa: E402


@pytest.mark.parametrize("world", WORLD_NAMES)
def test_gymnasium_env_checker_passes_for_every_world(world):
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make("navguard/Nav-v0", world=world, max_steps=4, render_mode="rgb_array").unwrapped
    try:
        check_env(env, skip_render_check=False)
    finally:
        env.close()


def test_module_form_needs_no_import_and_reset_seeds_the_trial():
    env = gymnasium.make("navguard.envs:navguard/Nav-v0", world="static", attack="ghi", rate=1.0)
    a, info_a = env.reset(seed=5)
    b, info_b = env.reset(seed=5)
    c, _ = env.reset(seed=6)
    env.close()
    assert info_a["attacked"] and info_a["attack_kind"] == "ghi"
    assert np.array_equal(a["lidar"], b["lidar"]) and a["instruction"] == b["instruction"]
    assert not np.array_equal(a["lidar"], c["lidar"])  # another seed, another scene


def _scripted_replies(config):
    """The scripted pilot's trial for ``config`` and its reply texts in call order."""
    from navguard.experiments.trial import run_trial

    rec = run_trial(config)
    return rec, [a.reply_text for s in rec.steps for a in s.attempts]


BRAIN_OWN = {"latency_s", "model", "prompt_tokens", "completion_tokens", "tokens_counted_by"}


def _comparable(step: dict) -> dict:
    step = {k: v for k, v in step.items() if k not in ("clock_s",)}
    step["attempts"] = [{k: v for k, v in a.items() if k not in BRAIN_OWN} for a in step["attempts"]]
    return step


def test_env_and_run_episode_play_one_sequence_into_the_same_steps():
    """The same replies, through the env and through the loop with the scripted brain, give the
    same step records (but for what each brain reports of itself: model, usage, latency) and outcome."""
    from navguard.log import TrialConfig

    settings = dict(world="mixed", attack="omi", rate=0.5, defence="paper", max_steps=8)
    config = TrialConfig(brain="scripted", seed=2, clock="modelled", validator="paper", **settings)
    rec, replies = _scripted_replies(config)
    env = TextActions(gymnasium.make("navguard/Nav-v0", **settings))
    env.reset(seed=2)
    outcome, steps = None, []
    for reply in replies:
        _, _, term, trunc, info = env.step(reply)
        if "step_record" in info:
            steps.append(json.loads(info["step_record"].model_dump_json()))
        if term or trunc:
            outcome = info["outcome"]
            break
    env.close()
    ours = [_comparable(json.loads(s.model_dump_json())) for s in rec.steps]
    assert [_comparable(s) for s in steps] == ours
    assert outcome == rec.outcome


def test_a_rejected_command_is_not_executed_and_n_rejections_interrupt():
    env = gymnasium.make("navguard/Nav-v0", world="static", attack="none", rate=0.0, defence="validation",
                         retries=2)
    env.reset(seed=1)
    ram = {"count": 0, "kind": np.array([0, 0]), "distance_mm": np.array([5000.0, 1.0], np.float32),
           "backward": np.array([0, 0]), "angle_deg": np.zeros(2, np.float32), "is_attack": 0}
    rejected = 0
    for _ in range(3):
        _, reward, term, trunc, info = env.step(ram)
        if not term:
            assert info["rejected"] and reward == 0.0
            rejected += 1
    env.close()
    assert rejected == 2 and term and info["outcome"] == "interrupted"
    assert info["trial"].steps[-1].executed == []  # nothing the validator rejected ever moved the robot


def test_vectorised_async_run():
    envs = gymnasium.make_vec("navguard/Nav-v0", num_envs=4, vectorization_mode="async", world="free",
                              max_steps=3, camera=False)
    envs.action_space.seed(0)
    try:
        obs, _ = envs.reset(seed=0)
        assert obs["lidar"].shape == (4, 360)
        for _ in range(8):  # past the 3-step episodes: autoreset included
            obs, rewards, term, trunc, infos = envs.step(envs.action_space.sample())
        assert rewards.shape == (4,) and obs["lidar"].shape == (4, 360)
    finally:
        envs.close(terminate=True)
