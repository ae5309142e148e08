"""Issue 22 (reliability round 3), the cases that need no Blender: manifests, shards, merges, option
ranges, a summary that cannot be written, stdout closed. Each test reproduces the review's case
(``reliability-round3.md``) and asserts the known answer.
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys

import pytest

from dance_keypose.cli import EXIT_FAILED, EXIT_OK, EXIT_USAGE, main, merge
from dance_keypose.cli import manifest as mf
from dance_keypose.core.errors import DanceKeyposeError
from tests.cli.takes import _env
from tests.conftest import ROOT

#: A command that must not hang ends within this (s).
NO_HANG_S = 60


def _one_line(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def _run(*args, timeout=NO_HANG_S, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "dance_keypose", *map(str, args)], capture_output=True, text=True,
                          env=_env(), cwd=ROOT, timeout=timeout, **kw)


# ---------------------------------------------------------------- M3, L6: manifests


def test_a_fifo_or_a_device_as_manifest_is_refused_at_once(tmp_path):
    fifo = tmp_path / "fifo.txt"
    os.mkfifo(fifo)  # no writer: reading it would wait for ever
    for args in (("detect", "--manifest", fifo, "--out-dir", tmp_path / "o"),
                 ("detect", "--manifest", "/dev/zero", "--out-dir", tmp_path / "o"),
                 ("summary", "merge", tmp_path, "--manifest", fifo)):
        proc = _run(*args)
        assert proc.returncode == EXIT_FAILED, proc.stderr
        assert "is not a regular file" in _one_line(proc.stderr)


def test_a_manifest_larger_than_the_limit_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(mf, "MAX_MANIFEST_BYTES", 1000)
    big = tmp_path / "big.txt"
    big.write_text("a.blend\n" * 200)
    with pytest.raises(mf.ManifestError, match="larger than"):
        mf.read_manifest(big)


def test_a_manifest_is_read_once_also_from_a_pipe(tmp_path):
    """``--manifest <(...)``: the takes and the merge come from the one reading (the pipe is empty after)."""
    read_end, write_end = os.pipe()
    os.write(write_end, b"day1/a.blend\nday1/b.blend\n")
    os.close(write_end)
    m = mf.read_manifest(f"/dev/fd/{read_end}")
    os.close(read_end)
    assert [t.key for t in m.takes] == ["day1/a.blend", "day1/b.blend"]
    out = tmp_path / "out"
    rows = [{"input": t.input, "status": "ok", "ok": True, "seconds": 1.0, "warnings": []} for t in m.takes]
    merge.write_shard_summary(rows, out, manifest=m, shard=(1, 1))
    path, merged = merge.write_merged(out, manifest=m)  # was: read the manifest's path again (lists no takes)
    assert merged["n_ok"] == 2 and merged["complete"] is True


# ---------------------------------------------------------------- M4: shards


def test_the_number_of_shards_is_bounded_at_parse_time(tmp_path):
    manifest = tmp_path / "m.txt"
    manifest.write_text("a.blend\n")
    proc = _run("detect", "--manifest", manifest, "--out-dir", tmp_path / "o",
                "--shard", "99999999999999999999/99999999999999999999")
    assert proc.returncode == EXIT_USAGE
    assert f"N must be at most {mf.MAX_SHARDS}" in _one_line(proc.stderr)
    assert mf.parse_shard(f"3/{mf.MAX_SHARDS}") == (3, mf.MAX_SHARDS)
    assert mf.parse_shard_summary_name("dance_keypose_summary.shard-1-of-100000000.json") is None


# ---------------------------------------------------------------- L4, L5: summary merge


def _shard_out(tmp_path):
    manifest = tmp_path / "m.txt"
    manifest.write_text("a.blend\nb.blend\n")
    m = mf.read_manifest(manifest)
    out = tmp_path / "out"
    rows = [{"input": t.input, "status": "ok", "ok": True, "seconds": 2.0, "warnings": []} for t in m.takes]
    path = merge.write_shard_summary(rows, out, manifest=m, shard=(1, 1))
    return m, out, path


@pytest.mark.parametrize("damage, message", [
    (lambda d: d.update(takes=["a.blend", 42]), "take 1 is a str, not an object"),
    (lambda d: d["takes"][0].update(key=["a", "b"]), "take 1 has a 'key' that is not text"),
    (lambda d: d["takes"][1].update(seconds="fast"), "take 2 has 'seconds' 'fast', not a number"),
    (lambda d: d.update(schema=2), "has summary schema 2; this version merges schema 1"),
    (lambda d: d.update(generator="other_tool"), "was not written by a dance_keypose shard"),
])
def test_merge_refuses_foreign_or_damaged_shard_summaries_in_one_line(tmp_path, damage, message):
    m, out, path = _shard_out(tmp_path)
    doc = json.loads(path.read_text())
    damage(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(DanceKeyposeError, match=message):
        merge.merge_summaries(out, manifest=m)
    proc = _run("summary", "merge", out)
    assert proc.returncode == EXIT_FAILED and message in _one_line(proc.stderr)


def test_merge_output_never_replaces_a_shard_summary_or_a_report(tmp_path, capsys):
    m, out, path = _shard_out(tmp_path)
    before = path.read_bytes()
    report = out / "a_keyposes.json"
    report.write_text(json.dumps({"generator": "dance_keypose", "schema": 1, "beats": [], "key_poses": []}))
    for target, what in ((path, "is a shard's summary"), (report, "is a take's report")):
        assert main(["summary", "merge", str(out), "--output", str(target)]) == EXIT_USAGE
        assert what in capsys.readouterr().err
    assert path.read_bytes() == before
    assert main(["summary", "merge", str(out)]) == EXIT_OK  # the default merged summary is fine
    assert main(["summary", "merge", str(out)]) == EXIT_OK  # and replaces itself


# ---------------------------------------------------------------- L11: --first-downbeat


def test_a_first_downbeat_past_any_music_is_refused_at_parse_time(tmp_path):
    take = tmp_path / "t.blend"
    take.write_bytes(b"BLENDER")
    proc = _run("detect", take, "--first-downbeat", "1e9s")
    assert proc.returncode == EXIT_USAGE and "lies past any music" in _one_line(proc.stderr)


# ---------------------------------------------------------------- L12: BVH Frame Time 0


def test_a_bvh_with_frame_time_zero_is_refused_before_the_import(tmp_path):
    bvh = tmp_path / "ft0.bvh"
    bvh.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
                   " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0\n0 0 0\n0 0 0\n")
    music = tmp_path / "m.wav"
    music.write_bytes(b"RIFF")
    proc = _run("detect", "--bvh", bvh, "--audio", music, "--output", tmp_path / "r.blend")
    assert proc.returncode == EXIT_FAILED
    assert "line 13: 'Frame Time: 0' is not a positive number of seconds per frame" in _one_line(proc.stderr)
    assert not (tmp_path / "r.blend").exists()


# ---------------------------------------------------------------- L1: a summary that cannot be written


def test_a_summary_that_cannot_be_written_is_one_line(tmp_path, monkeypatch, capsys):
    from dance_keypose.cli import summary as summary_module

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    earlier = summary_module.write_summary([], tmp_path / "out" / "dance_keypose_summary.json")  # an earlier run's
    monkeypatch.setattr(summary_module, "write_json", full)
    takes = [str(tmp_path / "in" / f"{name}.blend") for name in ("a", "b")]  # missing: they fail at the check
    assert main(["detect", *takes, "--out-dir", str(tmp_path / "out")]) == EXIT_FAILED
    err = capsys.readouterr().err
    assert _one_line(err) == (f"error: cannot write the summary in {tmp_path / 'out' / 'dance_keypose_summary.json'}"
                              ": No space left on device; no summary is left, the takes that ended have their "
                              "results and reports: run the same command again once there is room")
    assert not earlier.exists()  # the earlier run's summary would speak for this one (issue 22, hostile batch)


# ---------------------------------------------------------------- L7: stdout closed


def test_a_batch_goes_on_and_writes_its_summary_when_stdout_closes(tmp_path):
    takes = [tmp_path / "in" / f"{name}.blend" for name in ("a", "b", "c")]
    proc = subprocess.Popen([sys.executable, "-m", "dance_keypose", "detect", *map(str, takes), "--out-dir",
                             str(tmp_path / "out")], cwd=ROOT, env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdout.close()  # `| head -0`: every progress line meets a closed pipe
    err = proc.stderr.read()
    assert proc.wait(timeout=NO_HANG_S) == EXIT_FAILED  # three missing takes failed, as they should
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    summary = json.loads((tmp_path / "out" / "dance_keypose_summary.json").read_text())
    assert summary["n_takes"] == 3 and summary["n_failed"] == 3


def test_beats_ends_quietly_when_stdout_closes(tmp_path):
    import numpy as np
    import soundfile

    from dance_keypose_synth import make_scenario

    music = tmp_path / "m.flac"
    soundfile.write(str(music), np.asarray(make_scenario("clean", seed=0, sr=16000, n_beats=40).samples,
                                           np.float32), 16000)
    proc = subprocess.Popen([sys.executable, "-m", "dance_keypose", "beats", str(music)], cwd=ROOT, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.stdout.close()
    err = proc.stderr.read()
    assert proc.wait(timeout=NO_HANG_S) == 141 and "Traceback" not in err, err
