"""``summary merge OUT_DIR``: the shards' summaries merged into one listing every take.

Each shard of a manifest run (``detect --manifest M --shard K/N --out-dir OUT``) writes
``OUT/dance_keypose_summary.shard-K-of-N.json`` (:func:`shard_summary`, names in
:mod:`.manifest`). ``python -m dance_keypose summary merge OUT`` reads them all and writes
``OUT/dance_keypose_summary.json``: every take of the manifest, in the manifest's order, as
``ok``, ``empty``, ``failed`` or ``missing`` (no shard listed it, or its shard stopped before
it), with the totals and the slowest takes. A take listed by several summaries (a shard run
twice, or into another chunk size) keeps the row of the most recently written summary that
finished it (an ``interrupted`` or ``not_started`` row never replaces an ``ok``, ``empty`` or
``failed`` one), so shards may run in any order, and again, and merge to the same result as
one unsharded run. Rows are those of a batch summary (:data:`.summary.OUTCOME_KEYS`) with the
take's ``shard`` and ``summary`` file.
Exit status: 0 when every take is ok or empty, 1 otherwise (the farm job then shows failed);
with ``--allow-failed``, failed takes (listed in the summary) do not make it 1, missing ones do.
"""

from __future__ import annotations

import datetime
import json
import os
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..core.errors import DanceKeyposeError
from .exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from .manifest import (
    SHARD_SUMMARY_PATTERN,
    SUMMARY_NAME,
    Manifest,
    ManifestError,
    Take,
    parse_shard_summary_name,
    read_manifest,
    shard_summary_name,
)
from .outputs import GENERATOR, check_outputs, read_json, write_json
from .summary import MERGED_STATUSES, OUTCOME_KEYS, summary_document
from .validators import UsageError

#: The statuses of a merged take, in the order the totals list them (:data:`.summary.MERGED_STATUSES`).
STATUSES = MERGED_STATUSES


def shard_summary(rows: Sequence[Mapping], *, manifest: Manifest, shard: tuple[int, int],
                  options: Mapping | None = None, interrupted_by: str | None = None,
                  written_at: str | None = None) -> dict:
    """The summary document one shard writes (to ``OUT/`` + :func:`~.manifest.shard_summary_name`).

    A batch summary (:func:`.summary.summary_document`, ``kind: "shard"``) with the shard, the
    manifest and when it was written.

    Parameters
    ----------
    rows : sequence of outcome dicts
        The batch's rows (keys of :data:`.summary.OUTCOME_KEYS`; at least ``input`` and
        ``status``); a row without ``key`` gains the key of its take (matched by ``input``).
    manifest : Manifest
        The manifest the shard read.
    shard : (K, N)
    options : mapping, optional
        The settings every take ran with.
    interrupted_by : str, optional
        The signal that stopped the shard's batch.
    written_at : str, optional
        ISO 8601 UTC time; now by default.
    """
    by_input = {_path_key(t.input): t for t in manifest.takes}
    takes = []
    for row in rows:
        take = by_input.get(_path_key(row["input"])) if row.get("input") else None
        takes.append(_row({**row, "key": row.get("key") or (take.key if take else None)}))
    k, n = shard
    return summary_document(takes, kind="shard", options=options, interrupted_by=interrupted_by,
                            shard=f"{k}/{n}", manifest=manifest.path, manifest_sha256=manifest.sha256,
                            manifest_n_takes=len(manifest.takes), written_at=written_at or _now())


def write_shard_summary(rows: Sequence[Mapping], out_dir: str | os.PathLike, *, manifest: Manifest,
                        shard: tuple[int, int], options: Mapping | None = None,
                        interrupted_by: str | None = None) -> Path:
    """Write :func:`shard_summary` to ``out_dir`` under its shard's name, atomically; returns the path."""
    document = shard_summary(rows, manifest=manifest, shard=shard, options=options, interrupted_by=interrupted_by)
    return write_json(document, Path(out_dir) / shard_summary_name(*shard))


