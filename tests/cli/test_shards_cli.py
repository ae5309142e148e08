"""``detect --manifest --shard`` for real (bpy module): shards in any order, some twice, merge like one run.

A library of 5 short synthetic takes (3 of them one scene) (two ``take.blend`` in different folders, one with spaces,
a ``.bvh`` + music line with per-take options, and a scene without an armature, which fails) is
run once unsharded into ``one/`` and as 3 shards into ``sharded/`` in the order 3, 1, 3, 2, 1 (the
repeats as a farm retries a task: the second shard 3 keeps its takes, the second shard 1 redoes
them with ``--no-skip-existing``). ``summary merge`` of the shards must list the same takes with
the same outcomes and totals as the unsharded run's own merged summary. (The tests run in file
order: the re-run test changes ``one/`` after the comparison.)
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy", reason="the bpy module is not installed")

from dance_keypose.cli import EXIT_FAILED, EXIT_OK, EXIT_USAGE  # noqa: E402
from dance_keypose.cli import manifest as mf  # noqa: E402
from tests.cli.takes import _cli, _sha, build_takes  # noqa: E402

#: Short takes with key poses (12 beats): building and detecting each stays a few seconds.
SCENARIO = {"name": "clean", "seed": 5, "fps": 30.0, "sr": 16000, "n_beats": 12}
#: What must agree between the sharded and the unsharded run, per take.
SAME = ("key", "input", "status", "ok", "error", "output", "report", "scene", "armature", "tempo_bpm",
        "n_beats", "n_key_poses", "warnings")


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """The takes, their manifest, and the unsharded run's merged summary."""
    root = tmp_path_factory.mktemp("shards")
    made = build_takes(root / "built", SCENARIO)
    lib = root / "mocap library"
    for folder in ("day 1", "day 2/dancer b", "day 3"):  # the scene's music is //media/...: link it too
        (lib / folder).mkdir(parents=True)
        os.symlink(made["take"], lib / folder / "take.blend")
        os.symlink(made["take"].parent / "media", lib / folder / "media")
    os.symlink(made["empty"], lib / "day 1" / "no rig.blend")
    (lib / "bvh").mkdir()
    for name in ("Dancer.bvh", "Dancer.flac"):
        os.symlink(made["take"].parent / "media" / name, lib / "bvh" / name)
    lines = ["# five takes", "day 1/take.blend", "day 2/dancer b/take.blend", "day 1/no rig.blend",
             json.dumps({"input": "bvh/Dancer.bvh", "audio": "bvh/Dancer.flac", "audio_offset": 0.0}),
             json.dumps({"input": "day 3/take.blend", "armature": "Dancer", "scene": "Scene"})]
    manifest = lib / "takes list.txt"
    manifest.write_text("\n".join(lines) + "\n", encoding="utf-8")
    hashes = {p: _sha(p) for p in (made["take"], made["empty"], made["bvh"], made["audio"])}
    one = root / "one"
    run = _cli("detect", "--manifest", manifest, "--out-dir", one, "--jobs", "2", cwd=root)
    return {"root": root, "lib": lib, "manifest": manifest, "one": one, "run": run, "hashes": hashes,
            "keys": [t.key for t in mf.read_manifest(manifest).takes]}


def _summary(folder: Path, name: str = mf.SUMMARY_NAME) -> dict:
    return json.loads((folder / name).read_text(encoding="utf-8"))


def _same(merged: dict) -> list[dict]:
    return [{k: row[k] for k in SAME} for row in merged["takes"]]


def test_one_unsharded_run_writes_its_shard_and_the_merged_summary(library):
    run = library["run"]
    assert run.returncode == EXIT_FAILED, run.stdout + run.stderr  # the take without a rig failed
    assert "5 of 5 takes done" not in run.stdout and "4 of 5 takes done, 0 without beats, 1 failed" in run.stdout
    merged, own = _summary(library["one"]), _summary(library["one"], mf.shard_summary_name(1, 1))
    assert [r["key"] for r in merged["takes"]] == library["keys"]
    assert (merged["kind"], own["kind"], own["shard"]) == ("merged", "shard", "1/1")
    assert (merged["n_ok"], merged["n_failed"], merged["n_missing"], merged["n_empty"]) == (4, 1, 0, 0)
    failed = next(r for r in merged["takes"] if r["status"] == "failed")
    assert failed["key"] == "day 1/no rig.blend" and "no armature" in failed["error"]
    # results mirror the inputs' relative paths: two take.blend never collide
    assert (library["one"] / "day 1" / "take_keyposes.blend").is_file()
    assert (library["one"] / "day 2" / "dancer b" / "take_keyposes.json").is_file()
    assert (library["one"] / "bvh" / "Dancer_keyposes.blend").is_file()
    for row in merged["takes"]:
        if row["status"] == "ok":
            report = json.loads(Path(row["report"]).read_text())
            assert report["run"]["version"] and report["key_poses"] and row["n_key_poses"] == len(report["key_poses"])
            assert "provenance" not in report  # the run's provenance is recorded once, under "run"
    assert merged["slowest"][0]["seconds"] >= merged["slowest"][-1]["seconds"] > 0
    assert {p: _sha(p) for p in library["hashes"]} == library["hashes"]  # inputs never written


