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
