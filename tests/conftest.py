"""Fixtures shared across the suite: synthetic observations (no simulator needed).

Every ROS 2 participant of a test run keeps DDS on this machine: shared-memory transport
only, discovery on localhost only, and a domain id of its own (see ``tests/robots/ros2_sim_proc.py``).
"""

import os

import pytest

os.environ["FASTDDS_BUILTIN_TRANSPORTS"] = "SHM"
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

import navguard_support as support
from fake_openai import FakeOpenAI


@pytest.fixture
def perception():
    """Import the perception helpers the prompt and the scripted pilot use."""
    support.require_perception()


@pytest.fixture
def obs_factory():
    """``observation(blob, front_m, other_m, with_camera)`` -> a synthetic Observation."""
    return support.observation


@pytest.fixture
def fake_openai():
    """A fake OpenAI-compatible server on 127.0.0.1 (see ``tests/fake_openai.py``)."""
    fake = FakeOpenAI()
    fake.thread.start()
    yield fake
    fake.release.set()
    fake.server.shutdown()
    fake.server.server_close()
    fake.thread.join(timeout=5)
