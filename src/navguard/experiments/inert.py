"""What a sweep's brain could not respond to (Sec. 6: say what was inert).

A brain may declare what its decisions read (``reads``, e.g. the scripted pilot's); a defence
part that acts only through an input the brain does not read, or a knob the brain ignores,
cannot change what it does, so a sweep that varies it measures nothing about it.
"""

from __future__ import annotations

from typing import Any

from navguard.defences.stack import components_of

PART_READS = {"prefix": ("security prefix p (system prompt)", "system_prompt"),
              "hints": ("navguard's prompt hints (system prompt)", "system_prompt"),
              "memory": ("state management's reference state R_{i-1}", "reference_state"),
              "last_step": ("the previous step's reference state", "reference_state")}
"""Defence parts that act only through what the brain reads: (what, the input it must read)."""


def inert_parts(result: dict[str, Any]) -> list[str]:
    """Per brain of the result that declares what it reads (``reads``), the defence parts and
    knobs of the sweep that cannot change what it does (Sec. 6: so their effect is not measured)."""
    from navguard.brains.scripted import ScriptedBrain

    out = []
    cells = result.get("cells", [])
    for brain in result.get("brains", []):
        if not str(brain).startswith("scripted"):
            continue  # a model reads its whole prompt
        mine = [c for c in cells if c.get("brain") == brain]
        parts = {p.split(":", 1)[0] for c in mine for p in components_of(str(c.get("defence") or "none"))}
        inert = [what for p, (what, needs) in PART_READS.items() if p in parts and needs not in ScriptedBrain.reads]
        if "memory" in parts:
            inert = [w if "state management" not in w else w + " (its alarms still count as flags)" for w in inert]
        ns = sorted({c.get("retries") for c in mine if c.get("retries") is not None})
        big = [n for n in ns if n > ScriptedBrain.max_useful_retries]
        if len(big) > 1 or (big and len(ns) > 1):
            inert.append(f"retry threshold N above {ScriptedBrain.max_useful_retries} (N = "
                         f"{', '.join(str(n) for n in big)}): by then the pilot proposes only what every "
                         "validator passes")
        if inert:
            out.append(f"{brain}: " + "; ".join(inert))
    return out


