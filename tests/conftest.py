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
