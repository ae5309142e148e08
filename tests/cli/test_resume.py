"""The one skip mechanism (``cli/resume.py``): when a take's earlier result is kept (pure, no Blender).

A report is written as ``take.run_job`` writes it (``status``, ``run`` = :func:`resume.fingerprint`,
the generator); then every part of the fingerprint and the result's presence is changed in turn.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
import tomllib

import pytest

from dance_keypose.cli import resume
from dance_keypose.cli.jobs import Job
from dance_keypose.cli.outputs import GENERATOR
from dance_keypose.run_options import RunOptions
from tests.conftest import ROOT


@pytest.fixture
def job(tmp_path):
    bvh, audio = tmp_path / "t.bvh", tmp_path / "m.flac"
    bvh.write_text("HIERARCHY")
    audio.write_bytes(b"fLaC")
    for path in (bvh, audio):
        os.utime(path, (1_000_000, 1_000_000))
    return Job(label="t.bvh", options=RunOptions(), bvh=str(bvh), audio=str(audio), audio_offset_s=0.5,
               output=str(tmp_path / "t_keyposes.blend"), report=str(tmp_path / "t_keyposes.json"))


def _made(job, *, status="ok", run=None, generator=GENERATOR):
    if status == "ok":
        with open(job.output, "wb") as f:
            f.write(b"BLENDER")
    report = {"generator": generator, "status": status, "beats": [0.5, 1.0, 1.5], "key_poses": [{}, {}],
              "tempo_bpm": 120.0, "warnings": [], "run": resume.fingerprint(job) if run is None else run}
    with open(job.report, "w", encoding="utf-8") as f:
        json.dump(report, f)


def test_a_complete_identical_run_is_kept_with_its_counts(job):
    assert resume.reused_row(job) is None  # nothing yet
    _made(job)
    row = resume.reused_row(job)
    assert row["reused"] is True and row["status"] == "ok" and row["output"] == job.output
    assert (row["n_beats"], row["n_key_poses"], row["tempo_bpm"]) == (3, 2, 120.0)


def test_an_empty_run_is_kept_without_a_result_file(job):
    _made(job, status="empty")
    row = resume.reused_row(job)
    assert row["status"] == "empty" and row["output"] is None


@pytest.mark.parametrize("change", ["options", "audio_offset", "input_mtime", "input_size", "same_size_and_time",
                                    "version",
                                    "result_missing", "result_empty", "failed", "not_ours", "no_run_block"])
def test_anything_different_runs_again(job, change, monkeypatch):
    _made(job)
    if change == "options":
        job = dataclasses.replace(job, options=dataclasses.replace(job.options, armature="Other"))
    elif change == "audio_offset":
        job = dataclasses.replace(job, audio_offset_s=0.25)
    elif change == "input_mtime":  # replaced by an older copy: "newer than the result" would miss it
        os.utime(job.audio, (500_000, 500_000))
    elif change == "input_size":
        with open(job.bvh, "a") as f:
            f.write(" ROOT")
        os.utime(job.bvh, (1_000_000, 1_000_000))
    elif change == "same_size_and_time":  # other music of the same size, its old time put back (cp -p, touch -r)
        time.sleep(0.01)  # the status-change time moves on (the file system's clock ticks at least this often)
        with open(job.audio, "wb") as f:
            f.write(b"fLaD")
        os.utime(job.audio, (1_000_000, 1_000_000))
    elif change == "version":
        monkeypatch.setattr(resume, "version", lambda: "99.0.0")
    elif change == "result_missing":
        os.unlink(job.output)
    elif change == "result_empty":
        open(job.output, "wb").close()
    elif change == "failed":
        _made(job, status="failed")
    elif change == "not_ours":
        _made(job, generator="someone else")
        with open(job.report) as f:
            doc = json.load(f)
        doc.pop("generator")
        doc.pop("beats")
        with open(job.report, "w") as f:
            json.dump(doc, f)
    elif change == "no_run_block":
        _made(job, run={})
    assert resume.reused_row(job) is None


def test_a_figure_asked_for_must_be_there(job, tmp_path):
    job = dataclasses.replace(job, figure=str(tmp_path / "t_keyposes.png"))
    _made(job)
    assert resume.reused_row(job) is None
    (tmp_path / "t_keyposes.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    assert resume.reused_row(job)["reused"] is True


def test_the_version_is_the_extension_manifests():
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text(encoding="utf-8"))
    assert resume.version() == manifest["version"]
    assert resume.fingerprint(Job(label="x", options=RunOptions()))["version"] == manifest["version"]
