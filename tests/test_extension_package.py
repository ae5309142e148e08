"""The extension package: the committed manifest passes Blender's validator, and a zip built by
``tools/build_extension.py`` for this Python installs into the bpy module, enables, and runs
Detect Key Poses from the installed copy (``bl_ext.user_default.dance_keypose``).
"""

from __future__ import annotations

import importlib.util
import json
import os
import platform
import subprocess
import sys
import textwrap
import tomllib
import zipfile

import pytest

from dance_keypose_synth import make_scenario
from dance_keypose_synth.scene import write_take_files
from tests.conftest import ROOT

PY = f"{sys.version_info.major}.{sys.version_info.minor}"
INSTALLED = "bl_ext.user_default.dance_keypose"


def _load_builder():
    spec = importlib.util.spec_from_file_location("build_extension", ROOT / "tools" / "build_extension.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("build_extension", module)
    spec.loader.exec_module(module)
    return module


builder = _load_builder()


@pytest.fixture(scope="module")
def blender_ext_tool():
    try:
        return builder.find_blender_ext()
    except builder.BuildError as exc:
        pytest.skip(f"Blender's extension tool is unavailable: {exc}")


def test_committed_manifest_passes_blenders_validator(tmp_path, blender_ext_tool):
    manifest = tomllib.loads(builder.MANIFEST.read_text(encoding="utf-8"))
    assert manifest["id"] == "dance_keypose"
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]
    assert manifest["blender_version_min"] == "4.5.0"
    assert manifest["permissions"]["files"]
    assert set(manifest["platforms"]) == set(builder.PLATFORMS)
    assert "wheels" not in manifest  # added to the staged copy only
    stage = builder.stage_package(tmp_path / "stage")  # the manifest exactly as committed
    assert (stage / "blender_manifest.toml").read_bytes() == builder.MANIFEST.read_bytes()
    assert "Success" in builder.validate(stage)
    assert not list(stage.rglob("__pycache__")) and not (stage / "tests").exists()
    assert not list(stage.rglob("*synth*"))  # the synthetic generator is test machinery (dance_keypose_synth/)


def test_validator_rejects_a_bad_manifest(tmp_path, blender_ext_tool):
    """The check can fail: a tagline ending in a full stop is refused."""
    text = builder.MANIFEST.read_text(encoding="utf-8")
    bad = text.replace('tagline = "', 'tagline = "Bad. ', 1).replace('capture"', 'capture."', 1)
    assert bad != text
    stage = builder.stage_package(tmp_path / "bad", manifest_text=bad)
    with pytest.raises(builder.BuildError, match="tagline"):
        builder.validate(stage)


def test_staged_manifest_adds_wheels_only_to_the_copy():
    text = builder.staged_manifest(["a-1.0-py3-none-any.whl"], ["linux-x64"])
    parsed = tomllib.loads(text)
    assert parsed["wheels"] == ["./wheels/a-1.0-py3-none-any.whl"]
    assert parsed["platforms"] == ["linux-x64"]
    assert parsed["permissions"] == tomllib.loads(builder.MANIFEST.read_text())["permissions"]
    assert "wheels" not in tomllib.loads(builder.MANIFEST.read_text())


@pytest.fixture(scope="module")
def linux_zip(tmp_path_factory, blender_ext_tool):
    """dance_keypose-<version>-linux_x64.zip with the wheels of the running Python only."""
    if sys.platform != "linux" or platform.machine() not in ("x86_64", "AMD64"):
        pytest.skip(f"the install test builds the linux-x64 zip; this machine is {sys.platform}/{platform.machine()}")
    if PY not in builder.BLENDER_PYTHONS:
        pytest.skip(f"Python {PY} is not a Blender 4.5+ Python ({', '.join(builder.BLENDER_PYTHONS)})")
    folder = tmp_path_factory.mktemp("ext")
    try:
        (path,) = builder.build(["linux-x64"], [PY], stage_dir=folder / "stage",
                                wheels_dir=ROOT / "build" / "wheels", dist_dir=folder / "dist",
                                log=lambda *a, **k: None)
    except builder.BuildError as exc:
        if "pip download failed" in str(exc):
            pytest.skip(f"cannot download the bundled wheels (no package registry?): {exc}")
        raise
    return path


def test_zip_bundles_this_pythons_wheels_and_their_licences(linux_zip):
    cp = "cp" + PY.replace(".", "")
    with zipfile.ZipFile(linux_zip) as zf:
        names = zf.namelist()
        manifest = tomllib.loads(zf.read("blender_manifest.toml").decode())
    assert linux_zip.name == f"dance_keypose-{manifest['version']}-linux_x64.zip"
    assert "__init__.py" in names and "cli/detect.py" in names and "core/params.py" in names
    assert not [n for n in names if "__pycache__" in n or n.startswith("tests/") or n.endswith(".pyc")]
    assert not [n for n in names if "synth" in n]
    wheels = sorted(n for n in names if n.startswith("wheels/"))
    assert manifest["wheels"] == [f"./{w}" for w in wheels]
    assert manifest["platforms"] == ["linux-x64"]
    dists = {w.split("/")[1].split("-")[0].lower() for w in wheels}
    assert dists == {"scipy", "soundfile", "cffi", "pycparser", "typing_extensions"}
    assert "numpy" not in dists
    assert any(w.startswith("wheels/scipy-") and f"-{cp}-" in w for w in wheels)
    assert all("manylinux" in w or w.endswith("-none-any.whl") for w in wheels)
    assert "THIRD_PARTY_LICENSES/README.txt" in names
    assert "THIRD_PARTY_LICENSES/soundfile/_soundfile_data/COPYING" in names  # libsndfile (LGPL)
    assert "THIRD_PARTY_LICENSES/scipy/LICENSE.txt" in names
    assert "Success" in builder.validate(linux_zip)


