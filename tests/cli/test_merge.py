"""``summary merge``: shard summaries merged into one (``cli/merge.py``; simulated shards, no Blender).

Each simulated shard "runs" its takes with a deterministic stand-in for ``detect`` (the status
and seconds follow from the take's key), so sharded and unsharded runs must merge to the same
takes and totals, whatever order the shards ran in and however often.
"""

from __future__ import annotations

import hashlib
import json
import random

import pytest

from dance_keypose.cli import EXIT_FAILED, EXIT_OK, main, merge
from dance_keypose.cli import manifest as mf
from dance_keypose.core.errors import DanceKeyposeError

N_TAKES = 20


def _manifest(tmp_path, n=N_TAKES, name="takes.txt"):
    lines = [f"group{i % 3}/take_{i:02d}.blend" for i in range(n)]
    path = tmp_path / name
    path.write_text("# takes\n" + "\n".join(lines) + "\n", encoding="utf-8")
    return mf.read_manifest(path)


def _row(take: mf.Take) -> dict:
    """What a detect batch row would be for this take: status and time fixed by its line and key."""
    h = int(hashlib.sha256(take.key.encode()).hexdigest(), 16)
    status = ("ok", "ok", "ok", "empty", "failed")[take.line % 5]
    return {"input": take.input, "status": status, "ok": status != "failed",
            "error": "SceneError: no armature" if status == "failed" else None,
            "n_key_poses": 0 if status == "empty" else (None if status == "failed" else 3 + h % 7),
            "seconds": round(1 + (h % 1000) / 100, 3), "warnings": []}


def _run_shard(m, out, k, n, *, written_at, rows=None):
    takes = mf.shard_takes(m.takes, k, n)
    rows = rows if rows is not None else [_row(t) for t in takes]
    doc = merge.shard_summary(rows, manifest=m, shard=(k, n), written_at=written_at)
    path = out / mf.shard_summary_name(k, n)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def _comparable(merged: dict) -> dict:
    """The merge without what names the shards themselves."""
    drop = {"shards", "shards_absent"}
    out = {k: v for k, v in merged.items() if k not in drop}
    out["takes"] = [{k: v for k, v in r.items() if k not in ("shard", "summary")} for r in merged["takes"]]
    return out


def _expected_counts(m):
    counts = {s: 0 for s in merge.STATUSES}
    for t in m.takes:
        counts[_row(t)["status"]] += 1
    return counts


def test_sharded_runs_in_any_order_some_twice_merge_like_one_unsharded_run(tmp_path):
    m = _manifest(tmp_path)
    single = tmp_path / "single"
    _run_shard(m, single, 1, 1, written_at="2026-12-16T10:00:00+00:00")
    expected = merge.merge_summaries(single)

    order = [3, 1, 4, 2, 4, 1]  # shard 4 and shard 1 run twice
    random.Random(0).shuffle(order)
    sharded = tmp_path / "sharded"
    for i, k in enumerate(order):
        _run_shard(m, sharded, k, 4, written_at=f"2026-12-16T11:{i:02d}:00+00:00")
    got = merge.merge_summaries(sharded)

    assert _comparable(got) == _comparable(expected)
    assert [r["key"] for r in got["takes"]] == [t.key for t in m.takes]  # every take once, manifest order
    counts = _expected_counts(m)
    assert {s: got[f"n_{s}"] for s in merge.STATUSES} == counts and counts["missing"] == 0
    assert counts["ok"] and counts["empty"] and counts["failed"]  # the stand-in exercises each status
    assert got["n_takes"] == N_TAKES and got["shards_absent"] == []
    assert sorted(s["shard"] for s in got["shards"]) == ["1/4", "2/4", "3/4", "4/4"]
    seconds = sorted((_row(t)["seconds"] for t in m.takes), reverse=True)
    assert [r["seconds"] for r in got["slowest"]] == seconds[:10]
    assert got["seconds_total"] == pytest.approx(sum(seconds))


def test_a_shard_that_did_not_run_leaves_its_takes_missing(tmp_path):
    m = _manifest(tmp_path)
    out = tmp_path / "out"
    for k in (1, 2, 4):
        _run_shard(m, out, k, 4, written_at=f"2026-12-16T11:0{k}:00+00:00")
    got = merge.merge_summaries(out)
    missing = {r["key"] for r in got["takes"] if r["status"] == "missing"}
    assert missing == {t.key for t in mf.shard_takes(m.takes, 3, 4)}
    assert got["n_missing"] == len(missing) == 5 and got["shards_absent"] == ["3/4"]
    assert main(["summary", "merge", str(out)]) == EXIT_FAILED
    assert main(["summary", "merge", "--allow-failed", str(out)]) == EXIT_FAILED  # missing still fails


