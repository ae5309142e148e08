"""Asset catalogs, defined beside the .blend when it is saved: one per take (``Dance Key Poses/<take>``), and
with a move vocabulary one per entry (``Dance Key Poses/<vocabulary> moves/<entry>``).

An asset has exactly one catalog. A run with a move vocabulary (``RunOptions.vocabulary``) puts each
labelled key pose in its entry's catalog, named after the vocabulary file's stem and the entry, so every
take sharing the vocabulary fills the same catalogs (the UUID is derived from the path); the take stays
findable through the asset's tags and description. A key pose with no label stays in its take's catalog.
"""

from __future__ import annotations

import os
import re
import uuid
from pathlib import Path, PurePath

import bpy

from .owned import OWNED_KEY

NO_CATALOG = "00000000-0000-0000-0000-000000000000"
CATALOG_FILE = "blender_assets.cats.txt"
CATALOG_ROOT = "Dance Key Poses"
#: ID property of a pose asset: the take whose catalog it belongs in.
TAKE_KEY = "dance_keypose_take"
#: ID properties of a pose asset written with a move vocabulary: its name (the file's stem) and the
#: entry whose catalog the asset belongs in (absent without a vocabulary, or for a key pose with no label).
VOCABULARY_KEY = "dance_keypose_vocabulary"
ENTRY_KEY = "dance_keypose_entry"
#: After the vocabulary's name in its catalogs' folder (``Dance Key Poses/salsa moves/A``): a take named like the
#: vocabulary file keeps its own catalog beside the figures', not above them.
VOCABULARY_SUFFIX = " moves"
_CATALOG_NAMESPACE = uuid.UUID("6d1b7f5e-2b0a-4c57-9a4e-0d4e1b3c9a11")
#: Why the catalogs of the last saves were not written (a file that cannot be written, a symlink):
#: read and cleared by :func:`take_problems`, so a failure is one warning, never a traceback.
_PROBLEMS: list[str] = []
_CATALOG_HEADER = (
    "# This is an Asset Catalog Definition file for Blender.\n"
    "#\n"
    "# Empty lines and lines starting with `#` will be ignored.\n"
    "# The first non-ignored line should be the version indicator.\n"
    '# Other lines are of the format "UUID:catalog/path/for/assets:simple catalog name"\n'
    "\n"
    "VERSION 1\n"
    "\n"
)


def _clean(text: str, fallback: str = "take") -> str:
    """One catalog path component: no slash, backslash, colon or line break; stripped (as Blender does)."""
    return re.sub(r"[:/\\\n\r]+", "-", text).strip() or fallback


def vocabulary_name(path: str) -> str:
    """The name a move vocabulary file gives its catalogs: its stem (``moves/salsa.json`` -> ``salsa``)."""
    return PurePath(str(path)).stem or str(path)


def _beside(blend_path: str) -> Path:
    """The catalog file in the folder of ``blend_path`` as given (a symlinked .blend: the link's folder,
    never the folder the link points to, which may be a user's asset library)."""
    return Path(os.path.abspath(blend_path)).parent / CATALOG_FILE


def take_problems() -> list[str]:
    """Why catalogs were not written since the last call (one line each), and forget them."""
    found = list(_PROBLEMS)
    _PROBLEMS.clear()
    return found


def catalog_path(take_name: str, *, vocabulary: str | None = None, entry: str | None = None) -> str:
    """``Dance Key Poses/<take>``; with a vocabulary's name and an entry
    ``Dance Key Poses/<vocabulary> moves/<entry>``."""
    if vocabulary and entry:
        return f"{CATALOG_ROOT}/{_clean(vocabulary, 'vocabulary')}{VOCABULARY_SUFFIX}/{_clean(entry, 'move')}"
    return f"{CATALOG_ROOT}/{_clean(take_name)}"


def asset_catalog_path(action) -> str | None:
    """The catalog path of one of our pose assets, from its ID properties (None without a take)."""
    take = action.get(TAKE_KEY)
    if not take:
        return None
    vocabulary, entry = action.get(VOCABULARY_KEY), action.get(ENTRY_KEY)
    return catalog_path(str(take), vocabulary=str(vocabulary) if vocabulary else None,
                        entry=str(entry) if entry else None)


def _ancestors(path: str) -> list[str]:
    """``"a/b/c"`` -> ``["a", "a/b", "a/b/c"]``: a catalog and every parent, defined together."""
    parts = path.split("/")
    return ["/".join(parts[: i + 1]) for i in range(len(parts))]


def _read_catalogs(cats: Path) -> tuple[str, dict[str, str]]:
    """(text, catalog path -> UUID) of a catalog definition file (the header when it is absent)."""
    text = cats.read_text(encoding="utf-8") if cats.exists() else _CATALOG_HEADER
    by_path = {}
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#") or line.startswith("VERSION"):
            continue
        parts = line.split(":", 2)
        if len(parts) >= 2:
            by_path[parts[1]] = parts[0]
    return text, by_path


