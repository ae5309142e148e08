"""``summary merge OUT_DIR``: the shards' summaries merged into one listing every take.

Each shard of a manifest run (``detect --manifest M --shard K/N --out-dir OUT``) writes
``OUT/dance_keypose_summary.shard-K-of-N.json`` (:func:`shard_summary`, names in
:mod:`.manifest`). ``python -m dance_keypose summary merge OUT`` reads them all and writes
``OUT/dance_keypose_summary.json``: every take of the manifest, in the manifest's order, as
``ok``, ``empty``, ``failed`` or ``missing`` (no shard listed it, or its shard stopped before
it), with the totals and the slowest takes. A take listed by several summaries (a shard run
twice into another chunk size) keeps the row of the most recently written summary, so shards
may run in any order, and again, and merge to the same result as one unsharded run.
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
from . import EXIT_FAILED, EXIT_OK
from .manifest import (SHARD_SUMMARY_PATTERN, SUMMARY_NAME, Manifest, ManifestError, Take,
                       parse_shard_summary_name, read_manifest, shard_summary_name)

#: The statuses of a merged take, in the order the totals list them.
STATUSES = ("ok", "empty", "failed", "missing")
SCHEMA = 1


def shard_summary(rows: Sequence[Mapping], *, manifest: Manifest, shard: tuple[int, int],
                  options: Mapping | None = None, written_at: str | None = None) -> dict:
    """The summary document one shard writes (to ``OUT/`` + :func:`~.manifest.shard_summary_name`).

    Parameters
    ----------
    rows : sequence of outcome dicts
        The batch's rows (keys of ``batch.OUTCOME_KEYS``: at least ``input`` and ``status``).
    manifest : Manifest
        The manifest the shard read; each row gains the ``key`` of its take.
    shard : (K, N)
    options : mapping, optional
        The settings every take ran with.
    written_at : str, optional
        ISO 8601 UTC time; now by default.
    """
    by_input = {_path_key(t.input): t for t in manifest.takes}
    takes = []
    for row in rows:
        take = by_input.get(_path_key(row["input"])) if row.get("input") else None
        takes.append({**row, "key": row.get("key") or (take.key if take else None)})
    n_ok = sum(1 for r in takes if _status(r) in ("ok", "empty"))
    k, n = shard
    return {"schema": SCHEMA, "kind": "shard", "shard": f"{k}/{n}", "manifest": manifest.path,
            "manifest_sha256": manifest.sha256, "manifest_n_takes": len(manifest.takes),
            "written_at": written_at or _now(), "n_takes": len(takes), "n_ok": n_ok,
            "n_failed": len(takes) - n_ok, "options": options, "takes": takes}


def write_shard_summary(rows: Sequence[Mapping], out_dir: str | os.PathLike, *, manifest: Manifest,
                        shard: tuple[int, int], options: Mapping | None = None) -> Path:
    """Write :func:`shard_summary` to ``out_dir`` under its shard's name; returns the path."""
    return _write(shard_summary(rows, manifest=manifest, shard=shard, options=options),
                  Path(out_dir) / shard_summary_name(*shard))


