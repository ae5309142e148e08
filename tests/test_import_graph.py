"""The house's import graph, read from the source (``ast``, nothing imported): no cycles, no back-edges
between the layers, no private (``_name``) import across files, nothing shipped importing the synthetic
generator.

Every ``import`` counts, also one inside a function (a lazy import hides a cycle from Python, not from
the reader). The layers, lowest first:

- ``core``: ``dance_keypose/core/`` (pure numpy/scipy): imports only the core;
- ``shared``: ``run_options``, ``run_result``, ``report``, ``report_csv``: the core and each other;
- ``blender``: ``dance_keypose/blender/`` (the adapter): the core, shared, itself;
- ``figures``: ``dance_keypose/figures/`` (matplotlib): the core, shared, itself;
- ``cli``: ``dance_keypose/cli/`` and ``__main__``: everything above but the UI;
- ``ui``: ``registration``, ``operators``, ``panels``, ``messages``, ``modal_run``, ``grid_panel``,
  ``grid_operator``, ``vocabulary_panel``: everything but the command line and the figures;
- ``root``: the package's ``__init__`` (its ``register()`` wires the UI and ``blender --command``): anything.

:data:`KNOWN` lists the violations that other branches are removing; it only shrinks: a violation not
in it fails, and so does an entry that no longer occurs.
"""

from __future__ import annotations

import ast
from pathlib import Path

from tests.conftest import ROOT

PACKAGE = "dance_keypose"
#: Layer -> the layers it may import (besides itself).
ALLOWED = {
    "core": set(),
    "shared": {"core"},
    "blender": {"core", "shared"},
    "figures": {"core", "shared"},
    "cli": {"core", "shared", "blender", "figures"},
    "ui": {"core", "shared", "blender"},
    "root": {"core", "shared", "blender", "figures", "cli", "ui"},
}
SHARED = {"run_options", "run_result", "report", "report_csv"}
UI = {"registration", "operators", "panels", "messages", "modal_run", "grid_panel", "grid_operator",
      "vocabulary_panel"}

#: Violations being removed (issue 18); each entry names who removes it. Empty: the house has none.
KNOWN: set = set()


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted((ROOT / PACKAGE).rglob("*.py"))}


def layer(module: str) -> str:
    rest = module.split(".")[1:]
    if not rest:
        return "root"
    top = rest[0]
    if top in ("core", "blender", "figures", "cli"):
        return top
    if top == "__main__":
        return "cli"
    if top in SHARED:
        return "shared"
    if top in UI:
        return "ui"
    raise AssertionError(f"{module}: no layer in tests/test_import_graph.py (add it to SHARED or UI)")


def imports(module: str, path: Path, known: dict[str, Path]):
    """``(target module, name used from it or None)`` of every import of ``module`` (lazy ones too), and
    of every ``alias._name`` read from a module it imported as ``alias``."""
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    aliases: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.asname:
                    aliases[alias.asname] = alias.name
                yield alias.name, None
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            target = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                if sub in known:
                    aliases[alias.asname or alias.name] = sub
                yield (sub, None) if sub in known else (target, alias.name)
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases:
            yield aliases[node.value.id], node.attr


def graph():
    """Edges between our modules, and every private name imported from another file."""
    known = modules()
    edges: dict[str, set[str]] = {m: set() for m in known}
    private = set()
    for module, path in known.items():
        for target, name in imports(module, path, known):
            if target.split(".")[0] == "dance_keypose_synth":
                private.add(("synth", module, target))
            if target not in known:
                continue
            edges[module].add(target)
            if name and name.startswith("_") and not name.startswith("__"):
                private.add(("private", module, f"{target}.{name}"))
    return edges, private


def cycles(edges: dict[str, set[str]]) -> list[tuple[str, ...]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(edges[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(tuple(sorted(component)))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def violations() -> set[tuple]:
    """Every violation; cycles are sought without the known back-edges (each is listed once, as itself)."""
    edges, found = graph()
    known_edges = {(k[1], k[2]) for k in KNOWN if k[0] == "back-edge"}
    found |= {("cycle", *c) for c in cycles({m: {t for t in ts if (m, t) not in known_edges}
                                             for m, ts in edges.items()})}
    for module, targets in edges.items():
        for target in targets:
            here, there = layer(module), layer(target)
            if there != here and there not in ALLOWED[here]:
                found.add(("back-edge", module, target))
    return found


def test_no_cycles_back_edges_or_private_imports_beyond_the_known_ones():
    found = violations()
    assert sorted(found - KNOWN) == [], "new import-graph violations (see the module docstring)"
    assert sorted(KNOWN - found) == [], "fixed: remove these entries from KNOWN"


def test_the_check_finds_each_kind_of_violation(tmp_path, monkeypatch):
    """The checks can fail: a cycle, a back-edge, a private import and a synth import, planted in a copy."""
    core = tmp_path / PACKAGE / "core"
    core.mkdir(parents=True)
    (tmp_path / PACKAGE / "__init__.py").write_text("")
    (tmp_path / PACKAGE / "report.py").write_text("")
    (core / "__init__.py").write_text("")
    (core / "a.py").write_text("from . import b\nfrom ..report import x\n")
    (core / "b.py").write_text("def f():\n    from .a import _hidden\n    import dance_keypose_synth.flow\n")
    (core / "c.py").write_text("from . import a as alias\nalias._peek()\n")
    monkeypatch.setattr(__import__(__name__, fromlist=["ROOT"]), "ROOT", tmp_path)
    assert violations() == {
        ("cycle", "dance_keypose.core.a", "dance_keypose.core.b"),
        ("back-edge", "dance_keypose.core.a", "dance_keypose.report"),
        ("private", "dance_keypose.core.b", "dance_keypose.core.a._hidden"),
        ("synth", "dance_keypose.core.b", "dance_keypose_synth.flow"),
        ("private", "dance_keypose.core.c", "dance_keypose.core.a._peek"),
    }


def test_every_import_of_our_package_names_a_module_that_exists():
    """A relative import that names no module of ours (``from .blender import read`` left in a file that moved
    into blender/) is a break that only shows when its function first runs: find it here instead."""
    known = modules()
    missing = []
    for module, path in known.items():
        for target, name in imports(module, path, known):
            if target.split(".")[0] != PACKAGE or target in known:
                continue
            parent = target.rsplit(".", 1)[0]  # `from .x import name` of a name defined in module x
            if name is None and parent in known:
                continue
            missing.append((module, target, name))
    assert missing == [], missing
