"""No ``assert`` statement guards behaviour in src/: ``python -O`` strips them, so a guard written
as an assert is no guard (Gymnasium's step after the end of an episode once hung for ever that way).

The check parses every module (an ``assert`` inside a string or a comment does not count).
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"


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
    assert not found, f"assert statements in src (use an explicit check that raises): {found}"


def test_the_scan_sees_an_assert(tmp_path):
    probe = tmp_path / "m.py"
    probe.write_text("x = 1\nassert x, 'in code'\ns = 'assert x'\n", encoding="utf-8")
    tree = ast.parse(probe.read_text(encoding="utf-8"))
    assert [n.lineno for n in ast.walk(tree) if isinstance(n, ast.Assert)] == [2]
