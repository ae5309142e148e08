"""Manifests of takes, their deterministic shards, and where each take's results go.

A manifest is a text file, one take a line; blank lines and lines starting with ``#`` are
skipped. A line is either a path (a ``.blend``, or a ``.bvh`` only with the JSON form, which
names its music) or a JSON object with per-take options::

    # takes of the spring session
    day1/take_01.blend
    {"input": "day2/take_01.bvh", "audio": "day2/music_01.flac", "audio_offset": 0.5}
    {"input": "day2/take_02.blend", "armature": "Dancer", "scene": "Take"}

Relative paths are relative to the manifest's folder. Each take's **key** is its input path
relative to that folder (``/``-separated, ``.``/``..`` folded; an input outside the folder
keeps its absolute path as key): it names the take everywhere (shards, summaries, merge),
whatever the order of the lines and whichever machine reads them.

``--shard K/N`` (K = 1..N): the takes sorted by a SHA-256 of their key, dealt round-robin, so
every take is in exactly one shard, shard sizes differ by at most one, and a take's shard does
not depend on the lines' order. (It does depend on the set of takes: every shard of one job must
read the same manifest; the summaries record its digest.)

Results mirror the inputs under ``--out-dir``: ``day1/take_01.blend`` ->
``OUT/day1/take_01_keyposes.{blend,json,png}`` (:func:`outputs_for`), so two takes with the
same file name in different folders never collide. A take whose result and report are complete
and up to date is kept, not run again (:mod:`.resume`, the one skip mechanism of ``detect``).
Summaries in ``OUT``: a run without
``--shard`` writes :data:`SUMMARY_NAME`; shard K of N writes :func:`shard_summary_name` (K, N)
= ``dance_keypose_summary.shard-K-of-N.json``, and ``summary merge OUT`` (:mod:`.merge`) merges
those into :data:`SUMMARY_NAME`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import posixpath
import re
from collections.abc import Sequence
from pathlib import Path, PurePosixPath

from ..core.errors import InvalidInputError
from .summary import SUMMARY_NAME  # noqa: F401 - the batch summary (unsharded, or the shards merged)

#: Suffix of each take's result file, report and figure (``<stem>_keyposes.blend``).
RESULT_SUFFIX = "_keyposes"
#: Per-take options of a JSON line (besides ``input``) and the type each must have.
TAKE_OPTIONS = {"audio": str, "audio_offset": float, "armature": str, "scene": str,
                "bvh_scale": float, "sound_strip": str, "truth": str}
_PATH_OPTIONS = ("audio", "truth")
#: How the shard summaries are named (K and N the shard's numbers, :func:`shard_summary_name`).
SHARD_SUMMARY_PATTERN = "dance_keypose_summary.shard-K-of-N.json"
_SHARD_NAME = re.compile(r"^dance_keypose_summary\.shard-(\d+)-of-(\d+)\.json$")
_INPUT_SUFFIXES = (".blend", ".bvh")
#: A manifest larger than this is not a list of takes (``/dev/zero``, a video named by mistake).
MAX_MANIFEST_BYTES = 64 * 2**20
#: ``--shard K/N``: N at most this (a farm of more machines than takes gains nothing; a typo such as
#: ``1/100000000`` would have ``summary merge`` list a hundred million absent shards).
MAX_SHARDS = 10_000


class ManifestError(InvalidInputError):
    """A manifest line or a ``--shard`` value that cannot be used (the message names the line)."""


@dataclasses.dataclass(frozen=True)
class Take:
    """One take of a manifest.

    Attributes
    ----------
    key : str
        The input relative to the manifest's folder, ``/``-separated (absolute when outside).
    input : str
        Absolute path of the ``.blend`` or ``.bvh``.
    line : int
        Line number in the manifest (1-based), for messages.
    audio, armature, scene, sound_strip, truth : str or None
        Per-take options (``audio`` and ``truth`` absolute).
    audio_offset_s : float
        Music time (s) at the take's first frame (``.bvh`` takes).
    bvh_scale : float or None
        BVH units -> metres (``.bvh`` takes; None = detected).
    """

    key: str
    input: str
    line: int
    audio: str | None = None
    audio_offset_s: float = 0.0
    armature: str | None = None
    scene: str | None = None
    bvh_scale: float | None = None
    sound_strip: str | None = None
    truth: str | None = None

    @property
    def is_bvh(self) -> bool:
        return self.input.lower().endswith(".bvh")


@dataclasses.dataclass(frozen=True)
class Manifest:
    """The takes of a manifest file, in the file's order, and the file's SHA-256."""

    path: str
    takes: tuple[Take, ...]
    sha256: str

    @property
    def folder(self) -> Path:
        return Path(self.path).parent


def take_key(path: str | os.PathLike, folder: str | os.PathLike) -> str:
    """The stable key of an input: relative to ``folder``, ``/``-separated, ``.``/``..`` folded."""
    absolute = os.path.normpath(os.path.join(os.path.abspath(folder), os.fspath(path)))
    try:
        rel = os.path.relpath(absolute, os.path.abspath(folder))
    except ValueError:  # another drive (Windows)
        rel = None
    if rel is None or rel == os.pardir or rel.startswith(os.pardir + os.sep):
        return absolute.replace(os.sep, "/")
    return posixpath.normpath(rel.replace(os.sep, "/"))


def read_manifest(path: str | os.PathLike) -> Manifest:
    """Read and validate a manifest (module docstring).

    Raises
    ------
    ManifestError
        For an unreadable file, a bad line (``MANIFEST:LINE: what is wrong``), a take listed
        twice, two takes whose results would collide, or a manifest without takes.
    """
    path = os.path.abspath(path)
    data = _read_once(path)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ManifestError(f"manifest {path} is not UTF-8 text") from None
    folder = os.path.dirname(path)
    takes: list[Take] = []
    first_line: dict[str, int] = {}
    result_of: dict[str, int] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        where = f"{path}:{number}"
        take = _parse_line(line, where=where, number=number, folder=folder)
        if take.key in first_line:
            raise ManifestError(f"{where}: {take.key} is already listed on line {first_line[take.key]}")
        first_line[take.key] = number
        result = _result_stem(take.key).casefold()
        if result in result_of:
            raise ManifestError(f"{where}: {take.key} would write the same results as line {result_of[result]} "
                                f"({_result_stem(take.key)}{RESULT_SUFFIX}.*): rename one of them")
        result_of[result] = number
        takes.append(take)
    if not takes:
        raise ManifestError(f"manifest {path} lists no takes (one path or JSON object a line)")
    return Manifest(path=path, takes=tuple(takes), sha256=hashlib.sha256(data).hexdigest())


def _read_once(path: str) -> bytes:
    """The manifest's bytes, read once: a regular file or a pipe (``<(...)``) up to
    :data:`MAX_MANIFEST_BYTES`; a FIFO without a writer, a device or a folder is refused at once."""
    import stat

    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise ManifestError(f"cannot read manifest {path}: {exc.strerror or exc}") from None
    piped = stat.S_ISFIFO(mode) and path.startswith(("/dev/fd/", "/proc/self/fd/"))  # process substitution
    if not (stat.S_ISREG(mode) or piped):
        raise ManifestError(f"manifest {path} is not a regular file (a folder, FIFO or device): name a text "
                            "file of takes")
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_MANIFEST_BYTES + 1)
    except OSError as exc:
        raise ManifestError(f"cannot read manifest {path}: {exc.strerror or exc}") from None
    if len(data) > MAX_MANIFEST_BYTES:
        raise ManifestError(f"manifest {path} is larger than {MAX_MANIFEST_BYTES // 2**20} MB: it is not a list "
                            "of takes")
    return data


def _parse_line(line: str, *, where: str, number: int, folder: str) -> Take:
    if line.startswith("{"):
        try:
            entry = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ManifestError(f"{where}: not valid JSON ({exc.msg} at column {exc.colno})") from None
        if not isinstance(entry, dict):
            raise ManifestError(f"{where}: a JSON line must be one object")
    else:
        entry = {"input": line}
    unknown = sorted(set(entry) - {"input", *TAKE_OPTIONS})
    if unknown:
        raise ManifestError(f"{where}: unknown option(s) {', '.join(map(repr, unknown))}; a take accepts "
                            f"'input', {', '.join(map(repr, TAKE_OPTIONS))}")
    source = entry.get("input")
    if not isinstance(source, str) or not source.strip():
        raise ManifestError(f"{where}: 'input' must name a .blend or .bvh file")
    suffix = os.path.splitext(source)[1].lower()
    if suffix not in _INPUT_SUFFIXES:
        raise ManifestError(f"{where}: {source!r} is not a .blend or .bvh file")
    options = {}
    for name, kind in TAKE_OPTIONS.items():
        if name not in entry or entry[name] is None:
            continue
        value = entry[name]
        if kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ManifestError(f"{where}: {name!r} must be a finite number of "
                                    f"{'seconds' if name == 'audio_offset' else 'metres per BVH unit'}, "
                                    f"got {value!r}")
            value = float(value)
            if name == "bvh_scale" and value <= 0:
                raise ManifestError(f"{where}: 'bvh_scale' must be > 0, got {value!r}")
        elif not isinstance(value, str) or not value:
            raise ManifestError(f"{where}: {name!r} must be a non-empty string, got {value!r}")
        if name in _PATH_OPTIONS:
            value = os.path.normpath(os.path.join(folder, value))
        options["audio_offset_s" if name == "audio_offset" else name] = value
    bvh_only = [n for n in ("audio", "audio_offset_s", "bvh_scale") if n in options]
    if suffix == ".bvh" and "audio" not in options:
        raise ManifestError(f"{where}: a .bvh take needs its music: "
                            f'{{"input": "{source}", "audio": "MUSIC.flac"}}')
    if suffix == ".blend" and bvh_only:
        raise ManifestError(f"{where}: {', '.join(bvh_only)} only go with a .bvh input (a .blend has its music)")
    return Take(key=take_key(source, folder), input=os.path.normpath(os.path.join(folder, source)),
                line=number, **options)


def _result_stem(key: str) -> str:
    return posixpath.splitext(key.lstrip("/").replace(":", ""))[0]


# --------------------------------------------------------------------------------------------
# Shards


def parse_shard(text: str) -> tuple[int, int]:
    """``"K/N"`` -> ``(K, N)`` with 1 <= K <= N.

    Raises
    ------
    ManifestError
        When the text is not two positive integers ``K/N`` with K <= N.
    """
    match = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", str(text))
    if not match:
        raise ManifestError(f"--shard must be K/N (shard K of N, e.g. 3/8), got {text!r}")
    k, n = int(match[1]), int(match[2])
    if n < 1 or not 1 <= k <= n:
        raise ManifestError(f"--shard {text}: K must be 1..N (shards are numbered from 1), got K={k}, N={n}")
    if n > MAX_SHARDS:
        raise ManifestError(f"--shard {text}: N must be at most {MAX_SHARDS} (one shard per machine), got {n}")
    return k, n


def shard_order(takes: Sequence[Take]) -> list[Take]:
    """The takes in their stable dealing order: by SHA-256 of the key (then the key)."""
    return sorted(takes, key=lambda t: (hashlib.sha256(t.key.encode("utf-8")).hexdigest(), t.key))


def shard_takes(takes: Sequence[Take], k: int, n: int) -> list[Take]:
    """The takes of shard ``k`` of ``n`` (1-based), in manifest order.

    Dealt round-robin in :func:`shard_order`: every take in exactly one shard, and the
    shards' sizes differ by at most one.
    """
    if n < 1 or not 1 <= k <= n:
        raise ManifestError(f"shard {k}/{n}: K must be 1..N")
    chosen = {t.key for t in shard_order(takes)[k - 1::n]}
    return [t for t in takes if t.key in chosen]


def shard_summary_name(k: int, n: int) -> str:
    """The summary file of shard ``k`` of ``n``: ``dance_keypose_summary.shard-K-of-N.json``."""
    return f"dance_keypose_summary.shard-{k}-of-{n}.json"


def parse_shard_summary_name(name: str) -> tuple[int, int] | None:
    """``(K, N)`` of a shard summary's file name, None for any other name."""
    match = _SHARD_NAME.match(name)
    if not match:
        return None
    k, n = int(match[1]), int(match[2])
    return (k, n) if 1 <= k <= n <= MAX_SHARDS else None


# --------------------------------------------------------------------------------------------
# Outputs


def outputs_for(take: Take, out_dir: str | os.PathLike) -> dict[str, str]:
    """Where a take's results go: ``{"output", "report", "figure"}`` under ``out_dir``.

    The take's key with its extension replaced by ``_keyposes.blend`` / ``.json`` / ``.png``
    (an absolute key loses its root, and a Windows drive its colon), so the folders mirror the
    inputs' and two takes with the same file name never collide.
    """
    base = Path(os.path.abspath(out_dir)).joinpath(*PurePosixPath(_result_stem(take.key)).parts)
    stem = f"{base}{RESULT_SUFFIX}"
    return {"output": stem + ".blend", "report": stem + ".json", "figure": stem + ".png"}
