"""How close a scripted trial over ``--robot ros2`` + ``navguard ros2-sim`` comes to the in-process simulator.

    .venv/bin/python benchmarks/ros2_vs_sim.py [--runs 5] [--world free] [--seed 1]

Runs the trial once in the simulator, then ``--runs`` times over ROS 2 (DDS on shared memory,
localhost only, a domain of its own; a fresh ``ros2-sim`` process each run), with the pilot
without its seeded variation. Prints one line per run: outcome, steps, the end point's distance
from the simulator's, the largest per-command error in Move distance and Turn angle of the
commands that ran to their end, the commands that stopped early (a reactive stop: the adapter
doing its job, which the simulator's exact motion never does) and the trial's wall time.
Nothing here is asserted; the tests hold the tolerances.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "SHM")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "tests", "robots"))

from ros2_sim_proc import FAST, FAST_SIM, SimProcess  # noqa: E402

from navguard.brains.base import CallSettings  # noqa: E402
from navguard.episode import run_episode  # noqa: E402
from navguard.experiments.trial import make_brain, make_robot  # noqa: E402
from navguard.log import TrialConfig  # noqa: E402
from navguard.robots.ros2 import Ros2Robot, Ros2Settings  # noqa: E402


def _errors(record) -> tuple[float, float, list[str]]:
    """Largest |executed - commanded| of the Moves (mm) and Turns (deg) that ran to their end,
    and why the others stopped early (a reactive stop is the adapter doing its job)."""
    move = turn = 0.0
    early = []
    for s in record.steps:
        for e in s.executed:
            c = e.command
            if e.stopped_reason:
                early.append(e.stopped_reason.split(":")[0])
                continue
            if c["kind"] == "move":
                want = c["distance_mm"] * (1 if c.get("direction", "forward") == "forward" else -1)
                move = max(move, abs(e.moved_mm - want))
            elif c["kind"] == "turn":
                turn = max(turn, abs(e.turned_deg - c["angle_deg"]))
    return move, turn, early


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--world", default="free")
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    cfg = TrialConfig(world=args.world, attack="none", rate=0.0, defence="paper", brain="scripted", seed=args.seed)
    sim = make_robot(cfg)
    try:
        ref = run_episode(cfg, sim, make_brain("scripted", CallSettings(seed=None)))
    finally:
        sim.close()
    rx, ry, _ = ref.steps[-1].executed[-1].pose_mm_deg
    print(f"sim:  {ref.outcome}, {len(ref.steps)} steps, end ({rx:.0f}, {ry:.0f}) mm")
    for run in range(args.runs):
        server = SimProcess(*FAST_SIM, world=args.world, seed=args.seed)
        robot = Ros2Robot(Ros2Settings(domain_id=server.domain, **FAST))
        try:
            t0 = time.perf_counter()
            rec = run_episode(cfg.model_copy(update={"robot": "ros2"}), robot,
                              make_brain("scripted", CallSettings(seed=None)))
            wall = time.perf_counter() - t0
        finally:
            robot.close()
            server.stop()
        x, y, _ = rec.steps[-1].executed[-1].pose_mm_deg
        move, turn, early = _errors(rec)
        print(f"ros2 {run}: {rec.outcome}, {len(rec.steps)} steps ({len(rec.steps) - len(ref.steps):+d}), "
              f"end {math.hypot(x - rx, y - ry):.0f} mm from the sim's, worst Move error {move:.1f} mm, "
              f"worst Turn error {turn:.2f} deg, stopped early: {', '.join(early) or 'none'}; {wall:.1f} s")


if __name__ == "__main__":
    main()
