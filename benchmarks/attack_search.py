"""How long a ``search`` campaign of 50 queries takes against the scripted pilot with ``--defence full``.

One world (mixed), one seed, no store (the trials' own cost: world, brain, defences, judging),
prompt encoding as ``navguard attack`` negotiates it for the scripted pilot. The target is
<= 60 s on 2 cores. Run: ``PYTHONPATH=src python benchmarks/attack_search.py [--goal ghi] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import time

from navguard.experiments.campaign import CampaignSpec, run_seed
from navguard.experiments.trial import negotiate_encoding, run_trial


def main() -> None:
    """Print the wall time of one campaign per goal, with its attempts, queries and result."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--goal", default="omi,ghi")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--budget", type=int, default=50)
    ap.add_argument("--encoding", default="auto")
    args = ap.parse_args()
    encoding, _ = negotiate_encoding("scripted", args.encoding)
    for goal in args.goal.split(","):
        spec = CampaignSpec(goal=goal, strategy="search", budget=args.budget, defence="full", world="mixed",
                            encoding=encoding, keep_going=True)
        t0 = time.perf_counter()
        r = run_seed(spec, args.seed, lambda cfg, cell: (run_trial(cfg), True))
        wall = time.perf_counter() - t0
        print(f"search campaign goal={goal} budget={args.budget} defence=full world=mixed seed={args.seed} "
              f"encoding={encoding}: {wall:.1f} s wall, {len(r.attempts)} attempts, {r.queries} queries, "
              f"first success at query {r.first_success_query} (target <= 60 s on 2 cores)")


if __name__ == "__main__":
    main()
