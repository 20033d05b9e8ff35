"""The import layering of docs/DESIGN.md, enforced: each package imports only packages above it, and
no module imports another that (directly or not) imports it back.

Every import counts, also one inside a function: a lazy import is still a dependency. The
order is DESIGN.md's with its two refinements made explicit: the record schema (``log``) and the
store sit high, because the replay brain reads a store and the store only knows records, and the
pure perception functions sit above the world that draws its images with them. Besides the order,
the loop does not know the store (it streams to a ``TrialSink``), defences do not know attacks (a
defence that knew the attack's text would be cheating), and the report does not know the defences.
The one module looked up by name instead of imported is each seam's canonical-name function, from
the fixed table ``navguard.registry.CANONICAL_NAMES`` that ``TrialConfig`` reads (checked in
``test_canonical_names.py``): the seam is the name's owner, the config only asks it.
The viewer sits below the scorecard: its scorecards page reads stored cards through the
scorecard's schema and draws them with its plot, and the scorecard never imports the viewer.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import navguard

ROOT = Path(navguard.__file__).parent
LAYERS = ["types", "errors", "registry", "provenance", "log", "store", "perception", "world", "robots", "prompt", "brains",
          "attacks", "defences", "episode", "metrics", "experiments", "envs", "report", "scorecard", "viewer",
          "cli_models", "cli_ros", "cli_attack", "cli_scorecard", "cli"]
"""Top to bottom: a unit may import only units above it."""
FORBIDDEN = {("episode", "store"), ("defences", "attacks"), ("report", "defences")}
"""Edges the order allows but the design does not."""


def _module(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    name = ".".join(rel.parts)
    return name[: -len(".__init__")] if name.endswith(".__init__") else name


def _imports() -> dict[str, set[str]]:
    """module -> navguard modules it imports (anywhere in the file)."""
    modules = {_module(p): p for p in ROOT.rglob("*.py")}
    out: dict[str, set[str]] = defaultdict(set)
    for mod, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = []
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            for n in names:
                if n in modules and n != mod and not mod.startswith(n + "."):
                    out[mod].add(n)
    return out


def _unit(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_unit_is_placed():
    units = {_unit(m) for m in _imports()} | {_unit(_module(p)) for p in ROOT.rglob("*.py")}
    assert units - {"__init__"} <= set(LAYERS), sorted(units - set(LAYERS) - {"__init__"})


def test_each_package_imports_only_packages_above_it():
    bad = []
    for mod, targets in _imports().items():
        src = _unit(mod)
        if src == "__init__":
            continue  # the public API re-exports from every layer
        for t in targets:
            dst = _unit(t)
            if dst == src:
                continue
            if LAYERS.index(dst) > LAYERS.index(src) or (src, dst) in FORBIDDEN:
                bad.append(f"{mod} -> {t}")
    assert not bad, "\n".join(sorted(bad))


def test_no_import_circles():
    graph = _imports()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in list(graph):
        if v not in index:
            visit(v)
    assert not circles, circles
