"""Test takes for the command-line tests: a short synthetic dancer with music, built with bpy.

:func:`build_takes` writes ``take.blend`` (the dancer and its music), the BVH and FLAC it
was built from, and ``no_armature.blend``; :func:`_cli` runs ``python -m dance_keypose``.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

#: Scenario of the test takes: short so building and detecting stay fast.
SCENARIO = {"name": "clean", "seed": 0, "fps": 30.0, "sr": 16000, "n_beats": 12}
#: Tempo tolerance of the known-answer check (house style: ±2 %).
TEMPO_TOL = 0.02


def _sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    return env


def _cli(*args, cwd=None, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dance_keypose", *map(str, args)], capture_output=True, text=True,
                          env=_env(), cwd=cwd or ROOT, timeout=timeout)


def build_takes(folder: Path, scenario: dict | None = None) -> dict:
    """take.blend (a synthetic dancer with music), its BVH + FLAC, and a scene without an armature."""
    bpy = pytest.importorskip("bpy", reason="the bpy module is not installed (the test takes are built with it)")

    from dance_keypose_synth import make_scenario
    from dance_keypose_synth.scene import build_scene_from_scenario

    spec = dict(scenario or SCENARIO)
    made = make_scenario(spec.pop("name"), **spec)
    bpy.ops.wm.read_homefile(use_factory_startup=True)
    build_scene_from_scenario(made, workdir=folder / "media", name="Dancer")
    take = folder / "take.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(take))
    bpy.ops.wm.read_homefile(use_factory_startup=True)
    empty = folder / "no_armature.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(empty))
    return {"folder": folder, "take": take, "empty": empty, "scenario": made,
            "bvh": folder / "media" / "Dancer.bvh", "audio": folder / "media" / "Dancer.flac"}


def save_driver_copy(take: Path, out: Path) -> Path:
    """A copy of ``take`` with a Python-expression driver (the 4.5 exit hang; ``use_scripts=False`` blocks it)."""
    import bpy

    bpy.ops.wm.open_mainfile(filepath=str(take))
    empty = bpy.data.objects.new("Driven", None)
    bpy.context.scene.collection.objects.link(empty)
    fcurve = empty.driver_add("location", 0)
    fcurve.driver.type = "SCRIPTED"
    fcurve.driver.expression = "__import__('os').getpid() * 0 + 1"
    bpy.ops.wm.save_as_mainfile(filepath=str(out), copy=True)
    return out