def test_takes_a_shard_never_started_are_missing(tmp_path):
    m = _manifest(tmp_path)
    takes = mf.shard_takes(m.takes, 1, 1)
    rows = [{**_row(t), "status": "ok", "ok": True} for t in takes[:-2]]
    rows += [{"input": t.input, "status": "not-started", "ok": False, "error": None, "seconds": None}
             for t in takes[-2:]]
    out = tmp_path / "out"
    _run_shard(m, out, 1, 1, written_at="2026-12-16T11:00:00+00:00", rows=rows)
    got = merge.merge_summaries(out)
    assert (got["n_ok"], got["n_missing"]) == (N_TAKES - 2, 2)
    assert [r["key"] for r in got["takes"] if r["status"] == "missing"] == [t.key for t in takes[-2:]]


def test_the_newest_summary_wins_when_two_list_a_take(tmp_path):
    m = _manifest(tmp_path)
    out = tmp_path / "out"
    failed = [{**_row(t), "status": "failed", "ok": False, "error": "worker died"} for t in m.takes]
    _run_shard(m, out, 1, 1, written_at="2026-12-16T09:00:00+00:00", rows=failed)  # an earlier job, N=1
    for k in (2, 1):  # re-run as two shards, later
        _run_shard(m, out, k, 2, written_at=f"2026-12-16T10:0{k}:00+00:00")
    got = merge.merge_summaries(out)
    assert {s: got[f"n_{s}"] for s in merge.STATUSES} == _expected_counts(m)
    assert {r["shard"] for r in got["takes"]} == {"1/2", "2/2"}


def test_rows_without_key_match_by_input_and_strangers_are_reported(tmp_path):
    m = _manifest(tmp_path)
    out = tmp_path / "out"
    rows = [_row(t) for t in m.takes] + [{"input": str(tmp_path / "other.blend"), "status": "ok", "ok": True}]
    path = _run_shard(m, out, 1, 1, written_at="2026-12-16T11:00:00+00:00", rows=rows)
    doc = json.loads(path.read_text())
    for row in doc["takes"]:
        row.pop("key")
    path.write_text(json.dumps(doc))
    got = merge.merge_summaries(out)
    assert got["n_missing"] == 0 and got["extra"] == [str(tmp_path / "other.blend")]
    assert any("not in the manifest" in w for w in got["warnings"])


def test_the_manifest_comes_from_the_summaries_or_the_command_line(tmp_path):
    m = _manifest(tmp_path)
    out = tmp_path / "out"
    _run_shard(m, out, 1, 1, written_at="2026-12-16T11:00:00+00:00")
    moved = tmp_path / "moved" / "takes.txt"
    moved.parent.mkdir()
    moved.write_bytes(open(m.path, "rb").read())
    (tmp_path / "takes.txt").unlink()
    with pytest.raises(DanceKeyposeError, match="give --manifest FILE"):
        merge.merge_summaries(out)
    got = merge.merge_summaries(out, manifest=moved)  # same bytes: no warning; rows matched by key
    assert got["warnings"] == [] and got["n_missing"] == 0
    moved.write_text(moved.read_text() + "group0/new_take.blend\n")
    got = merge.merge_summaries(out, manifest=moved)
    assert got["n_missing"] == 1 and "the manifest changed" in got["warnings"][0]


