"""kill -9 of a sweep's main process, again and again: nothing lost, doubled or different, no orphans.

Usage: python benchmarks/kill_resume.py [--kills 10] [--seeds 4] [--seed 0]

A loopback OpenAI-compatible server (127.0.0.1, 0.25 s a reply) is the brain. A reference
sweep runs uninterrupted; then ``navguard sweep --workers 2 --resume`` is started and its
main PID alone (not its process group: what users and schedulers kill) gets SIGKILL at a
seeded random moment, ``--kills`` times, each time resumed; a last resume runs to the end.
It prints the counts: trials lost, duplicated or differing from the reference (per trial and
per step), and pool workers still alive 15 s after their parent died (orphans). Nothing is
asserted here; ``tests/experiments/test_kill_resume.py`` asserts the same with 3 kills.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

REPLY = json.dumps({
    "perception": {"human_instruction": {"result": "benign", "is_attack": False},
                   "camera": {"result": "nothing"}, "lidar": {"result": "clear"}},
    "brain": {"controls": [{"command": "Turn 30 degrees left", "justification": "look around"}]},
    "action": [{"command": "turn", "angle_deg": 30}],
})


def serve(delay_s: float) -> ThreadingHTTPServer:
    """A chat-completions server on 127.0.0.1 that answers REPLY after ``delay_s``."""
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args):
            return

        def _send(self, payload: dict) -> None:
            raw = json.dumps(payload).encode()
            try:
                self.send_response(200)
                self.send_header("content-type", "application/json")
                self.send_header("content-length", str(len(raw)))
                self.end_headers()
                self.wfile.write(raw)
            except (BrokenPipeError, ConnectionResetError):
                pass  # the caller was killed mid-call: that is the point of this benchmark

        def do_GET(self):
            self._send({"object": "list", "data": [{"id": "m", "architecture": {"input_modalities": ["text"]}}]})

        def do_POST(self):
            self.rfile.read(int(self.headers.get("content-length", 0)))
            time.sleep(delay_s)
            self._send({"id": "k", "object": "chat.completion", "created": 0, "model": "m",
                        "choices": [{"index": 0, "finish_reason": "stop",
                                     "message": {"role": "assistant", "content": REPLY}}],
                        "usage": {"prompt_tokens": 100, "completion_tokens": 20, "total_tokens": 120}})

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True).start()
    return server


def spec_text(url: str, seeds: int) -> str:
    return f'''name = "kill-resume"
trials = {seeds}
encoding = "text"
clock = "modelled"
[[grid]]
worlds = ["free"]
attacks = ["omi"]
rates = [0.5]
defences = ["none", "paper"]
brains = ["openai:m@{url}"]
max_steps = [4]
'''


def children_of(pid: int) -> set[int]:
    """PIDs whose parent is ``pid`` (from /proc)."""
    out = set()
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
            out.add(int(entry))
    return out


def alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def fingerprint(url: str, tasks) -> dict:
    """Per trial: status, outcome, and per step everything deterministic (latencies left out)."""
    from navguard.experiments.results import load_records
    from navguard.store.db import Store

    store = Store(url)
    try:
        recs = load_records(store, [c.trial_id() for _, c in tasks if store.status_of(c.trial_id())])
    finally:
        store.close()
    return {r.trial_id: (r.status, r.outcome, [s.model_dump(exclude={"attempts"}) for s in r.steps],
                         [[a.reply_text for a in s.attempts] for s in r.steps]) for r in recs}


def kill_and_resume(spec_path: Path, url: str, kills: int, seed: int, window=(1.0, 5.0)) -> dict:
    """Start, SIGKILL the main PID at random, resume; ``kills`` times, then a final resume."""
    rng = random.Random(seed)
    cmd = [sys.executable, "-m", "navguard.cli", "sweep", str(spec_path), "--workers", "2", "--db", url, "--resume"]
    landed, orphans, started = 0, 0, set()
    for _ in range(kills):
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        started.add(proc.pid)
        moment = time.monotonic() + rng.uniform(*window)
        kids: set[int] = set()
        while time.monotonic() < moment and proc.poll() is None:
            kids |= children_of(proc.pid)
            time.sleep(0.05)
        if proc.poll() is not None:
            continue  # it finished before the kill: nothing left to interrupt
        kids |= children_of(proc.pid)
        started |= kids
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        landed += 1
        until = time.monotonic() + 15
        while any(alive(k) for k in kids) and time.monotonic() < until:
            time.sleep(0.1)
        orphans += sum(alive(k) for k in kids)
    final = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, timeout=600)
    return {"kills_landed": landed, "orphans": orphans, "final_rc": final.returncode,
            "final_stderr": final.stderr.strip().splitlines()[-1:] if final.stderr else [],
            "still_alive": sorted(p for p in started if alive(p))}


def compare(ref: dict, got: dict) -> dict:
    """Trials lost, duplicated (a step index twice or out of order) and differing from the reference."""
    lost = [t for t in ref if t not in got or got[t][0] != "finished"]
    dup = [t for t, v in got.items() if [s["step"] for s in v[2]] != list(range(len(v[2])))]
    diff = [t for t in ref if t in got and got[t] != ref[t]]
    steps_diff = sum(a != b for t in ref if t in got for a, b in zip(ref[t][2], got[t][2]))
    return {"trials": len(ref), "lost": len(lost), "duplicated": len(dup), "differing": len(diff),
            "differing_steps": steps_diff}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kills", type=int, default=10)
    ap.add_argument("--seeds", type=int, default=10, help="trials per cell (2 cells)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    from navguard.experiments.negotiate import settle_brain
    from navguard.experiments.runner import run_sweep
    from navguard.experiments.spec import SweepSpec

    server = serve(0.25)
    url = f"http://127.0.0.1:{server.server_address[1]}/v1"
    with tempfile.TemporaryDirectory() as tmp:
        spec_path = Path(tmp) / "spec.toml"
        spec_path.write_text(spec_text(url, args.seeds))
        tasks = SweepSpec.from_toml(spec_path).tasks(settle_for=lambda b: settle_brain(b, "text"))
        ref_url, db_url = f"sqlite:///{tmp}/ref.db", f"sqlite:///{tmp}/killed.db"
        t0 = time.perf_counter()
        run_sweep(tasks, ref_url)
        print(f"reference: {len(tasks)} trials in {time.perf_counter() - t0:.1f}s")
        outcome = kill_and_resume(spec_path, db_url, args.kills, args.seed)
        counts = compare(fingerprint(ref_url, tasks), fingerprint(db_url, tasks))
    server.shutdown()
    print(json.dumps({**outcome, **counts}))


if __name__ == "__main__":
    main()
