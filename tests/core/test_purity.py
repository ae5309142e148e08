"""The core and the `beats` command import without Blender."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import ROOT

BLOCK_BLENDER = """
import sys
class _Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('bpy', 'mathutils', 'aud', 'bpy_extras', 'bl_math'):
            raise ImportError('blocked Blender module: ' + name)
sys.meta_path.insert(0, _Block())
"""


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCK_BLENDER + code], cwd=ROOT,
                          capture_output=True, text=True)


def test_core_imports_without_blender():
    import pkgutil

    import dance_keypose.core as core

    names = [m.name for m in pkgutil.walk_packages(core.__path__, "dance_keypose.core.")]
    assert names, "the core package has no modules"
    proc = _run("import importlib\n" + "\n".join(f"importlib.import_module({n!r})" for n in names))
    assert proc.returncode == 0, proc.stderr


def test_package_root_imports_without_blender():
    proc = _run("import dance_keypose, dance_keypose.cli")
    assert proc.returncode == 0, proc.stderr


# --------------------------------------------------------------------------- layering (static)

PACKAGE = ROOT / "dance_keypose"
#: The one edge from the add-on into cli/: the package's register() offers ``blender --command dance_keypose``
#: (the UI's registration never imports the command line).
ALLOWED_CLI_IMPORTS = {("__init__.py", "dance_keypose.cli.blender_command")}


def _imports(path):
    """``(module, line)`` of every import in ``path``, relative imports resolved."""
    import ast

    rel = path.relative_to(ROOT).with_suffix("")
    package = list(rel.parts[:-1]) if rel.name != "__init__" else list(rel.parts[:-1])
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:
                yield f"{mod}.{alias.name}" if node.level else mod, node.lineno
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, node.lineno


def _package_files(*, outside=("cli",)):
    return [p for p in PACKAGE.rglob("*.py")
            if p.relative_to(PACKAGE).parts[0] not in outside and p.name != "__main__.py"]


def test_nothing_outside_cli_imports_cli():
    """The adapter, the UI, the figures and the core never import the command line (issue 12)."""
    bad = []
    for path in _package_files():
        for module, line in _imports(path):
            rel = str(path.relative_to(PACKAGE))
            if module.startswith("dance_keypose.cli") and (rel, module) not in ALLOWED_CLI_IMPORTS:
                bad.append(f"{rel}:{line} imports {module}")
    assert not bad, bad


def test_the_resolver_sees_relative_imports():
    """The check above would pass vacuously if relative imports were misread."""
    assert "dance_keypose.cli.blender_command" in dict(_imports(PACKAGE / "__init__.py"))
    assert "dance_keypose.blender.properties" in dict(_imports(PACKAGE / "registration.py"))
    assert "dance_keypose.core.bands.parse_bands" in dict(_imports(PACKAGE / "cli" / "beat_options.py"))


def test_properties_are_registered_only_on_purpose():
    """Registering ``Scene.dance_keypose`` is explicit: the add-on's register() or the
    ``properties_registered()`` context manager, never a side effect (no atexit, no register()
    call elsewhere)."""
    import ast

    bad = []
    for path in _package_files(outside=()):
        rel = str(path.relative_to(PACKAGE))
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "register" \
                    and isinstance(node.func.value, ast.Name) and node.func.value.id == "properties" \
                    and rel != "registration.py":
                bad.append(f"{rel}:{node.lineno} calls properties.register()")
        bad += [f"{rel}:{line} imports atexit" for module, line in _imports(path) if module == "atexit"]
    assert not bad, bad


def test_figures_and_report_import_without_blender():
    proc = _run("import dance_keypose.report, dance_keypose.run_result, dance_keypose.run_options, "
                "dance_keypose.figures")
    assert proc.returncode == 0, proc.stderr