def write_merged(out_dir: str | os.PathLike, *, manifest: str | os.PathLike | Manifest | None = None,
                 output: str | os.PathLike | None = None, n_slowest: int = 10) -> tuple[Path, dict]:
    """:func:`merge_summaries` written to ``output`` (default ``OUT_DIR/dance_keypose_summary.json``).

    ``manifest``: a path, or the :class:`~.manifest.Manifest` already read (a manifest is read once
    per run: ``<(...)`` cannot be read twice, and a manifest edited meanwhile is not merged against).
    """
    merged = merge_summaries(out_dir, manifest=manifest, n_slowest=n_slowest)
    path = Path(output) if output else Path(out_dir) / SUMMARY_NAME
    return write_json(merged, path), merged


def merge_summaries(out_dir: str | os.PathLike, *, manifest: str | os.PathLike | Manifest | None = None,
                    n_slowest: int = 10) -> dict:
    """The merged summary of the shard summaries in ``out_dir`` (module docstring).

    Parameters
    ----------
    out_dir : path
        Folder holding ``dance_keypose_summary.shard-K-of-N.json`` files.
    manifest : path or Manifest, optional
        The manifest (or its takes as read); by default the one the shard summaries name (they must agree).
    n_slowest : int
        How many of the slowest takes to list.

    Raises
    ------
    DanceKeyposeError
        When ``out_dir`` has no shard summary, one cannot be read, or the manifest is unknown.
    """
    summaries = _shard_summaries(Path(out_dir))
    m = manifest if isinstance(manifest, Manifest) else read_manifest(
        manifest if manifest is not None else _recorded_manifest(summaries))

    warnings = []
    stale = sorted({name for _, name, d in summaries if d.get("manifest_sha256") not in (None, m.sha256)})
    if stale:
        warnings.append(f"the manifest changed after {len(stale)} shard(s) ran ({', '.join(stale)}): "
                        "their takes are matched by key")
    rows, extra = _latest_rows(summaries, m)
    if extra:
        warnings.append(f"{len(extra)} take(s) in the shard summaries are not in the manifest (ignored)")

    takes = [_merged_row(rows.get(t.key), t) for t in m.takes]
    settings = {json.dumps(d.get("options"), sort_keys=True) for _, _, d in summaries}
    if len(settings) > 1:
        warnings.append(f"the shards ran with {len(settings)} different sets of options")
    timed = sorted((r for r in takes if isinstance(r.get("seconds"), (int, float))),
                   key=lambda r: (-r["seconds"], r["key"]))
    shard_ns = {parse_shard_summary_name(name)[1] for _, name, _ in summaries}
    present = {parse_shard_summary_name(name) for _, name, _ in summaries}
    n_missing = sum(1 for r in takes if r["status"] == "missing")
    return summary_document(
        takes, kind="merged", complete=n_missing == 0, statuses=STATUSES, manifest=m.path,
        options=json.loads(settings.pop()) if len(settings) == 1 else None,
        manifest_sha256=m.sha256, seconds_total=round(sum(r["seconds"] for r in timed), 3),
        slowest=[{k: r.get(k) for k in ("key", "input", "status", "seconds")} for r in timed[:n_slowest]],
        shards=[{"file": name, "shard": d.get("shard"), "n_takes": len(d["takes"]), "written_at": at}
                for at, name, d in sorted(summaries, key=lambda s: s[1])],
        shards_absent=[f"{k}/{n}" for n in sorted(shard_ns) for k in range(1, n + 1) if (k, n) not in present],
        extra=sorted(extra), warnings=warnings)


def _shard_summaries(out_dir: Path) -> list[tuple[str, str, dict]]:
    """``(written_at, file name, document)`` of every shard summary in ``out_dir``, oldest first."""
    if not out_dir.is_dir():
        raise DanceKeyposeError(f"{out_dir} is not a folder (give the --out-dir of the detect run)")
    summaries = []
    for path in sorted(out_dir.iterdir()):
        if parse_shard_summary_name(path.name) is None:
            continue
        try:
            document = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise DanceKeyposeError(f"cannot read shard summary {path}: {exc}") from None
        _check_shard_summary(path, document)
        summaries.append((str(document.get("written_at") or ""), path.name, document))
    if not summaries:
        raise DanceKeyposeError(f"no shard summaries ({SHARD_SUMMARY_PATTERN}) "
                                f"in {out_dir}: run detect --manifest ... --shard K/N --out-dir {out_dir} first")
    summaries.sort(key=lambda s: (s[0], s[1]))  # oldest first: a newer row replaces an older one
    return summaries


