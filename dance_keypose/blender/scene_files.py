"""The scene as files, for the command line: open one safely, list the files it uses, save a copy.

:func:`open_scene` opens a ``.blend`` with scripts disabled (Python drivers and registered text
blocks never run); :func:`build_bvh_scene` makes a scene from a BVH take and its music;
:func:`used_files` lists every file the open scene reads (sounds, linked libraries, images,
movie clips), which a result depends on and which is never written; :func:`save_copy` saves a
copy of the open scene through a temporary file of its own in the result's folder, then moves it
into place, so two writers never share Blender's fixed ``<name>@`` temporary, no ``.blend1``
backup is left beside the result, and a failed save leaves nothing behind (the catalog file the
save would have changed is put back).
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Callable
from pathlib import Path

import bpy

from ..core.errors import InvalidInputError, SceneError
from .write.catalogs import CATALOG_FILE, take_problems

#: What :func:`used_files` lists: ``(what, bpy.data collection name)``.
USED_KINDS = (("sound", "sounds"), ("library", "libraries"), ("image", "images"), ("movie clip", "movieclips"))


def blender_error(exc: BaseException) -> str:
    """A Blender operator error as one line, without Blender's ``Error:`` prefixes."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    text = lines[0] if lines else type(exc).__name__
    while text.lower().startswith(("error:", "error ")):
        text = text[6:].strip()
    return text


def open_scene(path: str) -> None:
    """Open ``path`` with scripts disabled and without its UI.

    Raises
    ------
    InvalidInputError
        Blender cannot open the file (its first line of error).
    """
    try:
        bpy.ops.wm.open_mainfile(filepath=path, load_ui=False, use_scripts=False)
    except RuntimeError as exc:
        raise InvalidInputError(f"cannot open {path}: {blender_error(exc)}") from None


def scripts_blocked() -> str | None:
    """What Blender refused to run in the open file (a driver, a text block), or None."""
    if getattr(bpy.app, "autoexec_fail", False):
        return getattr(bpy.app, "autoexec_fail_message", "") or None
    return None


def build_bvh_scene(bvh: str, *, audio: str | None, audio_offset_s: float, scale: float | None) -> str:
    """An empty file, the BVH imported, the music placed at the take's first frame; the armature's name."""
    from . import build, read

    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    armature = build.import_bvh(bvh, scene=scene, scale=scale)
    if audio:
        first = int(read.take_frame_range(armature)[0])
        build.add_sound_strip(scene, audio, audio_offset_s=audio_offset_s, frame=first)
    return armature.name


def pick_scene(name: str | None):
    """The scene named ``name`` (made the window's), else the context scene.

    Raises
    ------
    SceneError
    """
    if name is None:
        return bpy.context.scene
    scene = bpy.data.scenes.get(name)
    if scene is None:
        raise SceneError(f"no scene named {name!r}; scenes: {', '.join(s.name for s in bpy.data.scenes)}")
    window = getattr(bpy.context, "window", None)
    if window is not None:
        window.scene = scene
    return scene


def used_files() -> list[tuple[str, str, str]]:
    """Every file the open scene reads: ``(what, datablock name, absolute path)``, sorted.

    Packed data (inside the .blend) is no separate file and is not listed; relative paths are
    resolved against the file (a linked datablock's against its library).
    """
    found = set()
    for what, collection in USED_KINDS:
        for block in getattr(bpy.data, collection):
            path = getattr(block, "filepath", "")
            if not path or getattr(block, "packed_file", None):
                continue
            absolute = os.path.normpath(bpy.path.abspath(path, library=getattr(block, "library", None)))
            found.add((what, block.name, absolute))
    return sorted(found)


def save_copy(path: str, *, temp_path: str, held: Callable[[], contextlib.AbstractContextManager]) -> list[str]:
    """Save a copy of the open scene as ``path``: written to ``temp_path`` (a new name in the same
    folder, so relative paths stay right), then moved over ``path``.

    Parameters
    ----------
    path : str
        The result (an existing file or symlink there is replaced by the new file).
    temp_path : str
        A name that does not exist yet, beside ``path``.
    held : callable returning a context manager
        Holds back what Blender prints while it saves (``Info: Saved copy as ...``).

    Returns
    -------
    list of str
        Warnings (the asset catalogs could not be written).

    Raises
    ------
    SceneError
        The save failed; nothing of it is left (no temporary file, the catalog file as it was).
    """
    folder = Path(path).parent
    cats = folder / CATALOG_FILE
    before = _snapshot(cats)
    take_problems()  # only this save's
    try:
        with held():
            bpy.ops.wm.save_as_mainfile(filepath=temp_path, check_existing=False, copy=True)
        os.replace(temp_path, path)
    except (RuntimeError, OSError) as exc:
        for leftover in (temp_path, temp_path + "@"):
            with contextlib.suppress(OSError):
                os.unlink(leftover)
        _restore(cats, before)
        text = blender_error(exc) if isinstance(exc, RuntimeError) else (exc.strerror or str(exc))
        raise SceneError(f"cannot save {path}: {text} ({_free_space(folder)})") from None
    return take_problems()


def _snapshot(path: Path) -> bytes | None | bool:
    """The catalog file's bytes; None when it is absent; False when it is not ours to touch."""
    if path.is_symlink():
        return False
    try:
        return path.read_bytes()
    except FileNotFoundError:
        return None
    except OSError:
        return False


def _restore(path: Path, before: bytes | None | bool) -> None:
    """Put the catalog file back as it was before a failed save (removed when it was absent).

    (A take saving into the same folder at the same moment may have added its lines meanwhile: they
    are then undone too, and written again by that take's next save.)
    """
    if before is False:
        return
    with contextlib.suppress(OSError):
        if before is None:
            path.unlink(missing_ok=True)
        elif path.read_bytes() != before:
            path.write_bytes(before)


def _free_space(folder: Path) -> str:
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        return f"{folder} cannot be read"
    return f"{free / 1e6:.1f} MB free in {folder}"