def catalog_for(take_name: str, *, blend_path: str = "", vocabulary: str | None = None,
                entry: str | None = None) -> str:
    """The catalog UUID of a take (with ``vocabulary`` and ``entry``: of that entry), without writing anything.

    The UUID an existing ``blender_assets.cats.txt`` beside ``blend_path`` gives the catalog path
    (:func:`catalog_path`), else one derived from the path (so every run, take and file agree).
    """
    path = catalog_path(take_name, vocabulary=vocabulary, entry=entry)
    if blend_path:
        try:
            _, by_path = _read_catalogs(_beside(blend_path))
        except (OSError, UnicodeDecodeError):
            by_path = {}
        if path in by_path:
            return by_path[path]
    return str(uuid.uuid5(_CATALOG_NAMESPACE, path))


def ensure_catalog(take_name: str, *, blend_path: str, vocabulary: str | None = None,
                   entry: str | None = None) -> str | None:
    """Define the catalog of a take (with ``vocabulary`` and ``entry``: of that entry) and its parents in
    ``blender_assets.cats.txt`` beside ``blend_path``; return its UUID.

    Returns None without a path. The file's existing bytes (the user's catalogs, their line
    endings) are kept as they are: missing lines are appended; a catalog already defined for the
    path is reused. A catalog file that is a symlink (to another library's catalogs) is never
    written through.

    Raises
    ------
    OSError
        The catalog file cannot be read or written (:func:`write_catalogs` keeps the reason).
    """
    if not blend_path:
        return None
    return _ensure_path(catalog_path(take_name, vocabulary=vocabulary, entry=entry), blend_path)


def _ensure_path(catalog: str, blend_path: str) -> str:
    """:func:`ensure_catalog` of one catalog path (and its parents)."""
    cats = _beside(blend_path)
    if cats.is_symlink():
        raise OSError(f"{cats} is a symlink (to {os.readlink(cats)}): catalogs are never written through it")
    _, by_path = _read_catalogs(cats)
    wanted = _ancestors(catalog)
    additions = []
    for path in wanted:
        if path not in by_path:
            by_path[path] = str(uuid.uuid5(_CATALOG_NAMESPACE, path))
            additions.append(f"{by_path[path]}:{path}:{path.replace('/', '-')}")
    if additions:
        raw = cats.read_bytes() if cats.exists() else b""
        newline = b"\r\n" if b"\r\n" in raw else b"\n"
        head = _CATALOG_HEADER.encode("utf-8") if not raw else (b"" if raw.endswith(b"\n") else newline)
        with open(cats, "ab") as fh:
            fh.write(head + b"".join(line.encode("utf-8") + newline for line in additions))
    return by_path[wanted[-1]]


def write_catalogs(blend_path: str) -> int:
    """Define the catalog of every one of our pose assets beside ``blend_path`` (its take's, or its
    vocabulary entry's: :func:`asset_catalog_path`) and assign it.

    Called when the file is saved (``save_pre``, with the path being written), so the catalog
    file lands beside the saved .blend and never beside a file that is only read. Assets follow
    the UUID that file defines. Returns how many assets were checked; nothing is written when the
    file holds none of ours.
    """
    if not blend_path:
        return 0
    n = 0
    for action in bpy.data.actions:
        data = action.asset_data
        path = asset_catalog_path(action)
        if data is None or not action.get(OWNED_KEY) or not path:
            continue
        try:
            catalog_id = _ensure_path(path, blend_path)
        except (OSError, UnicodeDecodeError) as exc:
            reason = f"{exc.strerror}: {exc.filename}" if getattr(exc, "strerror", None) else str(exc)
            folder = os.path.dirname(os.path.abspath(blend_path))
            _PROBLEMS.append(f"the asset catalogs were not written in {folder} ({reason}): the pose assets' "
                             f"catalog '{path}' is not defined there")
            return n
        if data.catalog_id != catalog_id:
            data.catalog_id = catalog_id
        n += 1
    return n


@bpy.app.handlers.persistent
def _write_catalogs_on_save(*args) -> None:
    path = args[0] if args and isinstance(args[0], str) else bpy.data.filepath
    write_catalogs(path)


def ensure_save_handler() -> None:
    """Write our catalogs whenever a file is saved (idempotent)."""
    if _write_catalogs_on_save not in bpy.app.handlers.save_pre:
        bpy.app.handlers.save_pre.append(_write_catalogs_on_save)


def remove_save_handler() -> None:
    while _write_catalogs_on_save in bpy.app.handlers.save_pre:
        bpy.app.handlers.save_pre.remove(_write_catalogs_on_save)
