"""docs/ARCHITECTURE.md names only what exists: every file and folder of its ``tree`` blocks, every path
(``core/beats.py``, ``tools/demo.py``) and every dotted name (``dance_keypose.core.beats.track_beats``:
the module, and the name defined in it) anywhere in the page. Read from the source, nothing imported."""

from __future__ import annotations

import ast
import re
from pathlib import Path

from tests.conftest import ROOT

DOC = ROOT / "docs" / "ARCHITECTURE.md"
#: Folders a path in the text may start from; the package's own folders are also named without it.
TOP = ("dance_keypose_synth", "dance_keypose", "tests", "tools", "sample_scenes", "farm", "docs", ".ci")
INSIDE = ("core", "blender", "cli", "figures")
ROOTS = "|".join(re.escape(t) for t in TOP + INSIDE)
PATH = re.compile(r"(?<![\w./])((?:" + ROOTS + r")/[\w./-]*[\w/])")
DOTTED = re.compile(r"(?<![\w./])(dance_keypose(?:_synth)?(?:\.\w+)+)")
FENCE = re.compile(r"^```tree\n(.*?)^```", re.S | re.M)


def tree_paths(text: str) -> list[str]:
    """The paths of the ``tree`` blocks: a line's first column (names one space apart, up to two spaces),
    nested under the folder (``name/``) above it with less indentation."""
    paths = []
    for block in FENCE.findall(text):
        stack: list[tuple[int, str]] = []
        for line in block.splitlines():
            if not line.strip():
                continue
            indent = len(line) - len(line.lstrip(" "))
            names = re.split(r"\s{2,}", line.strip(), maxsplit=1)[0].split(" ")
            while stack and stack[-1][0] >= indent:
                stack.pop()
            base = "/".join(name for _, name in stack)
            for name in names:
                paths.append(f"{base}/{name}".strip("/") if base else name.rstrip("/"))
            if len(names) == 1 and names[0].endswith("/"):
                stack.append((indent, names[0].rstrip("/")))
    return paths


def text_paths(text: str) -> list[str]:
    out = []
    for found in PATH.findall(text):
        out.append(f"dance_keypose/{found}" if found.split("/")[0] in INSIDE else found)
    return out


def defined_names(path: Path) -> set[str]:
    """Top-level names of a module: functions, classes, assignments and imports."""
    names = set()
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                names |= {n.id for n in ast.walk(target) if isinstance(n, ast.Name)}
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names |= {(a.asname or a.name).split(".")[0] for a in node.names}
    return names


def missing_dotted(name: str, root: Path) -> str | None:
    """Why ``name`` (a module, then at most one name defined in it) does not exist, or None."""
    parts = name.split(".")
    module = None
    for i in range(len(parts), 0, -1):
        base = root.joinpath(*parts[:i])
        for candidate in (base.with_suffix(".py"), base / "__init__.py"):
            if candidate.is_file():
                module = (i, candidate)
                break
        if module:
            break
    if module is None:
        return f"{name}: no module"
    i, path = module
    if i < len(parts) and parts[i] not in defined_names(path):
        return f"{name}: {path.relative_to(root)} defines no {parts[i]!r}"
    return None


def problems(text: str, root: Path) -> list[str]:
    paths = sorted(set(tree_paths(text)) | set(text_paths(text)))
    bad = [f"{p}: no such file or folder" for p in paths if not (root / p).exists()]
    bad += [m for m in (missing_dotted(n, root) for n in sorted(set(DOTTED.findall(text)))) if m]
    return bad


def test_every_module_the_page_names_exists():
    text = DOC.read_text(encoding="utf-8")
    assert tree_paths(text), "the page has no ```tree block (the house in files)"
    assert problems(text, ROOT) == []


def test_every_folder_of_the_package_is_on_the_page():
    named = set(tree_paths(DOC.read_text(encoding="utf-8")))
    folders = {str(p.parent.relative_to(ROOT)) for p in (ROOT / "dance_keypose").rglob("__init__.py")}
    folders |= {"dance_keypose_synth"}
    assert sorted(folders - named) == []


def test_every_module_is_on_the_page():
    """A new file gets its line in the tree (what it is for, in a few words)."""
    named = set(tree_paths(DOC.read_text(encoding="utf-8")))
    files = {str(p.relative_to(ROOT)) for package in ("dance_keypose", "dance_keypose_synth")
             for p in (ROOT / package).rglob("*.py") if p.name != "__init__.py"}
    assert sorted(files - named) == [], "add these to the tree of docs/ARCHITECTURE.md"


def test_the_check_finds_what_does_not_exist(tmp_path):
    (tmp_path / "dance_keypose" / "core").mkdir(parents=True)
    (tmp_path / "dance_keypose" / "__init__.py").write_text("")
    (tmp_path / "dance_keypose" / "core" / "__init__.py").write_text("")
    (tmp_path / "dance_keypose" / "core" / "beats.py").write_text("def track_beats():\n    pass\nLIMIT = 1\n")
    page = ("```tree\ndance_keypose/\n  core/\n    beats.py onsets.py   the beats\n```\n"
            "See `core/beats.py`, `tools/gone.py`, `dance_keypose.core.beats.track_beats`, "
            "`dance_keypose.core.beats.LIMIT`, `dance_keypose.core.beats.nothing` and `dance_keypose.core.meter`.\n")
    assert tree_paths(page) == ["dance_keypose", "dance_keypose/core", "dance_keypose/core/beats.py",
                                "dance_keypose/core/onsets.py"]
    assert problems(page, tmp_path) == [
        "dance_keypose/core/onsets.py: no such file or folder",
        "tools/gone.py: no such file or folder",
        "dance_keypose.core.beats.nothing: dance_keypose/core/beats.py defines no 'nothing'",
        "dance_keypose.core.meter: dance_keypose/core/__init__.py defines no 'meter'",
    ]
