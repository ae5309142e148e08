"""``detect --csv FILE`` (and ``--csvs`` in a batch): the structure as CSV, written from the report and
checked like the other outputs before the run (never an input, writable, never over a file not ours)."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy", reason="the bpy module is not installed")

from dance_keypose.cli import EXIT_OK, EXIT_USAGE, main  # noqa: E402
from dance_keypose.report_csv import COLUMNS, csv_text  # noqa: E402
from tests.cli.takes import build_takes  # noqa: E402


def _sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    return build_takes(tmp_path_factory.mktemp("takes"))


def test_csv_is_the_reports_structure(takes, tmp_path, capsys):
    csv, rep = tmp_path / "deep" / "run.csv", tmp_path / "run.json"
    assert main(["detect", str(takes["take"]), "--output", str(tmp_path / "o.blend"), "--report", str(rep),
                 "--csv", str(csv)]) == EXIT_OK
    report = json.loads(rep.read_text())
    text = csv.read_text(encoding="utf-8")
    assert text == csv_text(report)
    rows = text.splitlines()
    assert rows[0] == ",".join(COLUMNS)
    kinds = [row.split(",", 1)[0] for row in rows[1:]]
    assert kinds.count("beat") == len(report["beats"]) > 0
    assert kinds.count("key_pose") == len(report["key_poses"]) > 0
    assert kinds.count("move") == len(report["segments"])
    assert f"csv: {csv}" in capsys.readouterr().out
    # a second run replaces our own CSV
    assert main(["detect", str(takes["take"]), "--output", str(tmp_path / "o.blend"), "--csv", str(csv)]) == EXIT_OK
    assert csv.read_text(encoding="utf-8") == text


def _not_a_csv(tmp_path, takes):
    path = tmp_path / "notes.csv"
    path.write_text("my own table\n1,2,3\n")
    return path, "exists and is not a CSV dance_keypose wrote"


def _a_folder(tmp_path, takes):
    path = tmp_path / "folder.csv"
    path.mkdir()
    return path, "is a folder; name a file"


def _the_input(tmp_path, takes):
    return takes["take"], "would overwrite an input, the scene file"


def _the_report(tmp_path, takes):
    return tmp_path / "run.json", "name the same file"


@pytest.mark.parametrize("case", [_not_a_csv, _a_folder, _the_input, _the_report])
def test_a_bad_csv_is_refused_before_the_run(case, takes, tmp_path, capsys):
    path, message = case(tmp_path, takes)
    before = _sha(path) if path.is_file() else None
    output = tmp_path / "o.blend"
    code = main(["detect", str(takes["take"]), "--output", str(output), "--report", str(tmp_path / "run.json"),
                 "--csv", str(path)])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE and message in err and "--csv" in err and len(err.strip().splitlines()) == 1
    assert not output.exists() and not (tmp_path / "run.json").exists()
    assert (_sha(path) if path.is_file() else None) == before


def test_a_batch_writes_a_csv_beside_each_report(takes, tmp_path, capsys):
    folder = tmp_path / "in"
    shutil.copytree(takes["folder"] / "media", folder / "media")  # the scene's relative sound path
    for name in ("a.blend", "b.blend"):
        shutil.copy(takes["take"], folder / name)
    out_dir = tmp_path / "out"
    assert main(["detect", str(folder), "--out-dir", str(out_dir), "--csvs"]) == EXIT_OK
    for name in ("a", "b"):
        report = json.loads((out_dir / f"{name}_keyposes.json").read_text())
        assert (out_dir / f"{name}_keyposes.csv").read_text(encoding="utf-8") == csv_text(report)
    capsys.readouterr()
    code = main(["detect", str(folder), "--out-dir", str(out_dir), "--csv", str(tmp_path / "one.csv")])
    err = capsys.readouterr().err
    assert code == EXIT_USAGE and "--csv names one file" in err and "--csvs" in err


def test_csvs_is_for_a_batch(takes, tmp_path, capsys):
    code = main(["detect", str(takes["take"]), "--output", str(tmp_path / "o.blend"), "--csvs"])
    assert code == EXIT_USAGE and "--csvs" in capsys.readouterr().err
    assert not Path(tmp_path / "o.blend").exists()
