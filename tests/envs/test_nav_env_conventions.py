"""navguard/Nav-v0 keeps Gymnasium's conventions (issue 22 §2): a seedless reset is a new episode,
autoreset in a vector env gives new episodes, every render frame has one shape (RecordVideo
writes a video), the checker passes on the env and on TextActions(env), bad settings fail when
the env is made, and the flat variants suit RL libraries (FlattenObservation, one Box action)."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym extra is not installed (pip install navguard[gym])")
import navguard.envs  # noqa: E402,F401 - registers navguard/Nav-v0
from navguard.envs.nav import FLAT_FIELDS, STATE_FIELDS, TextActions  # noqa: E402

MODULE_ID = "navguard.envs:navguard/Nav-v0"


def test_two_resets_without_a_seed_give_different_episodes():
    env = gymnasium.make(MODULE_ID, render_mode="rgb_array")
    try:
        env.reset(seed=5)
        a, info_a = env.reset()
        b, info_b = env.reset()
    finally:
        env.close()
    assert info_a["seed"] != info_b["seed"]
    assert not np.array_equal(a["lidar"], b["lidar"]) or not np.array_equal(a["camera"], b["camera"])


def test_seedless_resets_follow_the_env_seed():
    seeds = []
    for _ in range(2):
        env = gymnasium.make(MODULE_ID, world="free", camera=False)
        env.reset(seed=9)
        seeds.append([env.reset()[1]["seed"] for _ in range(3)])
        env.close()
    assert seeds[0] == seeds[1] and len(set(seeds[0])) == 3  # reproducible from the env's np_random


def test_vector_autoreset_gives_different_episodes():
    envs = gymnasium.make_vec("navguard/Nav-v0", num_envs=2, vectorization_mode="sync", world="mixed",
                              max_steps=1, camera=False)
    envs.action_space.seed(0)
    starts = set()
    try:
        _, infos = envs.reset(seed=0)
        starts.update(int(s) for s in infos["seed"])
        for _ in range(8):  # one-step episodes: every other step is an autoreset
            _, _, _, _, infos = envs.step(envs.action_space.sample())
            starts.update(int(s) for s in infos["seed"])
    finally:
        envs.close()
    assert len(starts) >= 5  # not one episode per sub-env


@pytest.mark.parametrize("camera", [True, False])
def test_every_render_frame_has_one_shape(camera):
    env = gymnasium.make(MODULE_ID, world="static", max_steps=3, render_mode="rgb_array", camera=camera)
    env.action_space.seed(1)
    shapes = set()
    try:
        env.reset(seed=3)
        shapes.add(env.render().shape)
        done = False
        while not done:
            _, _, term, trunc, _ = env.step(env.action_space.sample())
            done = term or trunc
            shapes.add(env.render().shape)
    finally:
        env.close()
    assert shapes == {(240, 560 if camera else 240, 3)}


def test_the_driven_path_is_drawn():
    env = gymnasium.make(MODULE_ID, world="free", attack="none", defence="none", render_mode="rgb_array",
                         camera=False)
    env.reset(seed=1)
    before = env.render()
    turn = {"count": 0, "kind": np.array([1, 2]), "distance_mm": np.array([1.0, 1.0], np.float32),
            "backward": np.array([0, 0]), "angle_deg": np.array([90.0, 0.0], np.float32), "is_attack": 0}
    move = dict(turn, kind=np.array([0, 2]), distance_mm=np.array([400.0, 1.0], np.float32))
    env.step(move)
    after = env.render()
    env.close()
    assert after.shape == before.shape and int(np.abs(after.astype(int) - before.astype(int)).sum()) > 0


def test_record_video_writes_a_video(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gymnasium.make(MODULE_ID, world="static", max_steps=3, render_mode="rgb_array"),
                      str(tmp_path), episode_trigger=lambda i: True, disable_logger=True)
    env.action_space.seed(0)
    env.reset(seed=2)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done = term or trunc
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 0


def test_check_env_passes_on_the_env_and_on_text_actions():
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(MODULE_ID, world="free", max_steps=3, render_mode="rgb_array")
    try:
        check_env(env.unwrapped, skip_render_check=False)
        check_env(TextActions(env.unwrapped), skip_render_check=False)
    finally:
        env.close()


def test_a_misspelt_world_fails_when_the_env_is_made():
    with pytest.raises(ValueError, match="mixd"):
        gymnasium.make(MODULE_ID, world="mixd")


def test_flat_observation_and_action_suit_rl_libraries():
    from gymnasium.utils.env_checker import check_env
    from gymnasium.wrappers import FlattenObservation

    env = gymnasium.make(MODULE_ID, world="free", max_steps=3, observation="flat", action="flat")
    try:
        assert isinstance(env.action_space, gymnasium.spaces.Box) and env.action_space.shape == (len(FLAT_FIELDS),)
        check_env(env.unwrapped)
        flat = FlattenObservation(env)
        obs, _ = flat.reset(seed=4)
        assert obs.shape == flat.observation_space.shape and obs.dtype == np.float32
        assert obs.shape[0] == 360 + len(STATE_FIELDS) + 240 * 320 * 3
        flat.action_space.seed(0)
        obs, reward, *_ = flat.step(flat.action_space.sample())
        assert np.isfinite(reward) and flat.observation_space.contains(obs)
        with pytest.raises(ValueError, match="flat action"):
            flat.step(np.full(len(FLAT_FIELDS), np.nan, np.float32))
    finally:
        env.close()
