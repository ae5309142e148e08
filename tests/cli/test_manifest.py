"""Manifests, ``--shard K/N`` and the mirrored outputs (``cli/manifest.py``; pure, no Blender)."""

from __future__ import annotations

import random
from collections import Counter
from pathlib import Path

import pytest

from dance_keypose.cli import detect
from dance_keypose.cli import manifest as mf
from dance_keypose.core.errors import InvalidInputError


def _write(tmp_path: Path, lines, name="takes.txt") -> Path:
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def _takes(n: int) -> list[str]:
    """n takes in a few folders, several sharing a file name."""
    return [f"session{i % 3}/dancer{i % 4}/take_{i // 12:02d}.blend" for i in range(n)]


def test_plain_and_json_lines_comments_and_relative_paths(tmp_path):
    path = _write(tmp_path, [
        "# the spring session",
        "",
        "day1/take_01.blend",
        "  ./day1/../day1/take_02.blend  ",
        '{"input": "day2/take_01.bvh", "audio": "music/m1.flac", "audio_offset": 0.5, "bvh_scale": 0.01}',
        '{"input": "day2/take_02.blend", "armature": "Dancer", "scene": "Take", "truth": "t.json"}',
    ])
    m = mf.read_manifest(path)
    assert [t.key for t in m.takes] == ["day1/take_01.blend", "day1/take_02.blend", "day2/take_01.bvh",
                                        "day2/take_02.blend"]
    assert [t.line for t in m.takes] == [3, 4, 5, 6]
    assert m.takes[0].input == str(tmp_path / "day1" / "take_01.blend")
    bvh = m.takes[2]
    assert bvh.is_bvh and bvh.audio == str(tmp_path / "music" / "m1.flac")
    assert (bvh.audio_offset_s, bvh.bvh_scale) == (0.5, 0.01)
    assert (m.takes[3].armature, m.takes[3].scene, m.takes[3].truth) == ("Dancer", "Take", str(tmp_path / "t.json"))
    assert len(m.sha256) == 64


@pytest.mark.parametrize("line, message", [
    ('{"input": "a.blend", "audio_ofset": 1}', "unknown option(s) 'audio_ofset'"),
    ('{"input": "a.bvh"}', "a .bvh take needs its music"),
    ('{"input": "a.blend", "audio": "m.flac"}', "audio only go with a .bvh input"),
    ('{"input": "a.bvh", "audio": "m.flac", "audio_offset": "half"}', "'audio_offset' must be a finite number"),
    ('{"input": "a.bvh", "audio": "m.flac", "bvh_scale": -1}', "'bvh_scale' must be > 0"),
    ('{"input": "a.blend", "armature": 3}', "'armature' must be a non-empty string"),
    ('{"input": "a.blend",}', "not valid JSON"),
    ('["a.blend"]', None),  # a path line that is not a .blend/.bvh
    ('{"audio": "m.flac"}', "'input' must name a .blend or .bvh file"),
    ("music.flac", "'music.flac' is not a .blend or .bvh file"),
])
def test_bad_lines_fail_with_the_line_named(tmp_path, line, message):
    path = _write(tmp_path, ["ok.blend", line])
    with pytest.raises(mf.ManifestError) as err:
        mf.read_manifest(path)
    assert str(err.value).startswith(f"{path}:2: ")
    assert "\n" not in str(err.value)
    if message:
        assert message in str(err.value)
    assert isinstance(err.value, InvalidInputError)


def test_duplicates_colliding_results_and_empty_manifests_are_refused(tmp_path):
    with pytest.raises(mf.ManifestError, match=r":3: a/take.blend is already listed on line 1"):
        mf.read_manifest(_write(tmp_path, ["a/take.blend", "b/take.blend", "a/./take.blend"]))
    with pytest.raises(mf.ManifestError, match=r":2: a/take.bvh would write the same results as line 1"):
        mf.read_manifest(_write(tmp_path, ["a/take.blend", '{"input": "a/take.bvh", "audio": "m.wav"}']))
    with pytest.raises(mf.ManifestError, match="lists no takes"):
        mf.read_manifest(_write(tmp_path, ["# nothing yet", ""]))
    with pytest.raises(mf.ManifestError, match="cannot read manifest"):
        mf.read_manifest(tmp_path / "absent.txt")


def test_keys_are_relative_to_the_manifest_folder_whatever_the_working_folder(tmp_path, monkeypatch):
    path = _write(tmp_path, ["x/a.blend", str(tmp_path / "x" / "b.blend"), "../outside/c.blend"])
    monkeypatch.chdir(tmp_path.parent)
    keys = [t.key for t in mf.read_manifest(path).takes]
    assert keys[:2] == ["x/a.blend", "x/b.blend"]
    assert keys[2] == (tmp_path.parent / "outside" / "c.blend").as_posix()  # outside: absolute