def merge_summaries(out_dir: str | os.PathLike, *, manifest: str | os.PathLike | None = None,
                    n_slowest: int = 10) -> dict:
    """The merged summary of the shard summaries in ``out_dir`` (module docstring).

    Parameters
    ----------
    out_dir : path
        Folder holding ``dance_keypose_summary.shard-K-of-N.json`` files.
    manifest : path, optional
        The manifest; by default the one the shard summaries name (they must agree).
    n_slowest : int
        How many of the slowest takes to list.

    Raises
    ------
    DanceKeyposeError
        When ``out_dir`` has no shard summary, one cannot be read, or the manifest is unknown.
    """
    out_dir = Path(out_dir)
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
        if not isinstance(document, dict) or not isinstance(document.get("takes"), list):
            raise DanceKeyposeError(f"{path} is not a dance_keypose shard summary (no 'takes' list)")
        summaries.append((str(document.get("written_at") or ""), path.name, document))
    if not summaries:
        raise DanceKeyposeError(f"no shard summaries ({SHARD_SUMMARY_PATTERN}) "
                                f"in {out_dir}: run detect --manifest ... --shard K/N --out-dir {out_dir} first")
    summaries.sort(key=lambda s: (s[0], s[1]))  # oldest first: a newer row replaces an older one
    m = read_manifest(manifest if manifest is not None else _recorded_manifest(summaries))

    warnings = []
    stale = sorted({name for _, name, d in summaries if d.get("manifest_sha256") not in (None, m.sha256)})
    if stale:
        warnings.append(f"the manifest changed after {len(stale)} shard(s) ran ({', '.join(stale)}): "
                        "their takes are matched by key")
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
            rows[key] = {**row, "key": key, "shard": document.get("shard"), "summary": name}
    if extra:
        warnings.append(f"{len(extra)} take(s) in the shard summaries are not in the manifest (ignored)")

    takes = [_merged_row(rows.get(t.key), t) for t in m.takes]
    counts = {s: sum(1 for r in takes if r["status"] == s) for s in STATUSES}
    timed = sorted((r for r in takes if isinstance(r.get("seconds"), (int, float))),
                   key=lambda r: (-r["seconds"], r["key"]))
    shard_ns = {parse_shard_summary_name(name)[1] for _, name, _ in summaries}
    present = {parse_shard_summary_name(name) for _, name, _ in summaries}
    return {
        "schema": SCHEMA, "kind": "merged", "manifest": m.path, "manifest_sha256": m.sha256,
        "n_takes": len(takes), **{f"n_{s}": counts[s] for s in STATUSES},
        "seconds_total": round(sum(r["seconds"] for r in timed), 3),
        "slowest": [{k: r.get(k) for k in ("key", "input", "status", "seconds")} for r in timed[:n_slowest]],
        "shards": [{"file": name, "shard": d.get("shard"), "n_takes": len(d["takes"]), "written_at": at}
                   for at, name, d in sorted(summaries, key=lambda s: s[1])],
        "shards_absent": [f"{k}/{n}" for n in sorted(shard_ns) for k in range(1, n + 1) if (k, n) not in present],
        "extra": sorted(extra), "warnings": warnings, "takes": takes,
    }


def _merged_row(row: Mapping | None, take: Take) -> dict:
    if row is None:
        return {"input": take.input, "key": take.key, "status": "missing", "ok": False,
                "error": "no shard summary lists this take (its shard has not run)", "seconds": None,
                "shard": None, "summary": None}
    status = _status(row)
    if status not in STATUSES:  # "not-started": the shard stopped before this take
        return {**row, "status": "missing", "ok": False, "error": row.get("error") or f"take {status}"}
    return {**row, "status": status}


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
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="microseconds")


def _write(document: Mapping, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(document, indent=2, allow_nan=False, default=str) + "\n", encoding="utf-8")
    os.replace(tmp, path)  # a reader (the merge) never sees half a file
    return path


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
                    "totals and the slowest takes. Exit status 0 when every take is ok or empty, else 1 (see --allow-failed).")
    m.add_argument("out_dir", metavar="OUT_DIR", help="the --out-dir of the detect --manifest --shard runs")
    m.add_argument("--manifest", metavar="FILE", help="the manifest (default: the one the summaries name)")
    m.add_argument("--output", metavar="FILE", help=f"merged summary (default: OUT_DIR/{SUMMARY_NAME})")
    m.add_argument("--slowest", type=int, default=10, metavar="N", help="list the N slowest takes (default: 10)")
    m.add_argument("--allow-failed", action="store_true",
                   help="exit 0 even when takes failed (they are listed); missing takes still exit 1")
    m.set_defaults(run=run)
    return p


def run(args) -> int:
    """The ``summary merge`` sub-command."""
    merged = merge_summaries(args.out_dir, manifest=args.manifest, n_slowest=max(0, args.slowest))
    path = _write(merged, Path(args.output) if args.output else Path(args.out_dir) / SUMMARY_NAME)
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
