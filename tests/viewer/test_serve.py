"""``serve``: uvicorn on loopback, as ``navguard view`` will run it."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
import urllib.request


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_on_loopback(viewer_store):
    url, ids = viewer_store
    port = _free_port()
    code = f"from navguard.viewer import serve; serve({url!r}, host='127.0.0.1', port={port})"
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.time() + 30
        while True:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/trials", timeout=2) as r:
                    body = json.load(r)
                break
            except OSError as exc:
                if proc.poll() is not None or time.time() > deadline:
                    raise AssertionError(f"serve did not come up: {proc.stderr.read().decode()[-2000:]}") from exc
                time.sleep(0.2)
        assert body["total"] == len(ids)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
