"""Shared test set-up: isolate Blender's user config, locate the shared real data."""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = ROOT.parent / "shared" / "data"

# `import bpy` writes Blender's user config: keep every run in its own folder.
os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="dkp-blender-user-"))
sys.path.insert(0, str(ROOT))


def shared_data(*parts: str) -> Path:
    """Path inside ../shared/data, or skip the test (with the reason) when it is absent."""
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real data not available: {path} is absent (it lives in ../shared, never in the repo)")
    return path


def make_scenes_module():
    """``sample_scenes/make_scenes.py`` as a module (its ``SCENES``: the sample scenes' scenarios,
    seeds, drifts and rates), loaded once."""
    import importlib.util

    module = sys.modules.get("make_scenes")  # tests/test_sample_scenes.py may have loaded it
    if module is None:
        spec = importlib.util.spec_from_file_location("make_scenes", ROOT / "sample_scenes" / "make_scenes.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules["make_scenes"] = module  # dataclasses look their module up there
        spec.loader.exec_module(module)
    return module


_EXIT_STATUS: dict[str, int] = {}


def pytest_sessionfinish(session, exitstatus):
    _EXIT_STATUS["status"] = int(exitstatus)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    """Leave without Blender 4.5's module teardown once pytest has reported everything.

    The bpy 4.5 module can hang in its exit teardown (seen on this project's machines, rarely, after
    every test had passed); the suite's outcome is final here, so exit with it directly.
    """
    bpy = sys.modules.get("bpy")
    if bpy is None or "status" not in _EXIT_STATUS or bpy.app.version >= (5, 0, 0):
        return
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(_EXIT_STATUS["status"])
