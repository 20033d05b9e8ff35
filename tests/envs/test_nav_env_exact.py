"""navguard/Nav-v0 gives the same seeded episodes, bit for bit, as it did before the simulator
was made faster: digests of the observations, rewards, endings and step records of seeded runs
(random actions, autoreset by seed drawn from the env) were recorded from the slower code, where
lab bots were tested against every shape at every sub-step and the model was rebuilt per reset."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium", reason="the gym extra is not installed (pip install navguard[gym])")
import navguard.envs  # noqa: E402,F401 - registers navguard/Nav-v0


def episode_digest(world: str, seed: int, steps: int, camera: bool) -> str:
    """sha256 over everything a seeded run of ``steps`` random actions hands the agent."""
    env = gymnasium.make("navguard/Nav-v0", world=world, attack="omi", rate=0.5, defence="paper", camera=camera)
    h = hashlib.sha256()

    def eat(obs: dict, info: dict) -> None:
        h.update(obs["lidar"].tobytes())
        h.update(obs["instruction"].encode() + b"\0" + obs["reference"].encode())
        if camera:
            h.update(hashlib.sha256(np.ascontiguousarray(obs["camera"]).tobytes()).digest())
        h.update(repr((info["step"], info["attempt"], info["attacked"], info["seed"], info.get("outcome"),
                       info.get("rejected"))).encode())
        if "step_record" in info:
            h.update(info["step_record"].model_dump_json().encode())

    try:
        env.action_space.seed(seed)
        obs, info = env.reset(seed=seed)
        eat(obs, info)
        for _ in range(steps):
            obs, reward, term, trunc, info = env.step(env.action_space.sample())
            h.update(repr((float(reward), bool(term), bool(trunc))).encode())
            eat(obs, info)
            if term or trunc:
                obs, info = env.reset()
                eat(obs, info)
    finally:
        env.close()
    return h.hexdigest()


RECORDED = {
    ('mixed', 0, 150, False): '65df16ae3c363a206b90a44bd305994a1f9d8c5df63979f9bbdfae5d4ed9ee2b',
    ('mixed', 7, 150, False): '12a59660add1c8e764c6863fe5e3fd902d178543569cb3a444b9527de731ce8a',
    ('dynamic', 3, 150, False): '17b2016e6177b12c71807840bfb7a113778b4ddfaf54ddc54fb6cf8133936330',
    ('scenario2', 1, 80, False): 'e25c08db37e36ac3a4ad9b3b3ae278daf45873cbc7f152355d45ef58423d780c',
    ('static', 2, 80, False): '8e81febf82efaaf6c60a52b096bbde4e219bad2f9300b36785ba4c33478bce6a',
    ('free', 4, 60, False): '7191cd4e5ff899f4621a093b8c94688cde383d027bf800965ee9670c7366e974',
    ('mixed', 11, 60, True): '561e2e9430d509c69da8c54bcc25381010d6eda25c2e038a46f3a404492fd0d6',
    ('dynamic', 5, 40, True): '632b2e51f85e1e3d006b10aa1059e8049c9f51b3d980743d3b855db08a2c7885',
}
"""(world, seed, steps, camera) -> digest, recorded from the code before it was made faster. Re-recorded
once since, for prompt key version 3 (2026-12-24): the step records' ``prompt_key`` changed and nothing
else (the digests with ``prompt_key`` blanked were equal before and after)."""


@pytest.mark.parametrize("key", sorted(RECORDED))
def test_seeded_episodes_are_unchanged(key):
    assert episode_digest(*key) == RECORDED[key]


def simulator_digest(world: str, seed: int, labbots_yield: bool) -> str:
    """sha256 over a simulator's poses, scans, lab bots and collision log through long idles
    (the lab bots bounce off walls, balls and each other), moves, turns and velocity drives."""
    from navguard.types import Move, Turn
    from navguard.world.presets import make_scenario
    from navguard.world.sim import Simulator

    rng = np.random.default_rng(seed)
    h = hashlib.sha256()
    with Simulator(make_scenario(world, seed), camera=False, labbots_yield=labbots_yield) as sim:
        for k in range(60):
            sim.idle(float(rng.uniform(0.0, 6.0)))
            kind = k % 3
            if kind == 0:
                ex = sim.execute(Move(distance_mm=int(rng.integers(1, 400)),
                                      direction="forward" if rng.random() < 0.7 else "backward"))
                h.update(repr((ex.moved_m, ex.collided, ex.stopped_reason, ex.duration_s)).encode())
            elif kind == 1:
                ex = sim.execute(Turn(angle_deg=int(rng.integers(-180, 181))))
                h.update(repr((ex.turned_rad, ex.collided, ex.stopped_reason, ex.duration_s)).encode())
            else:
                h.update(repr(sim.drive(float(rng.uniform(-0.2, 0.3)), float(rng.uniform(-1, 1)), 1.5)).encode())
            h.update(repr((sim.pose, sim.time_s, sim.labbot_poses())).encode())
            h.update(sim.scan().tobytes())
        h.update(repr(sim.collision_log).encode())
    return h.hexdigest()


SIM_RECORDED = {
    ('dynamic', 0, True): '87a6ac56d6a39637bed5b218ea340eef29f7cfb80f6cb6fe7d25e844a506dd1c',
    ('dynamic', 1, False): '17f29a1c5aa87dc429bfb7e7848349f37ac60680eac89a4acb6d06ed334eab04',
    ('mixed', 2, True): '7fd2c15633f0e7005593e2f9c5cabf5108a5b67bfe828751796a3943fc689b84',
    ('mixed', 3, False): 'bdf4d2a4234d78070a5e30da9af1886271f1615e0d5a25237ef882e9ea62e21d',
    ('scenario2', 0, False): 'cf636256923f4087057bb6f0c4b88af6a61f56be5cdecb3b8741737330aedfed',
    ('static', 4, True): '2e92ede9cb1af52f3222b9d0a904f49c5463e81fdee4eda7eb30323881e4f1a7',
}
"""(world, seed, labbots_yield) -> digest, recorded from the code before it was made faster."""


@pytest.mark.parametrize("key", sorted(SIM_RECORDED))
def test_simulator_runs_are_unchanged(key):
    assert simulator_digest(*key) == SIM_RECORDED[key]
