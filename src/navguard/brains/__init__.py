"""The Brain seam: protocol, registry and backends (imported lazily by name)."""

from navguard.brains import factory as _factory  # noqa: F401  registers backends; SDKs load lazily
from navguard.brains.base import BRAINS, Brain, BrainReply, Prompt, Usage

__all__ = ["BRAINS", "Brain", "BrainReply", "Prompt", "Usage"]