def _latest_rows(summaries, m: Manifest) -> tuple[dict[str, dict], set[str]]:
    """Each manifest take's latest row (by key, or by input path for rows without one), and the takes
    the summaries hold that the manifest does not."""
    by_key = {t.key: t for t in m.takes}
    by_input = {_path_key(t.input): t.key for t in m.takes}
    rows: dict[str, dict] = {}
    extra: set[str] = set()
    for _, name, document in summaries:
        for row in document["takes"]:
            key = row.get("key") or by_input.get(_path_key(row.get("input") or ""))
            if key not in by_key:
                extra.add(str(key or row.get("input")))
                continue
            if _status(row) not in STATUSES and key in rows and _status(rows[key]) in STATUSES:
                continue  # a later run stopped before (or while) redoing a finished take: the take is done
            earlier = rows.get(key)
            row = {**row, "key": key, "shard": document.get("shard"), "summary": name}
            if row.get("reused") and row.get("seconds") is None and earlier and earlier.get("seconds") is not None:
                row["seconds"] = earlier["seconds"]  # kept from that run: its time stays the take's time
            rows[key] = row
    return rows, extra


#: The summary schema this version writes and merges.
SCHEMA = 1


def _check_shard_summary(path: Path, document) -> None:
    """A shard summary of ours, of this schema, whose rows are take objects.

    Raises
    ------
    DanceKeyposeError
        One line naming the file and what is wrong with it.
    """
    if not isinstance(document, dict) or not isinstance(document.get("takes"), list):
        raise DanceKeyposeError(f"{path} is not a dance_keypose shard summary (no 'takes' list)")
    if document.get("generator") != GENERATOR or document.get("kind") not in (None, "shard"):
        raise DanceKeyposeError(f"{path} was not written by a dance_keypose shard (generator "
                                f"{document.get('generator')!r}, kind {document.get('kind')!r}): move it away")
    if document.get("schema") != SCHEMA:
        raise DanceKeyposeError(f"{path} has summary schema {document.get('schema')!r}; this version merges schema "
                                f"{SCHEMA}: run its shard again with this version")
    for n, row in enumerate(document["takes"], 1):
        bad = _bad_row(row)
        if bad:
            raise DanceKeyposeError(f"{path}: take {n} {bad}: the file is damaged or not ours")


def _bad_row(row) -> str | None:
    if not isinstance(row, dict):
        return f"is a {type(row).__name__}, not an object"
    for key in ("key", "input", "status", "error", "shard"):
        if row.get(key) is not None and not isinstance(row[key], str):
            return f"has a {key!r} that is not text ({row[key]!r})"
    seconds = row.get("seconds")
    if seconds is not None and (isinstance(seconds, bool) or not isinstance(seconds, (int, float))):
        return f"has 'seconds' {seconds!r}, not a number"
    return None


def _row(row: Mapping) -> dict:
    """A row in the one format (:data:`.summary.OUTCOME_KEYS`), whatever an older writer left out."""
    out = dict.fromkeys(OUTCOME_KEYS)
    out.update(warnings=[], reused=False)
    out.update({k: v for k, v in row.items() if k in OUTCOME_KEYS})
    return out


def _merged_row(row: Mapping | None, take: Take) -> dict:
    """The take's row (keys of OUTCOME_KEYS, plus the ``shard`` and ``summary`` it came from)."""
    if row is None:
        return {**_row({"input": take.input, "key": take.key, "status": "missing", "ok": False,
                        "error": "no shard summary lists this take (its shard has not run)"}),
                "shard": None, "summary": None}
    where = {"shard": row.get("shard"), "summary": row.get("summary")}
    status = _status(row)
    if status not in STATUSES:  # interrupted / not_started: the shard stopped during or before it
        return {**_row({**row, "status": "missing", "ok": False,
                        "error": row.get("error") or f"take {status.replace('_', ' ')}"}), **where}
    return {**_row({**row, "status": status}), **where}


