"""Bring your own beats (issue 11): times-only files as ``parse_beat_file`` reads them, beats --json,
and the beat/downbeat TSV of the usual neural trackers."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dance_keypose.core.beat_file import parse_beat_text, read_beat_file, read_beat_times
from dance_keypose.core.errors import InvalidInputError


def test_one_time_per_line_with_comments_and_extra_columns(tmp_path):
    f = tmp_path / "b.txt"
    f.write_text("# my beats\n0.5\n1.0, 0.9 strength\n\n1.5;x\n1.0\n")
    out = read_beat_file(f)
    np.testing.assert_array_equal(out.times_s, [0.5, 1.0, 1.5])  # sorted, unique
    assert out.positions is None and out.meter is None
    np.testing.assert_array_equal(read_beat_times(f), out.times_s)


def test_the_neural_trackers_tsv_gives_positions_and_meter(tmp_path):
    f = tmp_path / "b.beats"
    f.write_text("0.30\t3\n0.80\t1\n1.30\t2\n1.80\t3\n2.30 1\n")
    out = read_beat_file(f)
    np.testing.assert_array_equal(out.times_s, [0.3, 0.8, 1.3, 1.8, 2.3])
    np.testing.assert_array_equal(out.positions, [3, 1, 2, 3, 1])
    assert out.meter == 3


def test_beat_downbeat_labels_count_on_from_each_downbeat():
    out = parse_beat_text("0.2\tBeat\n0.5\tDownBeat\n0.8\tBeat\n1.1\tBeat\n1.4\tDownBeat\n1.7\tBeat\n")
    np.testing.assert_array_equal(out.positions, [0, 1, 2, 3, 1, 2])
    assert out.meter == 3


def test_the_annotation_files_of_the_shared_data():
    from tests.conftest import shared_data

    out = read_beat_file(shared_data("music", "ballroom_Waltz_Media-105901", "Media-105901.beats"))
    assert out.meter == 3 and out.times_s.size == 40 and set(out.positions) == {1, 2, 3}
    salsa = read_beat_file(shared_data("dance", "salsa_3dlife_bertrand_c3_t1", "bertrand_c3_t1_feetcam-beats.txt"))
    assert salsa.times_s.size == 83 and np.count_nonzero(salsa.positions == 1) == 21


def test_beats_json_round_trip_with_counts():
    text = json.dumps({"tempo_bpm": 120.0, "beats_s": [0.5, 1.0, 1.5, 2.0], "beat_in_bar": [4, 1, 2, 3],
                       "meter": 4})
    out = parse_beat_text(text)
    np.testing.assert_array_equal(out.times_s, [0.5, 1.0, 1.5, 2.0])
    np.testing.assert_array_equal(out.positions, [4, 1, 2, 3])
    assert out.meter == 4
    unknown = parse_beat_text(json.dumps({"beats_s": [0.5, 1.0], "beat_in_bar": [0, 0]}))
    assert unknown.meter is None and unknown.positions.tolist() == [0, 0]


@pytest.mark.parametrize("text", ['[0.5, 1.0, 1.5]', '[{"time_s": 0.5}, {"time_s": 1.0}, {"time_s": 1.5}]',
                                  '{"beat_times_s": [1.5, 0.5, 1.0]}', '{"times_s": [0.5, 1.0, 1.5]}'])
def test_json_lists_and_objects(text):
    out = parse_beat_text(text)
    np.testing.assert_array_equal(out.times_s, [0.5, 1.0, 1.5])
    assert out.positions is None


@pytest.mark.parametrize("text, match", [
    ("0.5\nabc\n", "line 2: 'abc' is not a time"), ("", "no beat times"), ("# only\n", "no beat times"),
    ("0.5\nnan\n", "NaN or infinite"), ("{bad", "not valid JSON"), ('{"x": [1]}', "without 'beats_s'"),
    ('["a"]', "not numbers"), ('{"beats_s": [0.5, 1.0], "beat_in_bar": [1]}', "1 beat_in_bar values for 2"),
])
def test_bad_files_say_what_is_wrong(text, match):
    with pytest.raises(InvalidInputError, match=match):
        parse_beat_text(text)


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(InvalidInputError, match="needs a beats file"):
        read_beat_file("")
    with pytest.raises(InvalidInputError, match="not found"):
        read_beat_file(tmp_path / "nope.txt")
    bad = tmp_path / "bin.txt"
    bad.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(InvalidInputError, match="cannot read"):
        read_beat_file(bad)


# ---------------------------------------------------------------- issue 22 (M2, L9): misread files


def test_decimal_commas_are_refused_with_the_line_and_the_fix(tmp_path):
    f = tmp_path / "comma.txt"
    f.write_text("0,6000\n1,3059\n2,0118\n2,7176\n")  # was read as times 0, 1, 2 s with positions 6000, ...
    with pytest.raises(InvalidInputError, match=r"line 1: '0,6000' has a decimal comma.*\(0\.6000\)"):
        read_beat_file(f)
    with pytest.raises(InvalidInputError, match=r"line 2: '1,05' has a decimal comma"):
        parse_beat_text("0.5\n1,05\n")  # a leading zero is no position in bar


def test_time_comma_position_is_still_read_as_time_and_position():
    out = parse_beat_text("1,1\n2,2\n3,3\n4,1\n")
    np.testing.assert_array_equal(out.times_s, [1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(out.positions, [1, 2, 3, 1])
    assert out.meter == 3


def test_a_utf8_byte_order_mark_is_read(tmp_path):
    f = tmp_path / "bom.txt"
    f.write_bytes("\ufeff0.6000\n1.3059\n2.0118\n".encode("utf-8"))
    np.testing.assert_array_equal(read_beat_file(f).times_s, [0.6, 1.3059, 2.0118])


def test_positions_that_do_not_count_bars_are_refused():
    with pytest.raises(InvalidInputError, match=r"position 7 after 4 at 2\.500 s"):
        parse_beat_text("0.5\t1\n1.0\t2\n1.5\t3\n2.0\t4\n2.5\t7\n3.0\t1\n")  # was meter 7 at confidence 1


def test_a_huge_beats_file_is_refused(tmp_path, monkeypatch):
    import dance_keypose.core.beat_file as beat_file

    monkeypatch.setattr(beat_file, "MAX_BYTES", 100)
    f = tmp_path / "big.txt"
    f.write_text("0.5\n" * 30)
    with pytest.raises(InvalidInputError, match="larger than"):
        read_beat_file(f)
