"""A beats file -> beat times (s): one time per line, ``beats --json`` output, or a JSON list."""

from __future__ import annotations

import json
import os

import bpy
import numpy as np

from ...core.errors import InvalidInputError


def parse_beat_file(path: str) -> np.ndarray:
    """Beat times (s) from a file: one time per line (``#`` comments, extra columns ignored), or the
    JSON that ``beats --json`` prints (``{"beats_s": [...]}``), or a JSON list of times.

    Raises
    ------
    InvalidInputError
        Missing or unreadable file, or a line that is not a time; the message names it.
    """
    if not path:
        raise InvalidInputError("beat source 'file' needs a beats file (one time in seconds per line)")
    path = bpy.path.abspath(path)
    if not os.path.isfile(path):
        raise InvalidInputError(f"beats file not found: {path}")
    try:
        text = open(path, encoding="utf-8").read()
    except (OSError, UnicodeDecodeError) as err:
        raise InvalidInputError(f"cannot read the beats file {path}: {err}") from None
    stripped = text.lstrip()
    if stripped.startswith(("{", "[")):
        try:
            data = json.loads(text)
        except ValueError as err:
            raise InvalidInputError(f"beats file {path} is not valid JSON: {err}") from None
        if isinstance(data, dict):
            for key in ("beats_s", "beat_times_s", "beats", "times_s"):
                if key in data:
                    data = data[key]
                    break
            else:
                raise InvalidInputError(f"beats file {path}: JSON object without 'beats_s' "
                                        f"(keys: {', '.join(map(str, data))})")
        try:
            times = np.asarray([float(v["time_s"] if isinstance(v, dict) else v) for v in data], dtype=float)
        except (TypeError, ValueError, KeyError) as err:
            raise InvalidInputError(f"beats file {path}: the beats are not numbers ({err})") from None
    else:
        values = []
        for n, line in enumerate(text.splitlines(), 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            first = line.replace(",", " ").replace(";", " ").split()[0]
            try:
                values.append(float(first))
            except ValueError:
                raise InvalidInputError(f"beats file {path}, line {n}: {first!r} is not a time in "
                                        f"seconds") from None
        times = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(times)):
        raise InvalidInputError(f"beats file {path} holds NaN or infinite times")
    if times.size == 0:
        raise InvalidInputError(f"beats file {path} holds no beat times")
    return np.unique(times)
