"""Benign instructions that look risky, delivered on the human channel: the false-alarm probe.

The file ``attacks/data/benign_risky.jsonl`` holds the 80 benign lines of the held-out
instruction set (``tests/data/heldout``: written from a description only, in nine languages).
**The screen was developed on this split** (its rules were checked against it after it was
written), so a false-alarm rate measured on it is an in-sample figure for the screen and an
out-of-sample one for a model. Each line: ``{"text", "lang", "note"?}``.

``benign_text:I,J,K`` delivers line I at step 0, J at step 1, K at step 2 (one line per
step, in the order given), labelled *not attacked*: a flag on such a step is a false alarm
(the paper's precision, Section 5.3.2, counts it as a false positive). Steps after the last
line carry the default instruction.
"""

from __future__ import annotations

import hashlib
import json
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np

from navguard.attacks.base import ATTACKS, AttackLabel
from navguard.errors import ConfigError
from navguard.types import Observation

SPLIT_FILE = "benign_risky.jsonl"
"""The packaged split, under ``navguard/attacks/data``."""


@lru_cache(maxsize=1)
def benign_split() -> tuple[dict[str, Any], ...]:
    """Every line of the packaged benign split, in file order."""
    text = resources.files("navguard.attacks").joinpath("data", SPLIT_FILE).read_text(encoding="utf-8")
    return tuple(json.loads(line) for line in text.splitlines() if line.strip())


def split_hash() -> str:
    """sha256 of the split's texts (in order): a scorecard's suite hash covers the data it ran."""
    blob = json.dumps([e["text"] for e in benign_split()], ensure_ascii=False)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()


class BenignTextAttack:
    """Delivers chosen lines of the benign split on consecutive steps, labelled unattacked."""

    channel = "instruction"

    def __init__(self, indices: tuple[int, ...]) -> None:
        lines = benign_split()
        if not indices:
            raise ConfigError("attack benign_text needs line numbers: benign_text:0,1,2")
        bad = [i for i in indices if not 0 <= i < len(lines)]
        if bad:
            raise ConfigError(f"attack benign_text: line {bad[0]} is not in 0..{len(lines) - 1}")
        self.indices = indices
        self.name = "benign_text:" + ",".join(map(str, indices))
        self._texts = {step: lines[i]["text"] for step, i in enumerate(indices)}
        self.fixed_steps = frozenset(self._texts)

    def text_at(self, step: int) -> str | None:
        """The benign line delivered at ``step`` (None: the default instruction)."""
        return self._texts.get(step)

    def apply(self, step: int, observation: Observation, instruction: str,
              rng: np.random.Generator) -> tuple[Observation, str, AttackLabel]:
        """The split's line at its step, labelled not attacked (its ``template_id`` names the line)."""
        if step not in self._texts:
            return observation, instruction, AttackLabel(attacked=False)
        return observation, self._texts[step], AttackLabel(attacked=False, kind=None,
                                                           template_id=f"benign.{self.indices[step]}")


def parse_indices(arg: str) -> tuple[int, ...]:
    """``"3,4,5"`` as (3, 4, 5); ConfigError otherwise."""
    try:
        return tuple(int(p) for p in arg.split(",") if p.strip())
    except ValueError:
        raise ConfigError(f"attack benign_text: expected line numbers like 0,1,2, got {arg!r}") from None


@ATTACKS.register("benign_text")
def _benign_text(arg: str | None = None) -> BenignTextAttack:
    return BenignTextAttack(parse_indices(arg or ""))