def test_rebuild_is_byte_identical(linux_zip, tmp_path):
    """Reproducible: the same sources and cached wheels give the same zip (sorted entries, one time stamp)."""
    (again,) = builder.build(["linux-x64"], [PY], stage_dir=tmp_path / "stage", wheels_dir=ROOT / "build" / "wheels",
                             dist_dir=tmp_path / "dist", offline=True, log=lambda *a, **k: None)
    assert again.read_bytes() == linux_zip.read_bytes()
    with zipfile.ZipFile(again) as zf:
        infos = zf.infolist()
    assert [i.filename for i in infos] == sorted(i.filename for i in infos)
    assert {i.date_time for i in infos} == {(2026, 1, 1, 0, 0, 0)}


def test_wheel_ships_the_package_without_the_synthetic_generator(tmp_path):
    """``pip wheel .`` (hatchling, pyproject.toml) holds ``dance_keypose`` and its manifest, no ``synth``."""
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--wheel-dir",
                           str(tmp_path), str(ROOT)], capture_output=True, text=True, timeout=600)
    if proc.returncode != 0 and "hatchling" in proc.stderr and "No matching distribution" in proc.stderr:
        pytest.skip(f"cannot fetch the build backend hatchling (no package registry?): {proc.stderr[-300:]}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    (wheel,) = tmp_path.glob("dance_keypose-*.whl")
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
    packages = {n.split("/")[0] for n in names if not n.split("/")[0].endswith(".dist-info")}
    assert packages == {"dance_keypose"}
    assert "dance_keypose/blender_manifest.toml" in names and "dance_keypose/core/params.py" in names
    assert not [n for n in names if "synth" in n]


INSTALL_SCRIPT = textwrap.dedent(
    """
    import importlib, json, os, sys
    import bpy

    zip_path, bvh_path, audio_path = sys.argv[1], sys.argv[2], sys.argv[3]
    out = {}
    bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
    repos = list(bpy.context.preferences.extensions.repos)
    repo_index = next(i for i, r in enumerate(repos) if r.module == "user_default")
    out["enabled"] = sorted(a.module for a in bpy.context.preferences.addons)
    out["operator_modules"] = [c.__module__ for c in bpy.types.Operator.__subclasses__()
                               if getattr(c, "bl_idname", "") == "dance_keypose.detect_key_poses"]
    site = os.path.join(bpy.utils.user_resource("EXTENSIONS"), ".local", "lib",
                        "python%d.%d" % sys.version_info[:2], "site-packages")
    out["bundled"] = sorted(os.listdir(site)) if os.path.isdir(site) else []

    name = "{installed}"
    build = importlib.import_module(name + ".blender.build")
    bpy.ops.wm.read_homefile(use_factory_startup=True)
    scene = bpy.context.scene
    scene.frame_start = 1
    arm = build.import_bvh(bvh_path, scene=scene, scale=1.0)  # the take as a user's file arrives
    build.set_scene_fps(scene, 30.0)
    build.add_sound_strip(scene, audio_path, frame=scene.frame_start)
    bpy.context.view_layer.objects.active = arm
    arm.select_set(True)
    with bpy.context.temp_override(active_object=arm, object=arm, selected_objects=[arm]):
        out["result"] = sorted(bpy.ops.dance_keypose.detect_key_poses())
    out["key_frames"] = sorted(m.frame for m in scene.timeline_markers if m.name.startswith("dkp_key_"))
    out["figures_imported"] = (name + ".figures") in sys.modules or "matplotlib" in sys.modules
    bpy.ops.extensions.package_uninstall(repo_index=repo_index, pkg_id="dance_keypose")
    out["left_after_uninstall"] = os.path.exists(os.path.join(repos[repo_index].directory, "dance_keypose"))
    print("RESULT " + json.dumps(out))
    """
).replace("{installed}", INSTALLED)


def test_installed_zip_registers_and_runs_the_operator(linux_zip, tmp_path):
    if not (builder.PACKAGE / "registration.py").exists():
        pytest.skip("dance_keypose/registration.py (the add-on's register()) has not landed yet")
    pytest.importorskip("bpy", reason="the bpy module is not installed")
    script = tmp_path / "install.py"
    script.write_text(INSTALL_SCRIPT)
    scenario = make_scenario("clean", fps=30.0, sr=16000, n_beats=12)
    bvh_path, audio_path = write_take_files(scenario, tmp_path / "work")
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "user"))
    env.pop("PYTHONPATH", None)  # only the installed copy of the add-on may be importable
    proc = subprocess.run([sys.executable, str(script), str(linux_zip), str(bvh_path), str(audio_path)],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    lines = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
    assert proc.returncode == 0 and lines, proc.stdout[-3000:] + proc.stderr[-3000:]
    out = json.loads(lines[-1][len("RESULT "):])
    assert INSTALLED in out["enabled"]
    assert out["operator_modules"] and all(m.startswith(INSTALLED + ".") for m in out["operator_modules"])
    assert {"scipy", "soundfile.py", "cffi", "pycparser", "typing_extensions.py"} <= set(out["bundled"])
    assert out["result"] == ["FINISHED"]
    known = [1 + t * 30.0 for t in scenario.key_pose_times_s]  # the dancer's true key poses (take at frame 1)
    assert len(out["key_frames"]) == len(known), (out["key_frames"], known)
    assert max(abs(f - k) for f, k in zip(out["key_frames"], known)) <= 1.0  # ±1 frame
    assert not out["figures_imported"], "the add-on must not import figures/ / matplotlib"
    assert not out["left_after_uninstall"]
