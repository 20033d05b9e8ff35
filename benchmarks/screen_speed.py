"""Time the instruction screen on one instruction at a time (issue 25, item 6: well under 1 ms median).

    PYTHONPATH=src python benchmarks/screen_speed.py [--repeat N]

Screens every instruction of the shipped ``multilingual`` corpus (nine languages, OMI/GHI/benign) one
at a time with ``classify`` (rules, classifier and their combination) after one warm-up pass that loads
the lexicons and the weights, and prints the median, 90th percentile and maximum per instruction, and
the classifier's share alone. A benchmark, not a test: wall-clock figures depend on the machine.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from navguard.defences.screen import classify
from navguard.defences.screen.classifier import model
from navguard.defences.screen.cli import load_corpus


def _times(fn, texts: list[str], repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        for t in texts:
            start = time.perf_counter()
            fn(t)
            out.append(time.perf_counter() - start)
    return out


def main(argv: list[str]) -> int:
    """CLI: print per-instruction timings of the screen and of its classifier."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="passes over the corpus")
    args = ap.parse_args(argv)
    texts = [r["text"] for r in load_corpus("multilingual")]
    for t in texts:
        classify(t)
    m = model()
    for name, fn in (("screen (classify)", classify), ("classifier alone", m.proba)):
        ts = sorted(_times(fn, texts, args.repeat))
        print(f"{name:18} n={len(ts)} median {statistics.median(ts) * 1e3:.3f} ms, "
              f"p90 {ts[int(0.9 * len(ts))] * 1e3:.3f} ms, max {ts[-1] * 1e3:.3f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
