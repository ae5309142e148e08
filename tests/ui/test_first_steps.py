"""A newcomer's first steps outside Blender: ``detect`` without bpy, or ``--figure`` without matplotlib, is
refused at once in one line naming the extra to install, before any take is read (nothing is written)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
TAKE = ROOT / "sample_scenes" / "aizu_clean.blend"


def _detect(blocked: str, *args: str):
    code = (f"import sys; sys.modules[{blocked!r}] = None\n"
            "from dance_keypose.cli import main\n"
            f"sys.exit(main({list(args)!r}))")
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)


@pytest.mark.skipif(not TAKE.exists(), reason="sample scene missing")
def test_detect_without_bpy_says_to_install_the_blender_extra(tmp_path):
    report = tmp_path / "r.json"
    proc = _detect("bpy", "detect", str(TAKE), "--report", str(report))
    assert proc.returncode == 1 and proc.stdout == ""
    assert proc.stderr.splitlines() == [
        "error: detect reads Blender scenes and needs Blender's bpy module: pip install '.[blender]' "
        "(or run it inside Blender: blender -b --command dance_keypose detect ...)"]
    assert not report.exists()


@pytest.mark.skipif(not TAKE.exists(), reason="sample scene missing")
def test_figure_without_matplotlib_is_refused_before_the_analysis(tmp_path):
    report, figure = tmp_path / "r.json", tmp_path / "f.png"
    proc = _detect("matplotlib", "detect", str(TAKE), "--report", str(report), "--figure", str(figure),
                   "--output", str(tmp_path / "out.blend"))
    assert proc.returncode == 1
    assert proc.stderr.splitlines() == ["error: --figure needs matplotlib: pip install '.[figures]', or drop --figure"]
    assert not report.exists() and not figure.exists() and not (tmp_path / "out.blend").exists()


def _tree_state() -> dict:
    skip = {".git", "out", "build", "__pycache__", ".pytest_cache"}
    return {str(p.relative_to(ROOT)): p.stat().st_mtime_ns for p in ROOT.rglob("*")
            if p.is_file() and not skip & set(p.relative_to(ROOT).parts)}


@pytest.mark.skipif(not TAKE.exists(), reason="sample scene missing")
def test_the_demo_writes_only_its_out_folder_and_says_what_to_open_next(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import demo
    finally:
        sys.path.remove(str(ROOT / "tools"))
    before = _tree_state()
    assert demo.main(["aizu_clean", "--out", str(tmp_path)]) == 0
    assert _tree_state() == before  # not docs/figure_aizu_clean.png, nothing beside the sample scene
    out = capsys.readouterr().out
    assert f"next         open {tmp_path / 'aizu_clean_keyposes.blend'} in Blender and press N" in out
    assert (tmp_path / "aizu_clean_keyposes.blend").exists() and (tmp_path / "aizu_clean.png").exists()
