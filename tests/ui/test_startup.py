"""Enabling the add-on costs Blender almost nothing at start-up: registration imports no scipy, soundfile or
analysis module (they come when an operator first runs). ``farm-bench`` gives the time (see the report of
issue 21); this test pins the cause, deterministically."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PROBE = """
import sys, json
import bpy
before = set(sys.modules)
import dance_keypose
dance_keypose.register()
new = sorted(set(sys.modules) - before)
dance_keypose.unregister()
print(json.dumps(new))
"""
#: The only core modules registration may import: pure-Python defaults and messages, and the one rounding
#: rule of frames (numpy only, which the stored results' clock needs and Blender loads anyway).
CORE_AT_START = {"dance_keypose.core", "dance_keypose.core.params", "dance_keypose.core.bands",
                 "dance_keypose.core.errors", "dance_keypose.core.timebase"}


def test_registration_imports_no_scipy_and_no_analysis():
    proc = subprocess.run([sys.executable, "-c", PROBE], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    new = json.loads(proc.stdout.strip().splitlines()[-1])
    assert not [m for m in new if m.split(".")[0] in ("scipy", "soundfile", "matplotlib")], new
    core = {m for m in new if m.startswith("dance_keypose.core")}
    assert core == CORE_AT_START, core
    # the command line's entry for `blender --command` only (argparse), not the sub-commands behind it
    assert not {"dance_keypose.cli.detect", "dance_keypose.cli.take", "dance_keypose.cli.jobs"} & set(new), new
    assert not [m for m in new if m.startswith("dance_keypose.blender.run")], new
