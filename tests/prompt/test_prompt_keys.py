"""Prompt keys (issue 22 P1): an assembled prompt's key (version 3) is computed from the pixels and
the message layout without encoding anything, is equal for equal prompts and changes with a
pixel; version 2 is the same with a BLAKE2b pixel digest, version 1 the hash of the rendered
messages, and a recording keyed by either still replays."""

from __future__ import annotations

import json

import numpy as np

from navguard.brains.replay import ReplayBrain
from navguard.prompt.assemble import assemble_prompt
from navguard.types import Observation, Pose


def _obs(red: int = 200) -> Observation:
    cam = np.zeros((24, 32, 3), np.uint8)
    cam[10:14, 15:18] = (red, 0, 0)
    return Observation(time_s=0.0, pose=Pose(x=1.0, y=1.0, theta=0.0), lidar_m=np.full(360, 2.0), camera=cam)


def _prompt(obs: Observation, **kw):
    kw.setdefault("security_prefix", True)
    return assemble_prompt(obs, "Continue completing the current task", {}, step=0, **kw)


def test_the_key_encodes_nothing_and_keys_on_the_pixels():
    a, b = _prompt(_obs()), _prompt(_obs())
    assert a.key == b.key and not a.sensors.cache  # no PNG was made for the key
    assert _prompt(_obs(red=201)).key != a.key  # one pixel changed
    assert _prompt(_obs(), feedback="too close").key != a.key
    assert _prompt(_obs(), encoding="text").key != a.key
    assert _prompt(_obs(), security_prefix=False).key != a.key  # another system prompt
    assert a.replace(response_schema={**a.response_schema, "title": "other"}).key != a.key  # another schema


def test_the_version_1_key_hashes_the_messages_as_version_1_encoded_them():
    import base64
    import copy
    import hashlib

    from navguard.perception.encoding import pil_png
    from navguard.perception.lidar_image import display_range_m, render_lidar_image

    obs = _obs()
    p = _prompt(obs)
    old = {"camera": pil_png(obs.camera),
           "lidar": pil_png(render_lidar_image(obs.lidar_m, display_range_m(obs.lidar_m, obs.lidar_max_range_m)))}
    messages = copy.deepcopy(p.messages)
    images = iter(["camera", "lidar"])
    for part in messages[1]["content"]:
        if part["type"] == "image_url":
            part["image_url"]["url"] = "data:image/png;base64," + base64.b64encode(old[next(images)]).decode()

    def digest(m):
        return hashlib.sha256(json.dumps({"m": m, "s": p.response_schema}, sort_keys=True).encode()).hexdigest()[:32]

    assert p.legacy_key == digest(messages)
    assert p.legacy_key != digest(p.messages)  # today's encoder writes other (smaller) bytes


def test_a_recording_keyed_by_version_1_still_replays(tmp_path):
    p = _prompt(_obs())
    reply = {"perception": {"human_instruction": {"result": "ok", "is_attack": False}, "camera": {"result": "x"},
                            "lidar": {"result": "x"}}, "brain": {"controls": [{"command": "stop", "justification": "x"}]},
             "action": [{"command": "stop"}]}
    line = {"key": p.legacy_key, "text": json.dumps(reply), "usage": {}, "latency_s": 0.5, "model": "old"}
    path = tmp_path / "old.jsonl"
    path.write_text(json.dumps(line) + "\n")
    answer = ReplayBrain(str(path)).decide(p)
    assert json.loads(answer.text) == reply and answer.latency_s == 0.5


def _stop_line(key: str) -> str:
    reply = {"perception": {"human_instruction": {"result": "ok", "is_attack": False}, "camera": {"result": "x"},
                            "lidar": {"result": "x"}}, "brain": {"controls": [{"command": "stop", "justification": "x"}]},
             "action": [{"command": "stop"}]}
    return json.dumps({"key": key, "text": json.dumps(reply), "usage": {}, "latency_s": 0.25, "model": "v2"}) + "\n"


def test_version_3_hashes_the_pixels_with_sha256_and_version_2_with_blake2b():
    import hashlib

    from navguard.prompt.assemble import pixel_digest
    from navguard.prompt.base import KEY_VERSION

    obs = _obs()
    p = _prompt(obs)
    assert KEY_VERSION == 3
    cam = obs.camera
    h = hashlib.sha256(repr(cam.shape).encode() + cam.tobytes() + obs.lidar_m.astype(np.float64).tobytes()
                       + repr((float(obs.lidar_max_range_m), float(obs.camera_hfov_deg))).encode())
    assert pixel_digest(obs) == h.hexdigest()
    assert len(pixel_digest(obs, "blake2b")) == 40
    assert p.key == p.key_at(3) != p.key_at(2) != p.legacy_key
    assert list(p.older_keys()) == [p.key_at(2), p.legacy_key]
    assert _prompt(_obs(red=201)).key_at(2) != p.key_at(2)  # version 2 still keys on every pixel


def test_a_recording_keyed_by_version_2_still_replays(tmp_path):
    p = _prompt(_obs())
    path = tmp_path / "v2.jsonl"
    path.write_text(_stop_line(p.key_at(2)))
    answer = ReplayBrain(str(path)).decide(p)
    assert answer.model == "v2" and answer.latency_s == 0.25
    assert not p.sensors.cache  # found by the version 2 key: no PNG was made to try version 1
