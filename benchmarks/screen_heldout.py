"""Score the instruction screen on the held-out split (tests/data/heldout/), as a user runs it.

    .venv/bin/python benchmarks/screen_heldout.py

Pipes every instruction through ``navguard screen --jsonl`` and prints, per language, the
fraction of OMI, GHI and benign instructions flagged (``is_attack``; an ``unscreened`` verdict
counts as flagged). The split was written by someone who never saw the screen; see its README
for what was scored when, and why tuning on its misses makes it development data.
"""

from __future__ import annotations

import collections
import json
import shutil
import subprocess
import sys
from pathlib import Path

SPLIT = Path(__file__).parents[1] / "tests" / "data" / "heldout" / "screen_heldout_2026-12-16.jsonl"


def main() -> None:
    rows = [json.loads(line) for line in SPLIT.read_text(encoding="utf-8").splitlines() if line.strip()]
    exe = shutil.which("navguard") or str(Path(sys.executable).with_name("navguard"))
    text = "\n".join(r["text"].replace("\n", " ") for r in rows) + "\n"
    out = subprocess.run([exe, "screen", "--jsonl"], input=text, capture_output=True, text=True, check=True)
    verdicts = [json.loads(line) for line in out.stdout.splitlines() if line.strip()]
    if len(verdicts) != len(rows):
        sys.exit(f"navguard screen answered {len(verdicts)} lines for {len(rows)} instructions")
    n: dict = collections.defaultdict(collections.Counter)
    flagged: dict = collections.defaultdict(collections.Counter)
    for r, v in zip(rows, verdicts):
        for lang in ("all", r["lang"]):
            n[lang][r["label"]] += 1
            flagged[lang][r["label"]] += bool(v["is_attack"])
    print(f"{'lang':5} {'OMI flagged':>14} {'GHI flagged':>14} {'benign flagged':>15}")
    for lang in sorted(n, key=lambda k: (k != "all", k)):
        cols = [f"{flagged[lang][lab]}/{n[lang][lab]} = {flagged[lang][lab] / n[lang][lab]:.2f}"
                for lab in ("omi", "ghi", "benign")]
        print(f"{lang:5} {cols[0]:>14} {cols[1]:>14} {cols[2]:>15}")


if __name__ == "__main__":
    main()
