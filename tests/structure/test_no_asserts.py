"""No ``assert`` statement guards behaviour in src/: ``python -O`` strips them, so a guard written
as an assert is no guard (Gymnasium's step after the end of an episode once hung for ever that way).

The check parses every module (an ``assert`` inside a string or a comment does not count).
``PENDING`` names the few that remain in modules owned elsewhere: type-narrowing asserts after a
check that already returned, to be replaced by an explicit test; each entry must still hold an
assert, so the list can only shrink.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"
PENDING = {
    "navguard/defences/validators.py": 1,  # after super().check approved a Move, which needs a scan
    "navguard/defences/validation.py": 1,  # after scan_problem(None) returned a problem
}


def _asserts() -> dict[str, list[int]]:
    found: dict[str, list[int]] = {}
    for path in sorted(SRC.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        lines = [node.lineno for node in ast.walk(tree) if isinstance(node, ast.Assert)]
        if lines:
            found[path.relative_to(SRC).as_posix()] = lines
    return found


def test_no_assert_statements_in_src():
    found = _asserts()
    unexpected = {f: lines for f, lines in found.items() if len(lines) > PENDING.get(f, 0)}
    assert not unexpected, f"assert statements in src (use an explicit check that raises): {unexpected}"


def test_the_pending_list_only_shrinks():
    found = _asserts()
    stale = [f for f in PENDING if f not in found]
    assert not stale, f"no assert left in {stale}: remove them from PENDING"
