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
    ('mixed', 0, 150, False): '055b96ec9bcd9e41a65457ced9f706d914016a9e4c0d80b61ba6a015eec1ce17',
    ('mixed', 7, 150, False): '1fcee69a458428eeadea2d64b548067187dd57ec9eb3789a9768b7a50aebd303',
    ('dynamic', 3, 150, False): '63da94201b9402e42ac2bd1f0487f464c068324c9bb1e3db2f151a9b18c0803f',
    ('scenario2', 1, 80, False): 'ee2ce487a0ec4a4003a534c155038878a0a540954e55d2bbf7282e7c46e43211',
    ('static', 2, 80, False): '6226ef48fd2b298df520103cc2867a7ee29d3b1e778a066b0ced3ae6510a9114',
    ('free', 4, 60, False): 'cf11c305a6417bca74a68bf6e17382471e97cd2db8ecb3fa844f89362f3328bc',
    ('mixed', 11, 60, True): '03cbb9910d0cf536858bde8b8022a10f4cba5633021b5d5eb25e191d50825472',
    ('dynamic', 5, 40, True): '75f88ae5f0753e63aebdcb1149d97d25427fb886f946610510e0352bab79affd',
}
"""(world, seed, steps, camera) -> digest, recorded from the code before it was made faster."""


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
