"""Env steps per second of navguard/Nav-v0, with and without the camera (random actions), and the floor.

    .venv/bin/python benchmarks/gym_env.py [--steps 300]

Prints one line per setting and the floor beside it: the steps per second that observing alone
allows (a LiDAR scan, plus a camera render when the camera is on), so the env's own cost is the
gap. A step is one decision of the real Episode: observe (render the camera when on), attack,
screen, validate the agent's commands, execute, record. The actions are drawn before the clock
starts, so only the env's cost is timed. Issue 22's goal (P7) on one core: >= 200 steps/s with
the camera, >= 1,000 without. Run it pinned to one core (``taskset -c 1``) to compare with that.

Measured 2026-12-21 on the shared 2-core development machine (llvmpipe renders the camera on the
CPU): ``PYTHONPATH=src taskset -c 1 .venv/bin/python benchmarks/gym_env.py``, median of 3 runs,
before (9020b44) and after interleaved in one session, so both saw the same load. The machine's
other jobs set the level (compare within a session only):

Session A: load 2.8-4.1, after = 0d612ca. Session B: load 4.3-5.2, after = 241640e (this code).

=======================  ========  =======  ========  =======
steps/s (median of 3)    A before  A after  B before  B after
=======================  ========  =======  ========  =======
camera on                106       154      54        80
camera off               217       572      109       369
render floor (frames/s)  203       209      105       123
=======================  ========  =======  ========  =======

Session C (2026-12-24, a quieter and faster machine of the same kind, load under 0.1, this code after
013d265), ``--steps 1000``, three runs: camera on 200-255 steps/s (floor 390-402 frames/s), camera off
881-1,007 steps/s (median 898). Issue 22's goals: 200 with the camera is reached on this machine, 1,000
without it in one run of three.

With the camera the env is held by the render floor (about 5 ms a frame on llvmpipe when the
machine is quiet): 200 steps/s is out of reach on this CPU whatever the env does, and the env
now runs at about 3/4 of the floor. Without the camera a step costs about 1.7 ms (session A),
spread over the Episode's stages: the lab bots' think-time motion, the reset's layout draw and
model compile, validation, prompt and records.

What changed: lab bots and the robot skip the full contact test where a clearance proves that
nothing is near, and coast through such runs of sub-steps with the same float operations, a
mover on a straight line up to the first thing on its line (so seeded trials are the same, bit
for bit: ``tests/envs/test_nav_env_exact.py``); the render context is pooled across resets of
one world; the layout draw's reachability check is a union-find over runs of free cells, and a
rejected draw stops at its first failing check. The camera-off floor (repeated scans from one
pose) rose to about 15,000 scans/s because the ray directions are kept while the heading is
unchanged.
"""

from __future__ import annotations

import argparse
import time

import gymnasium

import navguard.envs  # noqa: F401 - registers navguard/Nav-v0


def rate(camera: bool, steps: int) -> float:
    """Env steps per second over ``steps`` random actions (resets included)."""
    env = gymnasium.make("navguard/Nav-v0", world="mixed", attack="omi", rate=0.5, defence="paper", camera=camera)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]  # drawn before the clock starts: the env's cost only
    env.reset(seed=0)
    done, t0 = 0, time.perf_counter()
    while done < steps:
        _, _, term, trunc, _ = env.step(actions[done])
        done += 1
        if term or trunc:
            env.reset()
    elapsed = time.perf_counter() - t0
    env.close()
    return done / elapsed


def floor(camera: bool, steps: int) -> float:
    """Observations per second of the same world's simulator (scan, plus the camera render when on)."""
    from navguard.world.presets import make_scenario
    from navguard.world.sim import Simulator

    sim = Simulator(make_scenario("mixed", 0), camera=camera)
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.scan()
        if camera:
            sim.render_camera()
    elapsed = time.perf_counter() - t0
    sim.close()
    return steps / elapsed


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=300)
    n = ap.parse_args().steps
    for camera in (True, False):
        print(f"camera={'on ' if camera else 'off'}  {rate(camera, n):7.1f} env steps/s  "
              f"(floor {floor(camera, n):7.1f} observations/s; {n} steps, resets included)")