def _status(row: Mapping) -> str:
    return str(row.get("status") or ("ok" if row.get("ok") else "failed"))


def _recorded_manifest(summaries) -> str:
    named = {d.get("manifest") for _, _, d in summaries} - {None}
    if len(named) != 1:
        raise ManifestError("the shard summaries name " + (f"{len(named)} different manifests" if named else
                            "no manifest") + ": give --manifest FILE")
    path = named.pop()
    if not os.path.exists(path):
        raise ManifestError(f"the shards' manifest {path} is not here (another machine's path?): "
                            "give --manifest FILE")
    return path


def _path_key(path: str) -> str:
    return os.path.normcase(os.path.normpath(os.path.abspath(path))) if path else ""


def _now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="microseconds")


# --------------------------------------------------------------------------------------------
# Command line


def add_parser(subparsers):
    """Add ``summary merge OUT_DIR [--manifest FILE] [--output FILE] [--slowest N]``."""
    p = subparsers.add_parser("summary", help="merge the per-shard summaries of a manifest run (no Blender)",
                              description="Work with the summaries that detect --manifest writes.")
    actions = p.add_subparsers(dest="summary_command", required=True, metavar="ACTION")
    m = actions.add_parser(
        "merge", help="merge OUT_DIR's shard summaries into one",
        description=f"Merge OUT_DIR/{SHARD_SUMMARY_PATTERN} into "
                    f"OUT_DIR/{SUMMARY_NAME}: every take of the manifest as ok / empty / failed / missing, the "
                    "totals and the slowest takes. Exit status 0 when every take is ok or empty, else 1 "
                    "(see --allow-failed).")
    m.add_argument("out_dir", metavar="OUT_DIR", help="the --out-dir of the detect --manifest --shard runs")
    m.add_argument("--manifest", metavar="FILE", help="the manifest (default: the one the summaries name)")
    m.add_argument("--output", metavar="FILE", help=f"merged summary (default: OUT_DIR/{SUMMARY_NAME})")
    m.add_argument("--slowest", type=int, default=10, metavar="N", help="list the N slowest takes (default: 10)")
    m.add_argument("--allow-failed", action="store_true",
                   help="exit 0 even when takes failed (they are listed); missing takes still exit 1")
    m.set_defaults(run=run)
    return p


def _not_a_shard_or_report(target: str) -> None:
    """The merged summary replaces only a merged summary: never a shard's summary or a take's report.

    Raises
    ------
    UsageError
    """
    if parse_shard_summary_name(os.path.basename(target)) is not None:
        raise UsageError(f"--output {target} is a shard's summary (an input of the merge): give another file")
    existing = read_json(target) if os.path.isfile(target) else None
    if isinstance(existing, dict) and existing.get("kind") != "merged":
        what = "a take's report" if "key_poses" in existing else f"a {existing.get('kind') or 'batch'} summary"
        raise UsageError(f"--output {target} is {what}, not a merged summary: give another file")


def run(args) -> int:
    """The ``summary merge`` sub-command."""
    target = os.path.abspath(args.output or os.path.join(args.out_dir, SUMMARY_NAME))
    try:
        check_outputs([("manifest", args.manifest)], [("the merged summary", target, "json")],
                      advice="give --output FILE")
        _not_a_shard_or_report(target)
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    manifest = read_manifest(args.manifest) if args.manifest else None
    path, merged = write_merged(args.out_dir, manifest=manifest, output=target, n_slowest=max(0, args.slowest))
    for warning in merged["warnings"]:
        print(f"warning: {warning}", file=sys.stderr)
    if merged["shards_absent"]:
        print(f"warning: no summary from shard(s) {', '.join(merged['shards_absent'])}", file=sys.stderr)
    totals = ", ".join(f"{merged[f'n_{s}']} {s}" for s in STATUSES)
    print(f"{merged['n_takes']} takes: {totals}; summary: {path}")
    for row in merged["slowest"][:3]:
        print(f"  slow: {row['key']} {row['seconds']:.1f} s ({row['status']})")
    bad = merged["n_missing"] + (0 if args.allow_failed else merged["n_failed"])
    return EXIT_FAILED if bad else EXIT_OK
