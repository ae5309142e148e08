"""The licences of the wheels bundled in the extension: their texts and a README listing them.

Used by ``tools/build_extension.py``; dev-only (never shipped).
"""

from __future__ import annotations

import hashlib
import re
import zipfile
from collections.abc import Iterable
from pathlib import Path

_LICENCE_NAME = re.compile(r"^(licen[cs]e|copying|notice|authors)([._-].*)?$", re.IGNORECASE)


def dist_name(filename: str) -> str:
    """Normalised distribution name of a wheel file name or a requirement name."""
    return re.sub(r"[-_.]+", "_", filename.split("-")[0]).lower()


def write_licences(wheels: Iterable[Path], dest: Path) -> list[Path]:
    """Extract every bundled library's licence texts into ``dest`` (one folder per library).

    Takes the ``*.dist-info`` licence files and any LICENSE/COPYING file inside the wheel (e.g.
    libsndfile's COPYING in soundfile's wheels). Files that differ between platforms (scipy's list
    of bundled BLAS/compiler runtimes) are kept per platform tag.
    """
    dest.mkdir(parents=True, exist_ok=True)
    written: dict[Path, str] = {}
    index: dict[str, dict] = {}
    for wheel in sorted(set(wheels), key=lambda p: p.name):
        dist = dist_name(wheel.name)
        version = wheel.name.split("-")[1]
        tag = wheel.stem.split("-")[-1]
        with zipfile.ZipFile(wheel) as zf:
            meta = next((n for n in zf.namelist() if n.endswith(".dist-info/METADATA")), None)
            licence = _licence_from_metadata(zf.read(meta).decode("utf-8", "replace")) if meta else "unknown"
            entry = index.setdefault(dist, {"version": version, "licence": licence, "wheels": []})
            entry["wheels"].append(wheel.name)
            for name in zf.namelist():
                parts = name.split("/")
                in_licence_dir = any(p.lower() in ("licenses", "licences", "licensing") for p in parts[:-1])
                if name.endswith("/") or not (_LICENCE_NAME.match(parts[-1]) or in_licence_dir):
                    continue
                data = zf.read(name)
                rel = "/".join(p for p in parts if not p.endswith(".dist-info")) or parts[-1]
                digest = hashlib.sha256(data).hexdigest()
                target = dest / dist / rel
                if target in written and written[target] != digest:
                    target = dest / dist / tag / rel
                if target in written:
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(data)
                written[target] = digest
    lines = ["Libraries bundled in this extension as wheels, with their licences.",
             "Their licence texts are in the folders beside this file.", ""]
    for dist, entry in sorted(index.items()):
        lines.append(f"{dist} {entry['version']}: {entry['licence']}")
        lines += [f"    {w}" for w in sorted(entry["wheels"])]
    (dest / "README.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return sorted(written)


def _licence_from_metadata(metadata: str) -> str:
    """The licence named in a wheel's METADATA: the SPDX expression, a short License field, or a classifier."""
    expression = re.search(r"(?m)^License-Expression: (.+)$", metadata)
    if expression:
        return expression.group(1).strip()
    field = re.search(r"(?m)^License: (.+)$", metadata)
    if field and len(field.group(1)) < 60 and not field.group(1).lower().startswith("copyright"):
        return field.group(1).strip()
    classifiers = re.findall(r"(?m)^Classifier: License :: (.+)$", metadata)
    return classifiers[0].strip() if classifiers else "see the licence files"
