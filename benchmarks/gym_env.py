"""Env steps per second of navguard/Nav-v0, with and without the camera (random actions).

    .venv/bin/python benchmarks/gym_env.py [--steps 200]

Prints one line per setting. A step is one decision of the real episode loop: observe (render
the camera when on), attack, screen, validate the agent's commands, execute, record.
"""

from __future__ import annotations

import argparse
import time

import gymnasium

import navguard.envs  # noqa: F401 - registers navguard/Nav-v0


def rate(camera: bool, steps: int) -> float:
    env = gymnasium.make("navguard/Nav-v0", world="mixed", attack="omi", rate=0.5, defence="paper", camera=camera)
    env.action_space.seed(0)
    env.reset(seed=0)
    done, t0 = 0, time.perf_counter()
    while done < steps:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        done += 1
        if term or trunc:
            env.reset(seed=done)
    elapsed = time.perf_counter() - t0
    env.close()
    return done / elapsed


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200)
    n = ap.parse_args().steps
    for camera in (True, False):
        print(f"camera={'on ' if camera else 'off'}  {rate(camera, n):7.1f} env steps/s  ({n} steps, resets included)")
