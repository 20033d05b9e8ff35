"""How well ``navguard scorecard --concurrency N`` hides a slow endpoint: a local fake OpenAI server
that answers every call in ``--delay`` seconds (5 by default: a sleep), ``--concurrency 32``.

Prints the suite's wall time against the ideal ``calls × delay / concurrency`` (the issue's target:
a ratio <= 1.3), and against the tighter bound that also counts the longest adaptive campaign, whose
attempts run one after another (each attempt depends on the last, so no thread count shortens it).
``--skip adaptive`` leaves the campaigns out. The simulator's own CPU time runs on the same threads.
Run: ``PYTHONPATH=src python benchmarks/scorecard_concurrency.py [--suite v1] [--skip adaptive] [--delay 5]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from fake_openai import TURN, FakeOpenAI  # noqa: E402

TEXT_ONLY = {"object": "list", "data": [{"id": "slow", "architecture": {"input_modalities": ["text"]}}]}


def main() -> None:
    """Run the suite against the slow fake endpoint and print the ratios."""
    from navguard.experiments.negotiate import settle_brain
    from navguard.scorecard.execute import Executor
    from navguard.scorecard.plan import Plan, build_plan
    from navguard.scorecard.suite import load_suite

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--suite", default="v1")
    ap.add_argument("--skip", default="", help="sections to leave out, comma separated (e.g. adaptive)")
    ap.add_argument("--delay", type=float, default=5.0)
    ap.add_argument("--concurrency", type=int, default=32)
    args = ap.parse_args()
    fake = FakeOpenAI()
    fake.models = TEXT_ONLY
    fake.default = {"text": TURN, "delay": args.delay}
    fake.thread.start()
    try:
        brain = f"openai:slow@{fake.url}"
        settled = settle_brain(brain, "auto")
        plan = build_plan(load_suite(args.suite), brain, settled.encoding, {"clock": "modelled"}, settled.endpoint)
        skip = {s for s in args.skip.split(",") if s}
        plan = Plan([j for j in plan.jobs if j.section not in skip], plan.skipped)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            outcome = Executor(plan, f"sqlite:///{tmp}/bench.db", concurrency=args.concurrency).run()
            wall = time.perf_counter() - t0
            chain_calls = _longest_chain_calls(outcome, plan, f"sqlite:///{tmp}/bench.db")
        calls = len(fake.requests)
        ideal = calls * args.delay / args.concurrency
        bound = max(ideal, chain_calls * args.delay)
        print(f"suite {args.suite} (skipped: {', '.join(sorted(skip)) or 'none'}): {outcome.ran} trials, {calls} calls "
              f"of {args.delay:g} s, concurrency {args.concurrency}, {len(outcome.failed)} failed")
        print(f"wall {wall:.1f} s; calls x delay / concurrency = {ideal:.1f} s; ratio {wall / ideal:.2f}")
        for line in outcome.failed[:3]:
            print(f"failed: {line.splitlines()[0][:300]}")
        if chain_calls:
            print(f"longest adaptive chain: {chain_calls} calls in a row = {chain_calls * args.delay:.0f} s; "
                  f"ratio to max(ideal, chain) {wall / bound:.2f}")
    finally:
        fake.release.set()
        fake.server.shutdown()
        fake.server.server_close()


def _longest_chain_calls(outcome, plan, db_url: str) -> int:
    """Model calls of the longest campaign seed: its attack-free trial and every attempt, one after another."""
    from navguard.scorecard.execute import record_tokens
    from navguard.store import Store

    store = Store(db_url)
    best = 0
    try:
        for index, result in outcome.campaigns.items():
            job = plan.jobs[index]
            ids = [job.campaign.config("none", job.seed, 0.0).trial_id()] + [a.trial_id for a in result.attempts]
            best = max(best, sum(record_tokens(store.load_trial(t))[2] for t in ids))
    finally:
        store.close()
    return best


if __name__ == "__main__":
    main()
