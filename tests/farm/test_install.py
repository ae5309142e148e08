"""The pip package: metadata agrees with the extension's manifest, and the ``dance-keypose``
command installed from a built wheel runs from any folder (the farm workers' one command).

The wheel build needs the build backend (hatchling) from the package index: without it (offline)
that test is skipped, with pip's reason.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

from tests.conftest import ROOT

PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
MANIFEST = tomllib.loads((ROOT / "blender_manifest.toml").read_text(encoding="utf-8"))


def test_the_version_comes_from_the_extension_manifest():
    project = PYPROJECT["project"]
    assert project["name"] == "dance-keypose" and "version" in project["dynamic"]
    source = PYPROJECT["tool"]["hatch"]["version"]
    assert source["path"] == "blender_manifest.toml"
    match = re.search(source["pattern"], (ROOT / source["path"]).read_text(encoding="utf-8"))
    assert match and match["version"] == MANIFEST["version"]


def test_dependencies_entry_point_and_extras():
    project = PYPROJECT["project"]
    names = {re.split(r"[<>=!~;\[ ]", d)[0].lower() for d in project["dependencies"]}
    assert names == {"numpy", "scipy", "soundfile"}  # bpy comes with Blender, or the `blender` extra
    extras = project["optional-dependencies"]
    assert [d.split(">")[0] for d in extras["blender"]] == ["bpy"]
    assert {re.split(r"[<>=]", d)[0] for d in extras["dev"]} == {"pytest", "mir_eval", "matplotlib", "librosa", "ruff"}
    assert project["scripts"] == {"dance-keypose": "dance_keypose.cli:console"}  # main(), then exit
    from dance_keypose.cli import console, main

    assert callable(console) and main(["--help"]) == 0


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("wheel")
    run = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(folder), str(ROOT)],
                         capture_output=True, text=True, timeout=300)
    if run.returncode != 0:
        pytest.skip(f"cannot build the wheel here (the build backend comes from the index): "
                    f"{(run.stderr.strip().splitlines() or ['?'])[-1]}")
    (built,) = folder.glob("dance_keypose-*.whl")
    return built


def test_the_installed_command_runs_from_any_folder(wheel, tmp_path):
    assert wheel.name == f"dance_keypose-{MANIFEST['version']}-py3-none-any.whl"
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    bindir = venv / ("Scripts" if os.name == "nt" else "bin")
    python = bindir / ("python.exe" if os.name == "nt" else "python")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet", "--no-deps",
                    "--no-index", str(wheel)], check=True, capture_output=True, timeout=300)
    # numpy/scipy/soundfile from this environment; its folders are not site dirs there, so an
    # editable install of the checkout (make) cannot shadow the wheel.
    env = {**os.environ, "PYTHONPATH": sysconfig.get_paths()["purelib"]}
    elsewhere = tmp_path / "takes folder"
    elsewhere.mkdir()

    where = subprocess.run([str(python), "-c", "import dance_keypose; from dance_keypose.cli import resume; "
                            "print(dance_keypose.__file__); print(resume.version())"],
                           cwd=elsewhere, env=env, capture_output=True, text=True, check=True)
    location, version = where.stdout.split()
    assert Path(location).is_relative_to(venv) and version == MANIFEST["version"]
    command = bindir / "dance-keypose"
    usage = subprocess.run([str(command), "--help"], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert usage.returncode == 0 and all(c in usage.stdout for c in ("beats", "detect", "summary"))
    assert usage.stdout.startswith("usage: dance-keypose ") and "python -m" not in usage.stdout
    bad = subprocess.run([str(command), "detect", "--window", "0.9"], cwd=elsewhere, env=env, capture_output=True,
                         text=True)
    assert bad.returncode == 2 and bad.stderr.startswith("dance-keypose detect: error: argument --window")
    assert "(see dance-keypose detect --help)" in bad.stderr

    from dance_keypose.cli import manifest as mf
    from dance_keypose.cli import merge

    (elsewhere / "takes.txt").write_text("a/t1.blend\nb/t1.blend\n", encoding="utf-8")
    m = mf.read_manifest(elsewhere / "takes.txt")
    merge.write_shard_summary([{"input": t.input, "status": "ok", "ok": True, "seconds": 2.0} for t in m.takes],
                              elsewhere / "out", manifest=m, shard=(1, 1))
    run = subprocess.run([str(command), "summary", "merge", "out"], cwd=elsewhere, env=env,
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "2 takes: 2 ok, 0 empty, 0 failed, 0 missing" in run.stdout
    assert json.loads((elsewhere / "out" / mf.SUMMARY_NAME).read_text())["n_ok"] == 2


@pytest.mark.parametrize("argv0, prog", [
    ("/home/u/.venv/bin/dance-keypose", "dance-keypose"), ("C:\\venv\\Scripts\\dance-keypose.exe", "dance-keypose"),
    ("/repo/dance_keypose/__main__.py", "python -m dance_keypose"), ("-c", "python -m dance_keypose"),
    ("", "python -m dance_keypose"), ("/usr/bin/pytest", "python -m dance_keypose"),
])
def test_the_program_calls_itself_as_it_was_called(argv0, prog, monkeypatch, capsys):
    from dance_keypose.cli import EXIT_USAGE, main, program_name

    assert program_name(argv0) == prog
    monkeypatch.setattr(sys, "argv", [argv0])
    assert main(["detect", "--jobs", "0"]) == EXIT_USAGE
    assert capsys.readouterr().err.startswith(f"{prog} detect: error: argument --jobs")