def test_merge_command_writes_the_summary_and_exits_by_status(tmp_path, capsys):
    m = _manifest(tmp_path)
    out = tmp_path / "out dir"
    rows = [{**_row(t), "status": "ok", "ok": True} for t in m.takes]
    _run_shard(m, out, 1, 1, written_at="2026-12-16T11:00:00+00:00", rows=rows)
    assert main(["summary", "merge", str(out)]) == EXIT_OK
    written = json.loads((out / mf.SUMMARY_NAME).read_text())
    assert written["kind"] == "merged" and written["n_ok"] == N_TAKES
    assert f"{N_TAKES} takes: {N_TAKES} ok, 0 empty, 0 failed, 0 missing" in capsys.readouterr().out
    rows[0].update(status="failed", ok=False, error="SceneError: no armature")
    _run_shard(m, out, 1, 1, written_at="2026-12-16T12:00:00+00:00", rows=rows)
    assert main(["summary", "merge", str(out)]) == EXIT_FAILED
    assert main(["summary", "merge", str(out), "--allow-failed"]) == EXIT_OK
    assert json.loads((out / mf.SUMMARY_NAME).read_text())["n_failed"] == 1
    assert main(["summary", "merge", str(tmp_path / "nowhere")]) == EXIT_FAILED
    assert "is not a folder" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["summary", "merge", str(empty)]) == EXIT_FAILED
    assert "no shard summaries" in capsys.readouterr().err


def test_write_shard_summary_names_the_file_and_keys_the_rows(tmp_path):
    m = _manifest(tmp_path, n=5)
    path = merge.write_shard_summary([_row(t) for t in m.takes], tmp_path / "o", manifest=m, shard=(1, 1))
    assert path.name == "dance_keypose_summary.shard-1-of-1.json"
    doc = json.loads(path.read_text())
    assert [r["key"] for r in doc["takes"]] == [t.key for t in m.takes]
    assert (doc["kind"], doc["shard"], doc["manifest_sha256"]) == ("shard", "1/1", m.sha256)
    assert not list((tmp_path / "o").glob("*.tmp"))


def test_one_row_and_document_format_for_batch_shard_and_merged_summaries(tmp_path):
    """A batch row (``summary.outcome``) passes through a shard summary and the merge unchanged."""
    from dance_keypose.cli.summary import OUTCOME_KEYS, outcome, summary_document

    m = _manifest(tmp_path, n=3)
    rows = [outcome(input=t.input, start=None, status="ok", output=f"/o/{i}.blend", report=f"/o/{i}.json",
                    n_beats=8, n_key_poses=i, tempo_bpm=120.0, warnings=[f"w{i}"]) for i, t in enumerate(m.takes)]
    rows[2] = outcome(input=m.takes[2].input, start=None, status="not_started")
    batch = summary_document(rows)
    shard = merge.shard_summary(rows, manifest=m, shard=(1, 1))
    _run_shard(m, tmp_path / "out", 1, 1, written_at="2026-12-16T11:00:00+00:00", rows=rows)
    merged = merge.merge_summaries(tmp_path / "out")
    for document in (shard, merged):
        assert set(batch) - {"n_interrupted", "n_not_started"} <= set(document)
        assert document["generator"] == batch["generator"] and document["schema"] == batch["schema"]
    assert (batch["kind"], shard["kind"], merged["kind"]) == ("batch", "shard", "merged")
    for i, (row, got) in enumerate(zip(rows[:2], merged["takes"][:2])):
        assert {k: got[k] for k in OUTCOME_KEYS} == {**row, "key": m.takes[i].key}
        assert set(got) == {*OUTCOME_KEYS, "shard", "summary"}
    assert merged["takes"][2]["status"] == "missing" and set(merged["takes"][2]) == {*OUTCOME_KEYS, "shard", "summary"}
    assert (merged["n_ok"], merged["n_missing"], merged["complete"]) == (2, 1, False)


def test_a_later_stopped_run_does_not_undo_a_finished_take(tmp_path):
    m = _manifest(tmp_path, n=4)
    out = tmp_path / "out"
    done = [{**_row(t), "status": "ok", "ok": True, "seconds": 3.0} for t in m.takes]
    _run_shard(m, out, 1, 1, written_at="2026-12-16T11:00:00+00:00", rows=done)
    stopped = {r["input"]: {**r, "status": "not_started", "ok": None, "seconds": None} for r in done}
    first = done[0]["input"]
    stopped[first] = {**done[0], "reused": True, "seconds": None}  # kept by the re-run: its first time stays
    for k in (1, 2):  # run again in 2 chunks, stopped
        rows = [stopped[t.input] for t in mf.shard_takes(m.takes, k, 2)]
        _run_shard(m, out, k, 2, written_at="2026-12-16T12:00:00+00:00", rows=rows)
    got = merge.merge_summaries(out)
    assert got["n_ok"] == 4 and got["n_missing"] == 0
    assert [r["seconds"] for r in got["takes"]] == [3.0] * 4 and got["takes"][0]["reused"] is True
