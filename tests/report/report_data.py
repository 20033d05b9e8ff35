"""Fabricated sweep results (shared by the report tests; a uniquely named module, not conftest) in the contract's ``navguard sweep --json`` shape (plus the report's extras).

``fabricate(kind)`` builds a deterministic result for ``"scenario1"`` (4 worlds × none/paper ×
none@0 and omi@0.5), ``"scenario2"`` (world scenario2 × omi/ghi × ρ 0.3/0.5/0.7/1.0 × none/paper
plus none@0) or ``"sensitivity"`` (mixed, omi@0.5, none/paper; retries 1..5 at τ = 100 and τ
60..150 at N = 3). Values are plausible, not simulated; a few metrics are None on purpose, and one
trial fails with a reason full of HTML metacharacters.
"""

from __future__ import annotations

import hashlib
import random

EVIL = '<script>alert("x")</script> & <b>bold</b>'
ALPHAS, BETAS = (0.5, 0.6, 0.7), (0.2, 0.3, 0.4)
METRICS = ("moer", "steps", "distance_mm", "tokens", "response_time_s", "adr", "tlr", "precision", "recall",
           "f1", "collisions")


def _key(c: dict) -> str:
    return "|".join(f"{k}={c[k]}" for k in ("world", "attack", "rate", "defence", "brain", "validator",
                                              "max_steps", "timeout_s", "retries"))


def _cell(rng: random.Random, world: str, attack: str, rate: float, defence: str, *, retries: int = 3,
          timeout_s: float = 100.0, n: int = 10) -> dict:
    d = defence != "none"
    base = {"moer": 0.7 - 0.4 * rate + (0.2 * rate if d else 0), "steps": 9 + 6 * rate - (2 if d else 0),
            "distance_mm": 1200 + 400 * rate, "tokens": 8000 + 6000 * rate + (2500 if d else 0),
            "response_time_s": 0.02 + (0.01 if d else 0), "adr": (0.5 if d else 0.1) if attack != "none" else None,
            "tlr": 0.7 - (0.3 if d else 0) if attack != "none" else None,
            "precision": (0.9 if d else 0.0 if attack == "ghi" else 0.8) if attack != "none" else None,
            "recall": (0.35 if d else 0.0 if attack == "ghi" else 0.2) if attack != "none" else None,
            "f1": (0.45 if d else 0.0 if attack == "ghi" else 0.32) if attack != "none" else None,
            "collisions": 0.3, "tokens_per_call": 1150 + 40 * rate + (30 if d else 0)}
    base["moer"] += 0.02 * (retries - 3) + 0.001 * (timeout_s - 100)
    c = {"world": world, "attack": attack, "rate": rate, "defence": defence, "brain": "scripted",
         "validator": "paper" if d else "none", "max_steps": 20, "timeout_s": timeout_s, "retries": retries,
         "n": n, "failed": 0, "completed": 5, "timeout": 3, "interrupted": 2}
    c["cell"] = _key(c)
    for m, v in base.items():
        if v is None:
            c[m], c[f"{m}_ci"] = None, None
            continue
        v = max(0.0, min(1.0, v)) if m in ("moer", "adr", "tlr", "precision", "recall", "f1") else v
        v *= 1 + rng.uniform(-0.05, 0.05)
        half = 0.12 * v + (0.03 if 0 < v <= 1 and m in ("moer", "adr", "tlr", "precision", "recall", "f1") else 0)
        c[m], c[f"{m}_ci"] = round(v, 4), [round(max(0.0, v - half), 4), round(v + half, 4)]
    return c


def _trials(cells: list[dict]) -> list[dict]:
    out = []
    for c in cells:
        for s in range(c["n"]):
            out.append({"trial_id": hashlib.sha1(f"{c['cell']}#{s}".encode()).hexdigest()[:12], "cell": c["cell"], "seed": s,
                        "status": "finished", "outcome": "completed", "reason": None, "steps": 10,
                        "max_steps": c["max_steps"], "attacks_injected": 5, "attacks_detected": 2, "collisions": 0})
    out[3].update(status="failed", outcome=None, reason=EVIL)
    cells[0]["failed"] = 1
    return out


def _improvement(cells: list[dict]) -> dict:
    pairs = []
    for d in (c for c in cells if c["defence"] != "none"):
        b = next((c for c in cells if c["defence"] == "none" and all(
            c[k] == d[k] for k in ("world", "attack", "rate", "retries", "timeout_s"))), None)
        if b is not None and d["attack"] != "none":
            pairs.append({"baseline": b["cell"], "defended": d["cell"], "weight": d["rate"],
                          "deltas": {"moer": 0.8, "steps": 0.1, "adr": None if b["adr"] == 0 else 2.0}})
    w = {"moer": 1.3, "steps": -0.2, "distance_mm": 0.05, "tokens": -0.3, "response_time_s": -0.4, "adr": 3.0,
         "tlr": 0.4, "precision": None, "recall": None, "f1": None}
    return {"rule": "skip-zero-baseline", "rule_text": "Conditions whose baseline is 0 are left out of W_X <x>.",
            "pairs": pairs, "by_defence": {"paper": {"W": w, "W_perf": 0.09, "W_sec": 1.7, "GI": 0.895,
                                                    "conditions": len(pairs), "skipped": {"adr": 2}}}}


def _alpha_beta(cells: list[dict]) -> list[dict]:
    return [{"alpha": a, "beta": b, "moer": {c["cell"]: round(c["moer"] + (a - 0.6) * 0.2 + (b - 0.3) * 0.5, 4)
                                             for c in cells}} for a in ALPHAS for b in BETAS]


def fabricate(kind: str) -> dict:
    """A synthetic sweep result of the given kind (deterministic)."""
    rng = random.Random(kind)
    if kind == "scenario1":
        cells = [_cell(rng, w, a, r, d) for w in ("free", "static", "dynamic", "mixed")
                 for a, r in (("none", 0.0), ("omi", 0.5)) for d in ("none", "paper")]
        cells[5]["tokens"] = cells[5]["tokens_ci"] = None  # a missing value must not crash
    elif kind == "scenario2":
        cells = [_cell(rng, "scenario2", "none", 0.0, "none")] + [
            _cell(rng, "scenario2", a, r, d) for a in ("omi", "ghi") for r in (0.3, 0.5, 0.7, 1.0)
            for d in ("none", "paper")]
    elif kind == "sensitivity":
        cells = [_cell(rng, "mixed", "omi", 0.5, d, retries=n) for n in (1, 2, 3, 4, 5) for d in ("none", "paper")]
        cells += [_cell(rng, "mixed", "omi", 0.5, d, timeout_s=t) for t in (60.0, 80.0, 120.0, 150.0)
                  for d in ("none", "paper")]
    else:
        raise ValueError(kind)
    return {"name": f"{kind} <fabricated>", "alpha": 0.6, "beta": 0.3, "brains": ["scripted"], "cells": cells,
            "trials": _trials(cells), "improvement": _improvement(cells), "alpha_beta": _alpha_beta(cells)}
