"""Build the installable extension zips (``make extension``).

Steps:

1. stage ``blender_manifest.toml`` and the ``dance_keypose`` package (without tests and caches)
   into ``build/extension/<platform>/``, one folder per platform;
2. download the wheels of the bundled libraries (scipy, soundfile and what soundfile needs) for
   every platform and every Python that Blender 4.5 and newer use, with ``pip download
   --only-binary=:all: --no-deps`` into ``build/wheels/`` (a cache: present wheels are reused;
   numpy is never bundled, Blender ships it);
3. in the STAGED manifest only, add that platform's ``wheels`` and narrow ``platforms`` to it;
   write the licence texts of the bundled libraries into ``THIRD_PARTY_LICENSES/``;
4. validate the staged folder and run Blender's own builder
   (``<bpy>/<X.Y>/scripts/addons_core/bl_pkg/cli/blender_ext.py build --split-platforms``),
   which writes ``dist/dance_keypose-<version>-<platform>.zip``; rewrite it with sorted entries
   and one timestamp (``SOURCE_DATE_EPOCH``), so the same inputs give the same bytes; validate
   every zip.

Quick mode for tests: ``python tools/build_extension.py --platform linux-x64 --python 3.13``.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the sibling tool modules, also when loaded by path
from wheel_licences import dist_name, write_licences  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
MANIFEST = ROOT / "blender_manifest.toml"
PACKAGE = ROOT / "dance_keypose"

#: The bundled libraries, pinned. Resolved with ``--no-deps``, so every dependency is listed here
#: (soundfile needs cffi, which needs pycparser; soundfile imports typing_extensions). numpy is
#: deliberately absent: Blender bundles it (1.26 in 4.5/5.0, 2.x in 5.1+; scipy 1.17.1 accepts both).
BUNDLED = (
    "scipy==1.17.1",
    "soundfile==0.14.0",
    "cffi==2.1.1",
    "pycparser==3.12",
    "typing_extensions==4.16.0",
)

#: The Python of each Blender release line this extension supports (``blender_version_min`` 4.5.0).
BLENDER_PYTHONS = {"3.11": "Blender 4.5 LTS and 5.0", "3.13": "Blender 5.1 and newer"}


@dataclasses.dataclass(frozen=True)
class Platform:
    """One Blender platform and the wheel platform tags pip may pick for it (best first)."""

    name: str
    wheel_tags: tuple[str, ...]
    pythons: tuple[str, ...]


#: Blender's platform names -> wheel tags. pip expands a macOS tag to every older macOS version, so
#: ``macosx_12_0_arm64`` also accepts 11.0 wheels and ``macosx_11_0_x86_64`` accepts 10.x ones
#: (never the macOS 14 "Accelerate" builds of scipy). Blender dropped Intel macs after 5.0, so
#: macos-x64 gets only the Python 3.11 wheels.
PLATFORMS = {
    p.name: p
    for p in (
        Platform(
            "linux-x64",
            ("manylinux_2_28_x86_64", "manylinux_2_17_x86_64", "manylinux2014_x86_64"),
            ("3.11", "3.13"),
        ),
        Platform("windows-x64", ("win_amd64",), ("3.11", "3.13")),
        Platform("macos-arm64", ("macosx_12_0_arm64",), ("3.11", "3.13")),
        Platform("macos-x64", ("macosx_11_0_x86_64",), ("3.11",)),
    )
}

#: Files and folders never staged from the package.
STAGE_EXCLUDE = ("__pycache__", "*.pyc", "*.pyo", "tests", "test_*.py", "*.blend1", ".DS_Store")

#: Timestamp of every zip entry (zip times start in 1980), so the same sources and wheels give
#: the same bytes; ``SOURCE_DATE_EPOCH`` (seconds since 1970, UTC) overrides it.
DEFAULT_EPOCH = 1767225600  # 2026-01-01T00:00:00Z


class BuildError(Exception):
    """A build step failed; the message says which and why."""


# --------------------------------------------------------------------------------------------
# Blender's own extension tool


def find_blender_ext() -> tuple[Path, Path]:
    """Locate ``blender_ext.py`` and Blender's list of valid tags in the running Python's ``bpy``.

    Returns
    -------
    (blender_ext, tags) : tuple[Path, Path]
        The command-line tool (runs with plain Python) and ``tags.py`` (the tags Blender enforces).
    """
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise BuildError(f"the bpy module is not installed for {sys.executable}: run `make` to create .venv")
    for base in spec.submodule_search_locations:
        for tool in sorted(Path(base).glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py")):
            tags = tool.parents[3] / "modules" / "_bpy_internal" / "extensions" / "tags.py"
            return tool, tags
    raise BuildError(f"blender_ext.py not found inside {list(spec.submodule_search_locations)}")


def blender_ext(*args: str | os.PathLike) -> subprocess.CompletedProcess:
    """Run Blender's extension tool (``validate`` or ``build``) with Blender's valid tags enforced."""
    tool, tags = find_blender_ext()
    command, *rest = (str(a) for a in args)
    cmd = [sys.executable, str(tool), command, "--valid-tags", str(tags), *rest]
    return subprocess.run(cmd, capture_output=True, text=True, check=False)


def validate(path: os.PathLike) -> str:
    """Validate a staged folder or a built zip with Blender's validator; return its output.

    Raises
    ------
    BuildError
        When the validator rejects it (its message is included).
    """
    proc = blender_ext("validate", path)
    out = (proc.stdout + proc.stderr).strip()
    if proc.returncode != 0:
        raise BuildError(f"Blender's validator rejected {path}: {out}")
    return out


# --------------------------------------------------------------------------------------------
# Staging


def stage_package(stage_dir: Path, *, manifest_text: str | None = None) -> Path:
    """Copy the manifest and the add-on package into ``stage_dir`` (emptied first).

    Parameters
    ----------
    stage_dir : Path
        Destination; becomes the root of the zip (``__init__.py`` beside the manifest).
    manifest_text : str, optional
        The manifest to write; default the committed ``blender_manifest.toml`` unchanged.
    """
    if stage_dir.exists():
        shutil.rmtree(stage_dir)
    shutil.copytree(PACKAGE, stage_dir, ignore=shutil.ignore_patterns(*STAGE_EXCLUDE))
    text = MANIFEST.read_text(encoding="utf-8") if manifest_text is None else manifest_text
    (stage_dir / MANIFEST.name).write_text(text, encoding="utf-8")
    return stage_dir


def staged_manifest(wheels: Sequence[str], platforms: Sequence[str] | None = None) -> str:
    """The committed manifest plus ``wheels`` (and ``platforms`` when narrowed), as TOML text.

    Top-level keys must precede the first table, so the lines go before ``[permissions]``.
    """
    text = MANIFEST.read_text(encoding="utf-8")
    if re.search(r"(?m)^wheels\s*=", text):
        raise BuildError(f"{MANIFEST} must not list wheels (they are added to the staged copy only)")
    if platforms is not None:
        listed = ", ".join(json.dumps(p) for p in platforms)
        text, n = re.subn(r"(?m)^platforms\s*=.*$", f"platforms = [{listed}]", text)
        if n != 1:
            raise BuildError(f"{MANIFEST} has no one-line `platforms = [...]` to narrow")
    lines = "".join(f'  "./wheels/{name}",\n' for name in wheels)
    block = f"# Added by tools/build_extension.py (staged copy only).\nwheels = [\n{lines}]\n\n"
    table = re.search(r"(?m)^\[", text)
    text = text[: table.start()] + block + text[table.start():] if table else text + "\n" + block
    parsed = tomllib.loads(text)
    if parsed.get("wheels") != [f"./wheels/{w}" for w in wheels]:
        raise BuildError("internal error: the staged manifest does not parse back to the wheel list")
    return text


# --------------------------------------------------------------------------------------------
# Wheels


def download_wheels(
    platform: Platform, python: str, *, wheels_dir: Path, offline: bool = False
) -> list[Path]:
    """The bundled wheels for one platform and Python, downloaded once into ``wheels_dir``.

    Each (platform, python) pair has its own sub-folder with a ``wheels.json`` listing what pip
    produced for the pins in :data:`BUNDLED`; when that list matches and every file is present,
    pip is not called again.
    """
    folder = wheels_dir / f"{platform.name}-cp{python.replace('.', '')}"
    record = folder / "wheels.json"
    if record.exists():
        saved = json.loads(record.read_text())
        files = [folder / name for name in saved.get("wheels", [])]
        if saved.get("pins") == list(BUNDLED) and files and all(f.exists() for f in files):
            return files
    if offline:
        raise BuildError(f"no cached wheels for {platform.name} / Python {python} in {folder} (--offline)")
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.whl"):
        old.unlink()
    cmd = [
        sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check",
        "--only-binary=:all:", "--no-deps", "--implementation", "cp",
        "--python-version", python, "--dest", str(folder),
    ]
    for tag in platform.wheel_tags:
        cmd += ["--platform", tag]
    cmd += list(BUNDLED)
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    files = sorted(folder.glob("*.whl"))
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise BuildError(f"pip download failed for {platform.name} / Python {python}: {last}")
    names = {dist_name(f.name) for f in files}
    wanted = {dist_name(pin.split("==")[0]) for pin in BUNDLED}
    if names != wanted:
        raise BuildError(f"pip download for {platform.name} / Python {python} got {sorted(names)}, "
                         f"expected {sorted(wanted)}")
    if "numpy" in names:
        raise BuildError("numpy must never be bundled (Blender ships it)")
    record.write_text(json.dumps({"pins": list(BUNDLED), "wheels": [f.name for f in files]}, indent=1))
    return files


# --------------------------------------------------------------------------------------------
# Build


def build(
    platforms: Sequence[str],
    pythons: Sequence[str] | None,
    *,
    stage_dir: Path,
    wheels_dir: Path,
    dist_dir: Path,
    offline: bool = False,
    log=print,
) -> list[Path]:
    """Stage, download, build and validate; return the zips written (one per platform).

    Parameters
    ----------
    platforms : sequence of str
        Blender platform names (keys of :data:`PLATFORMS`).
    pythons : sequence of str, optional
        Python versions (``"3.11"``, ``"3.13"``); default every one each platform supports.
    """
    for name in platforms:
        if name not in PLATFORMS:
            raise BuildError(f"unknown platform {name!r}: choose from {', '.join(PLATFORMS)}")
    for py in pythons or ():
        if py not in BLENDER_PYTHONS:
            raise BuildError(f"unknown Python {py!r}: Blender 4.5+ uses {', '.join(BLENDER_PYTHONS)}")
    manifest = tomllib.loads(MANIFEST.read_text(encoding="utf-8"))
    extra = set(platforms) - set(manifest.get("platforms", ()))
    if extra:
        raise BuildError(f"{MANIFEST.name} does not declare platform(s) {sorted(extra)}")

    dist_dir.mkdir(parents=True, exist_ok=True)
    built = []
    for name in platforms:
        plat = PLATFORMS[name]
        chosen = [py for py in (pythons or plat.pythons) if py in plat.pythons]
        if not chosen:
            raise BuildError(f"{name} has no Blender 4.5+ release with Python {', '.join(pythons or ())}")
        wheels: dict[str, Path] = {}  # pure-Python wheels are shared by both Pythons
        for py in chosen:
            files = download_wheels(plat, py, wheels_dir=wheels_dir, offline=offline)
            log(f"wheels {name} / Python {py} ({BLENDER_PYTHONS[py]}): {', '.join(f.name for f in files)}")
            wheels.update((f.name, f) for f in files)
        built.append(_build_platform(name, wheels, stage_dir=stage_dir / name, dist_dir=dist_dir,
                                     manifest=manifest, log=log))
    return built


def _build_platform(name: str, wheels: Mapping[str, Path], *, stage_dir: Path, dist_dir: Path,
                    manifest: Mapping, log) -> Path:
    """Stage one platform (manifest narrowed to it, its wheels, their licences) and build its zip.

    One platform per staging folder, so every zip carries exactly the licences of the wheels it
    bundles; ``--split-platforms`` gives the zip Blender's platform-suffixed name.
    """
    stage_package(stage_dir, manifest_text=staged_manifest(sorted(wheels), [name]))
    (stage_dir / "wheels").mkdir()
    for filename, path in wheels.items():
        shutil.copy2(path, stage_dir / "wheels" / filename)
    licences = write_licences(wheels.values(), stage_dir / "THIRD_PARTY_LICENSES")
    log(f"staged {stage_dir} ({len(wheels)} wheels, {len(licences)} licence files): {validate(stage_dir)}")
    zip_path = dist_dir / f"{manifest['id']}-{manifest['version']}-{name.replace('-', '_')}.zip"
    zip_path.unlink(missing_ok=True)
    proc = blender_ext("build", "--source-dir", stage_dir, "--output-dir", dist_dir, "--split-platforms")
    if proc.returncode != 0 or not zip_path.exists():
        raise BuildError(f"Blender's builder did not write {zip_path.name}: {(proc.stdout + proc.stderr).strip()}")
    make_reproducible(zip_path)
    log(f"built {zip_path.relative_to(ROOT) if zip_path.is_relative_to(ROOT) else zip_path} "
        f"({zip_path.stat().st_size / 1e6:.1f} MB): {validate(zip_path)}")
    return zip_path


def make_reproducible(zip_path: Path, *, epoch_s: int | None = None) -> Path:
    """Rewrite a zip with its entries sorted by name and one timestamp, so a rebuild is byte-identical.

    Blender's builder stamps each entry with the file's mtime (a checkout's, or the moment the
    licences were extracted) and the manifest it generates with the current time.

    Parameters
    ----------
    zip_path : Path
        Rewritten in place (contents, compression and permissions kept).
    epoch_s : int, optional
        Seconds since 1970 (UTC); default ``SOURCE_DATE_EPOCH`` or :data:`DEFAULT_EPOCH`.
    """
    import time

    if epoch_s is None:
        epoch_s = int(os.environ.get("SOURCE_DATE_EPOCH") or DEFAULT_EPOCH)
    stamp = time.gmtime(max(epoch_s, 315532800))[:6]  # 1980-01-01: the earliest zip time
    temp = zip_path.with_name(zip_path.name + ".tmp")
    with zipfile.ZipFile(zip_path) as src, zipfile.ZipFile(temp, "w") as dst:
        for info in sorted(src.infolist(), key=lambda i: i.filename):
            out = zipfile.ZipInfo(info.filename, date_time=stamp)
            out.compress_type, out.external_attr, out.create_system = (info.compress_type, info.external_attr, 3)
            dst.writestr(out, src.read(info), compresslevel=9)
    temp.replace(zip_path)
    return zip_path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="tools/build_extension.py",
        description="Build dist/dance_keypose-<version>-<platform>.zip for every platform "
                    "(or the ones given), bundling scipy and soundfile wheels.",
    )
    parser.add_argument("--platform", action="append", choices=list(PLATFORMS),
                        help="build only this platform (repeatable; default: all in the manifest)")
    parser.add_argument("--python", action="append", choices=list(BLENDER_PYTHONS),
                        help="bundle wheels for this Python only (repeatable; default: every one "
                             "the platform's Blender 4.5+ releases use)")
    parser.add_argument("--stage-dir", type=Path, default=ROOT / "build" / "extension")
    parser.add_argument("--wheels-dir", type=Path, default=ROOT / "build" / "wheels",
                        help="wheel cache (default: build/wheels; never committed)")
    parser.add_argument("--dist-dir", type=Path, default=ROOT / "dist")
    parser.add_argument("--offline", action="store_true", help="use cached wheels only, never call pip")
    args = parser.parse_args(argv)
    platforms = args.platform or list(tomllib.loads(MANIFEST.read_text(encoding="utf-8"))["platforms"])
    try:
        build(platforms, args.python, stage_dir=args.stage_dir.resolve(), wheels_dir=args.wheels_dir.resolve(),
              dist_dir=args.dist_dir.resolve(), offline=args.offline)
    except BuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
