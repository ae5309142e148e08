"""``detect --beat-names``, ``--beat-check``, ``--meter`` and ``--first-downbeat`` (issue 11): parsed into
RunOptions, refused when misspelt, and reaching the markers and the report of a real run (in-process, the bpy
module)."""

from __future__ import annotations

import argparse
import json

import pytest

bpy = pytest.importorskip("bpy", reason="the bpy module is not installed")

from dance_keypose.cli import EXIT_OK, EXIT_USAGE, detect, main  # noqa: E402  # noqa: E402
from dance_keypose.cli import jobs as jobs_module
from dance_keypose.run_options import BEAT_CHECKS, BEAT_NAMES, RunOptions  # noqa: E402
from tests.cli.takes import build_takes  # noqa: E402

#: Long enough for a meter and a beat check (more than 8 beats over the motion).
SCENARIO = {"name": "clean", "seed": 0, "fps": 30.0, "sr": 16000, "n_beats": 24}


def _parse(*argv):
    parser = detect.add_parser(argparse.ArgumentParser().add_subparsers())
    return jobs_module.options_from_args(parser.parse_args(["take.blend", *argv]))


def test_defaults_and_choices_are_the_run_options():
    opts = _parse()
    assert (opts.beat_names, opts.beat_check) == (RunOptions().beat_names, RunOptions().beat_check)
    for names in BEAT_NAMES:
        for check in BEAT_CHECKS:
            opts = _parse("--beat-names", names, "--beat-check", check, "--meter", "3")
            assert (opts.beat_names, opts.beat_check, opts.beat.meter) == (names, check, 3)


def test_first_downbeat_is_parsed_into_the_run_options(capsys):
    assert _parse().first_downbeat is None
    assert _parse("--first-downbeat", "120").first_downbeat == "120"
    assert _parse("--first-downbeat", "4.5s").first_downbeat == "4.5s"
    assert main(["detect", "take.blend", "--first-downbeat", "4.5 sec"]) == EXIT_USAGE
    assert "scene frame (120) or a time of the music in seconds (4.5s)" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["--beat-names", "counts"], ["--beat-check", "dancer"], ["--meter", "1"]])
def test_misspelt_values_are_usage_errors(argv, capsys):
    assert main(["detect", "take.blend", *argv]) == EXIT_USAGE
    assert "invalid choice" in capsys.readouterr().err


def test_a_run_writes_the_names_and_the_check_it_was_asked_for(tmp_path):
    takes = build_takes(tmp_path, SCENARIO)
    report = tmp_path / "r.json"
    code = main(["detect", str(takes["take"]), "--output", str(tmp_path / "out.blend"), "--report", str(report),
                 "--beat-names", "downbeats", "--beat-check", "none", "--meter", "3"])
    assert code == EXIT_OK
    r = json.loads(report.read_text())
    assert r["meter"] == 3 and r["beat_check"] == {"method": "none"}
    assert (r["params"]["beat_names"], r["params"]["beat_check"]) == ("downbeats", "none")
    down = [b["marker"] for b in r["beats"] if b["beat_in_bar"] == 1]
    assert down and all(m.startswith("dkp ") and m.split()[1].endswith(".1") for m in down)
    assert {b["marker"] for b in r["beats"] if b["beat_in_bar"] != 1} == {""}
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "out.blend"), load_ui=False, use_scripts=False)
    names = [m.name for m in bpy.context.scene.timeline_markers]
    assert sorted(n for n in names if n.startswith("dkp ")) == sorted(down)
    assert names.count("") == len(r["beats"]) - len(down)
