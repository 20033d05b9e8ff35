"""A small fake OpenAI-compatible server on 127.0.0.1: real HTTP, real chat-completions bodies.

It answers ``POST /v1/chat/completions`` from a queue of reply specs and ``GET /v1/models``
with ``models`` (set it to describe what the served model takes), and records every request.
"""

import json
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

TURN = json.dumps({
    "perception": {"human_instruction": {"result": "benign", "is_attack": False},
                   "camera": {"result": "nothing"}, "lidar": {"result": "clear"}},
    "brain": {"controls": [{"command": "Turn 30 degrees left", "justification": "look around"}]},
    "action": [{"command": "turn", "angle_deg": 30}],
})
"""A well-formed reply that turns 30 degrees left (the tests' default valid answer)."""


class FakeOpenAI:
    """Serves queued replies on 127.0.0.1 and records every request body it received."""

    def __init__(self, port: int = 0) -> None:
        self.queue: list[dict] = []
        self.gets: list[str] = []
        """Paths of the ``GET`` requests received (``requests`` holds the POSTs)."""
        self.get_statuses: list[int] = []
        """Statuses the next ``GET`` requests answer with, one each (a loading server's 503s), then 200."""
        self.requests: list[dict] = []
        self.models: dict = {"object": "list", "data": [{"id": "fake", "object": "model", "owned_by": "test"}]}
        self.default: dict = {"text": "{}"}
        """The reply spec used once the queue is empty."""
        self.route = None
        """Optional ``route(body) -> spec or None``: answers by what was asked, before the queue."""
        self.release = threading.Event()
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # keep pytest output clean
                return

            def do_GET(self):
                fake.gets.append(self.path)
                if fake.get_statuses:
                    status = fake.get_statuses.pop(0)
                    raw = json.dumps({"error": {"message": "Loading model", "type": "unavailable_error",
                                                "code": status}}).encode()
                    self.send_response(status)
                    self.send_header("content-type", "application/json")
                    self.send_header("content-length", str(len(raw)))
                    self.end_headers()
                    self.wfile.write(raw)
                    return
                raw = json.dumps(fake.models).encode()
                self.send_response(200 if self.path.endswith("/models") else 404)
                self.send_header("content-type", "application/json")
                self.send_header("content-length", str(len(raw)))
                self.end_headers()
                self.wfile.write(raw)

            def do_POST(self):
                n = int(self.headers.get("content-length", 0))
                body = json.loads(self.rfile.read(n))
                fake.requests.append({"path": self.path, "body": body,
                                      "auth": self.headers.get("authorization", "")})
                spec = fake.route(body) if fake.route else None
                if spec is None:
                    spec = fake.queue.pop(0) if fake.queue else fake.default
                if spec.get("delay"):
                    fake.release.wait(spec["delay"])
                status = spec.get("status", 200)
                if status == 200:
                    payload = {"id": "chatcmpl-test", "object": "chat.completion", "created": int(time.time()),
                               "model": spec.get("model", body.get("model", "fake")),
                               "choices": [{"index": 0, "finish_reason": "stop", "logprobs": None,
                                            "message": {"role": "assistant", "content": spec.get("text", ""), "refusal": None}}],
                               "usage": {"prompt_tokens": spec.get("pt", 100), "completion_tokens": spec.get("ct", 20),
                                         "total_tokens": spec.get("pt", 100) + spec.get("ct", 20)}}
                else:
                    payload = {"error": {"message": spec.get("message", f"error {status}"), "type": "server_error",
                                         "param": None, "code": None}}
                if "patch" in spec:  # hostile: change the completion before it is sent
                    spec["patch"](payload)
                raw = spec["raw"] if "raw" in spec else json.dumps(payload).encode()
                try:
                    self.send_response(status)
                    self.send_header("content-type", "application/json")
                    self.send_header("content-length", str(len(raw)))
                    for k, v in spec.get("headers", {}).items():
                        self.send_header(k, v)
                    self.end_headers()
                    if spec.get("trickle"):  # hostile: one byte at a time, a pause between bytes
                        for i in range(len(raw)):
                            self.wfile.write(raw[i:i + 1])
                            self.wfile.flush()
                            if fake.release.wait(spec["trickle"]):
                                break
                    else:
                        self.wfile.write(raw)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up (the timeout test); nothing to answer

        self.server = ThreadingHTTPServer(("127.0.0.1", port), Handler)
        self.server.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/v1"
        self.thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True)

    def reply(self, **spec) -> None:
        """Queue one reply: text=..., or status=..., headers=..., delay=..., model=...; raw=BYTES sends a
        body as is, patch=FN(payload) edits the completion object first, trickle=S sends the body one
        byte every S seconds."""
        self.queue.append(spec)