def test_shards_in_any_order_some_twice_merge_like_the_unsharded_run(library):
    out = library["root"] / "sharded"
    runs = []
    for k, extra in ((3, ()), (1, ()), (3, ()), (2, ()), (1, ("--no-skip-existing",))):
        run = _cli("detect", "--manifest", library["manifest"], "--shard", f"{k}/3", "--out-dir", out,
                   "--allow-failed-takes", *extra, cwd=library["root"])
        assert run.returncode == EXIT_OK, run.stdout + run.stderr
        runs.append(run.stdout)
        assert not (out / mf.SUMMARY_NAME).exists()  # a shard writes only its own summary
    shard3 = _summary(out, mf.shard_summary_name(3, 3))
    assert all(r["reused"] for r in shard3["takes"] if r["status"] == "ok")  # the retry kept them
    assert "up to date, kept" in runs[2] and "up to date, kept" not in runs[4]
    merge = _cli("summary", "merge", out, cwd=library["root"])
    assert merge.returncode == EXIT_FAILED, merge.stdout + merge.stderr  # one take failed
    assert "5 takes: 4 ok, 0 empty, 1 failed, 0 missing" in merge.stdout
    merged, one = _summary(out), _summary(library["one"])
    keys = [r["key"] for r in merged["takes"]]
    assert keys == library["keys"] and len(set(keys)) == len(keys)
    assert sorted(r["shard"] for r in merged["takes"]) == sorted(
        f"{k}/3" for k in (1, 2, 3) for _ in mf.shard_takes(mf.read_manifest(library["manifest"]).takes, k, 3))
    one_rows = [{**r, "output": r["output"] and r["output"].replace(str(library["one"]), str(out)),
                 "report": r["report"] and r["report"].replace(str(library["one"]), str(out))} for r in _same(one)]
    assert _same(merged) == one_rows
    assert {k: merged[k] for k in ("n_takes", "n_ok", "n_empty", "n_failed", "n_missing")} == \
           {k: one[k] for k in ("n_takes", "n_ok", "n_empty", "n_failed", "n_missing")}
    assert merged["options"] == one["options"] and not merged["warnings"]
    assert merge.returncode == _cli("summary", "merge", out, "--allow-failed", cwd=library["root"]).returncode + 1


def test_a_rerun_keeps_what_is_done_and_no_skip_existing_redoes_it(library, tmp_path):
    out = library["one"]
    again = _cli("detect", "--manifest", library["manifest"], "--out-dir", out, "--allow-failed-takes",
                 "--skip-existing", cwd=library["root"])
    assert again.returncode == EXIT_OK, again.stdout + again.stderr
    assert "(4 up to date, kept)" in again.stdout  # the failed take ran again, the others were kept
    other = _cli("detect", "--manifest", library["manifest"], "--out-dir", out, "--mode", "no_music",
                 "--allow-failed-takes", cwd=library["root"])
    assert other.returncode == EXIT_OK and "up to date, kept" not in other.stdout  # other options: redone
    assert all(not r["reused"] for r in _summary(out)["takes"])


@pytest.mark.parametrize("args, message", [
    (["--manifest", "M", "take.blend"], "cannot go with it"),
    (["--manifest", "M", "--output", "o.blend"], "--output cannot go with it"),
    (["--manifest", "M", "--shard", "4/3"], "K must be 1..N"),
    (["--manifest", "M", "--shard", "two"], "--shard must be K/N"),
    (["take.blend", "--shard", "1/2"], "--shard K/N goes with --manifest"),
])
def test_bad_manifest_usage_is_refused_before_anything_runs(library, args, message, tmp_path):
    args = [str(library["manifest"]) if a == "M" else a for a in args]
    run = _cli("detect", *args, "--out-dir", tmp_path / "out", cwd=library["lib"] / "day 1")
    assert run.returncode == EXIT_USAGE and message in run.stderr, run.stderr
    assert not (tmp_path / "out").exists()


def test_one_take_skips_only_when_asked_and_needs_its_report(library, tmp_path):
    take = library["lib"] / "day 1" / "take.blend"
    output, report = tmp_path / "r.blend", tmp_path / "r.json"
    refused = _cli("detect", take, "--output", output, "--skip-existing")
    assert refused.returncode == EXIT_USAGE and "needs --report" in refused.stderr
    first = _cli("detect", take, "--output", output, "--report", report, "--skip-existing")
    assert first.returncode == EXIT_OK and "up to date" not in first.stdout, first.stderr
    kept = _cli("detect", take, "--output", output, "--report", report, "--skip-existing")
    assert kept.returncode == EXIT_OK and "up to date, kept" in kept.stdout
    redone = _cli("detect", take, "--output", output, "--report", report)  # one take: redone by default
    assert redone.returncode == EXIT_OK and "up to date" not in redone.stdout
