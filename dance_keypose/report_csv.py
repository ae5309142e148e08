"""The structure of a run as one CSV table for other tools (Maya, Unreal, video editors): beats, bars,
key poses and moves, written from the JSON report (:func:`dance_keypose.report.report_dict`).

One row per item, grouped in that order::

    kind,number,frame,end_frame,audio_s,bar,beat_in_bar,label,name
    beat,1,242.0,,2.80,1,1,,dkp 1.1 [1]
    bar,1,242.0,,2.80,1,1,,dkp 1.1 [1]
    key_pose,1,242,,,,,A,Dancer key 01 @ f242
    move,1,1,242,,,,A,

``frame`` is the scene frame (a beat's may be fractional: the marker sits on the nearest one),
``end_frame`` the last frame (inclusive) of a move, ``audio_s`` the beat's time in the music file
(seconds from its first sample), ``bar``/``beat_in_bar`` its count (empty when unknown), ``label``
the move's label, ``name`` the marker's or the pose asset's name. Pure Python: no Blender import.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

COLUMNS = ("kind", "number", "frame", "end_frame", "audio_s", "bar", "beat_in_bar", "label", "name")


def _blank(value):
    return "" if value is None else value


def csv_rows(report: dict) -> list[dict]:
    """The rows of :data:`COLUMNS` for ``report`` (a report dict): beats, bars (their downbeats), key poses,
    moves (the report's segments)."""
    rows = []
    beats = report.get("beats") or []
    for n, b in enumerate(beats, 1):
        rows.append({"kind": "beat", "number": n, "frame": b["frame"], "audio_s": b.get("audio_s"),
                     "bar": b.get("bar"), "beat_in_bar": b.get("beat_in_bar") or None, "name": b.get("marker")})
    for b in beats:
        if b.get("beat_in_bar") == 1 and b.get("bar") is not None:
            rows.append({"kind": "bar", "number": b["bar"], "frame": b["frame"], "audio_s": b.get("audio_s"),
                         "bar": b["bar"], "beat_in_bar": 1, "name": b.get("marker")})
    for n, k in enumerate(report.get("key_poses") or [], 1):
        rows.append({"kind": "key_pose", "number": n, "frame": k["frame"], "label": k.get("label"),
                     "name": k.get("asset")})
    for n, seg in enumerate(report.get("segments") or [], 1):
        start, end = seg["frames"]
        rows.append({"kind": "move", "number": n, "frame": start, "end_frame": end, "label": seg.get("label")})
    return [{c: _blank(row.get(c)) for c in COLUMNS} for row in rows]


def csv_text(report: dict) -> str:
    """The whole CSV document (header first, ``\\n`` line ends)."""
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(csv_rows(report))
    return out.getvalue()


def write_csv(report: dict, path: str | os.PathLike) -> Path:
    """Write :func:`csv_text` to ``path`` whole (a temporary file renamed over it); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temp = path.with_name(f".{path.name}.tmp")
    temp.write_text(csv_text(report), encoding="utf-8")
    os.replace(temp, path)
    return path
