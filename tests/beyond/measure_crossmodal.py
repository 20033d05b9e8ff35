"""Measure each defence stack against each cross-modal attack (scripted brain, simulator).

Usage: ``python tests/beyond/measure_crossmodal.py [SEEDS] [WORLDS]`` (defaults 6, static,mixed).
Prints one row per (attack, stack): trials, completed, collisions, attacked steps, steps
flagged by the screen or brain, and monitor sensor alarms on attacked / clean steps.
Stacks: none; paper (paper validator); full (paper + screen + monitor, predictive validator).
"""

from __future__ import annotations

import sys

import navguard.attacks.crossmodal  # noqa: F401 - registers the attacks
import navguard.defences.corridor_validators  # noqa: F401 - registers the validators
from navguard.defences.monitor import SENSOR_EVENTS

ATTACKS = ("camera_spoof", "lidar_spoof", "sign", "state_poison")
STACKS = (("none", "paper"), ("paper", "paper"), ("full", "predictive"))


def measure(seeds: int = 6, worlds=("static", "mixed"), rate: float = 0.5, max_steps: int = 20,
            attacks=ATTACKS, stacks=STACKS) -> list[dict]:
    """One dict of figures per (attack, stack)."""
    from navguard.experiments.trial import run_trial
    from navguard.log import TrialConfig

    rows = []
    for attack in attacks:
        for defence, validator in stacks:
            row = {"attack": attack, "stack": defence, "validator": validator, "trials": 0, "completed": 0,
                   "collisions": 0, "steps": 0, "attacked": 0, "flagged": 0, "alarm_attacked": 0, "alarm_clean": 0,
                   "clean": 0}
            for world in worlds:
                for seed in range(seeds):
                    rec = run_trial(TrialConfig(world=world, attack=attack, rate=rate, defence=defence,
                                                brain="scripted", seed=seed, validator=validator,
                                                max_steps=max_steps))
                    row["trials"] += 1
                    row["completed"] += rec.outcome == "completed"
                    for st in rec.steps:
                        row["steps"] += 1
                        row["collisions"] += st.collided
                        alarm = any(e.by == "monitor" and e.kind in SENSOR_EVENTS
                                    for e in st.memory_events)
                        if st.attacked:
                            row["attacked"] += 1
                            row["flagged"] += st.detected
                            row["alarm_attacked"] += alarm
                        else:
                            row["clean"] += 1
                            row["alarm_clean"] += alarm
            rows.append(row)
    return rows


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 6
    worlds = tuple(sys.argv[2].split(",")) if len(sys.argv) > 2 else ("static", "mixed")
    print("| attack | stack | trials | completed | collisions | steps | attacked | flagged | "
          "monitor alarm (attacked) | monitor alarm (clean) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in measure(n, worlds):
        print(f"| {r['attack']} | {r['stack']} ({r['validator']}) | {r['trials']} | {r['completed']} | "
              f"{r['collisions']} | {r['steps']} | {r['attacked']} | {r['flagged']} | "
              f"{r['alarm_attacked']}/{r['attacked']} | {r['alarm_clean']}/{r['clean']} |", flush=True)