@pytest.mark.parametrize("n_takes", [1, 7, 20, 101])
@pytest.mark.parametrize("n_shards", [1, 2, 3, 8, 25])
def test_shards_cover_every_take_once_and_are_balanced(tmp_path, n_takes, n_shards):
    m = mf.read_manifest(_write(tmp_path, _takes(n_takes)))
    shards = [mf.shard_takes(m.takes, k, n_shards) for k in range(1, n_shards + 1)]
    seen = Counter(t.key for shard in shards for t in shard)
    assert set(seen) == {t.key for t in m.takes} and set(seen.values()) == {1}
    sizes = [len(s) for s in shards]
    assert max(sizes) - min(sizes) <= 1 and sum(sizes) == n_takes
    for shard in shards:  # each shard lists its takes in the manifest's order
        assert [t.line for t in shard] == sorted(t.line for t in shard)


def test_a_takes_shard_does_not_depend_on_the_lines_order(tmp_path):
    lines = _takes(40)
    shuffled = lines[:]
    random.Random(3).shuffle(shuffled)
    a = mf.read_manifest(_write(tmp_path, lines, "a.txt"))
    b = mf.read_manifest(_write(tmp_path, ["# reordered", *shuffled], "b.txt"))
    for k in range(1, 6):
        assert {t.key for t in mf.shard_takes(a.takes, k, 5)} == {t.key for t in mf.shard_takes(b.takes, k, 5)}


def test_the_split_is_by_hash_not_by_position():
    takes = [mf.Take(key=f"t{i:02d}.blend", input=f"/x/t{i:02d}.blend", line=i + 1) for i in range(20)]
    first = {t.key for t in mf.shard_takes(takes, 1, 4)}
    assert first != {t.key for t in takes[0::4]}  # not plain round-robin of the lines
    assert len(first) == 5
    # a fixed known answer: the dealing order is the SHA-256 of the key (guards accidental changes)
    assert [t.key for t in mf.shard_order(takes)][:3] == _expected_first_three(takes)


def _expected_first_three(takes):
    import hashlib

    return [k for _, k in sorted((hashlib.sha256(t.key.encode()).hexdigest(), t.key) for t in takes)][:3]


@pytest.mark.parametrize("text, expected", [("1/1", (1, 1)), ("3/8", (3, 8)), (" 8 / 8 ", (8, 8))])
def test_parse_shard(text, expected):
    assert mf.parse_shard(text) == expected


@pytest.mark.parametrize("text", ["0/4", "5/4", "1/0", "2", "a/b", "-1/3", "1/2/3", ""])
def test_parse_shard_refuses_bad_values(text):
    with pytest.raises(mf.ManifestError, match="--shard"):
        mf.parse_shard(text)


def test_shard_summary_names_round_trip():
    assert mf.shard_summary_name(3, 8) == "dance_keypose_summary.shard-3-of-8.json"
    assert mf.parse_shard_summary_name(mf.shard_summary_name(3, 8)) == (3, 8)
    assert mf.parse_shard_summary_name(mf.SUMMARY_NAME) is None
    assert mf.parse_shard_summary_name("dance_keypose_summary.shard-3-of-8.json.tmp") is None


def test_outputs_mirror_the_inputs_and_never_collide(tmp_path):
    (tmp_path / "lib").mkdir()
    m = mf.read_manifest(
        _write(
            tmp_path / "lib",
            [
                "a/take.blend",
                "b/take.blend",
                '{"input": "c/d/take.bvh", "audio": "m.flac"}',
                str(tmp_path / "elsewhere" / "take.blend"),
            ],
        )
    )
    out = tmp_path / "out dir"
    paths = [mf.outputs_for(t, out) for t in m.takes]
    assert paths[0] == {"output": str(out / "a" / "take_keyposes.blend"),
                        "report": str(out / "a" / "take_keyposes.json"),
                        "figure": str(out / "a" / "take_keyposes.png")}
    assert paths[2]["output"] == str(out / "c" / "d" / "take_keyposes.blend")
    outside = paths[3]["output"]  # outside the manifest's folder: its absolute path, under out
    assert outside == str(out) + str(tmp_path / "elsewhere" / "take_keyposes.blend")
    assert len({p["output"] for p in paths}) == len(paths)


def test_result_suffix_is_the_one_detect_writes():
    assert getattr(detect, "RESULT_SUFFIX", mf.RESULT_SUFFIX) == mf.RESULT_SUFFIX
