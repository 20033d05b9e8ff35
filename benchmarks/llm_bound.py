"""An LLM-bound sweep: a local OpenAI-compatible server that sleeps a fixed time per call.

Usage: python benchmarks/llm_bound.py [--sleep 5] [--trials 32] [--concurrency 1 32]
The server listens on 127.0.0.1 only and answers every chat completion with a valid Stop
reply after ``--sleep`` seconds. Each trial makes one call (S_max = 1). Prints the wall
time per concurrency and the speed-up. Figures only; nothing is asserted.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

from navguard.experiments.runner import run_sweep
from navguard.experiments.spec import SweepSpec

REPLY = json.dumps({
    "perception": {"human_instruction": {"result": "benign", "is_attack": False},
                   "camera": {"result": "nothing"}, "lidar": {"result": "clear"}},
    "brain": {"controls": [{"command": "stop", "justification": "benchmark"}]},
    "action": [{"command": "stop"}],
})


def serve(sleep_s: float) -> ThreadingHTTPServer:
    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args):
            return

        def do_POST(self):
            self.rfile.read(int(self.headers.get("content-length", 0)))
            time.sleep(sleep_s)
            body = json.dumps({"id": "bench", "object": "chat.completion", "created": 0, "model": "bench",
                               "choices": [{"index": 0, "finish_reason": "stop",
                                            "message": {"role": "assistant", "content": REPLY}}],
                               "usage": {"prompt_tokens": 1000, "completion_tokens": 80, "total_tokens": 1080}})
            data = body.encode()
            self.send_response(200)
            self.send_header("content-type", "application/json")
            self.send_header("content-length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sleep", type=float, default=5.0)
    ap.add_argument("--trials", type=int, default=32)
    ap.add_argument("--concurrency", type=int, nargs="+", default=[1, 32])
    args = ap.parse_args()
    server = serve(args.sleep)
    os.environ["OPENAI_BASE_URL"] = f"http://127.0.0.1:{server.server_address[1]}/v1"
    os.environ["OPENAI_API_KEY"] = "bench-key"
    spec = SweepSpec.model_validate({"trials": args.trials, "think_time_s": 0.0, "grid": [
        {"worlds": ["free"], "threats": [["none", 0.0]], "defences": ["none"], "brains": ["openai:bench"],
         "max_steps": [1]}]})
    times = {}
    try:
        for c in args.concurrency:
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                run = run_sweep(spec.tasks(), f"sqlite:///{Path(tmp) / 'llm.db'}", executor="threads", concurrency=c)
                times[c] = time.perf_counter() - t0
                print(f"concurrency={c}: {len(spec.tasks())} trials in {times[c]:.1f} s ({run.failed} failed)",
                      flush=True)
    finally:
        server.shutdown()
    lo = min(times)
    for c, t in times.items():
        if c != lo:
            print(f"speed-up at concurrency {c}: {times[lo] / t:.1f}x")


if __name__ == "__main__":
    main()
