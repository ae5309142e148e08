"""The exact path: step ``scene.frame_set`` over the take and read the evaluated depsgraph, for
rigs the fast path cannot reproduce; deforming meshes are hidden while sampling."""

from __future__ import annotations

from collections.abc import Collection

import bpy
import numpy as np

from ...core.errors import SceneError
from ..pose_state import stepping_frames
from .fk import as_matrix


def _deforming_meshes(scene, armature) -> list:
    """Visible meshes deformed by ``armature`` that the rig does not depend on."""
    targets = set()
    for owner in [armature, *armature.pose.bones]:
        for c in owner.constraints:
            for attr in ("target", "pole_target"):
                obj = getattr(c, attr, None)
                if obj is not None:
                    targets.add(obj.name)
            for tgt in getattr(c, "targets", ()):  # armature constraint
                if getattr(tgt, "target", None) is not None:
                    targets.add(tgt.target.name)
    meshes = []
    for obj in scene.objects:
        if obj.type != "MESH" or obj.hide_viewport or obj.name in targets:
            continue
        skinned = (obj.parent == armature and obj.parent_type == "ARMATURE") or any(
            m.type == "ARMATURE" and m.object == armature for m in obj.modifiers)
        if skinned:
            meshes.append(obj)
    return meshes


def _not_evaluated_error(scene, armature) -> SceneError:
    view_layer = bpy.context.view_layer if bpy.context.scene == scene else scene.view_layers[0]
    hidden = [c.name for c in armature.users_collection if c.hide_viewport]
    where = (f"its collection {hidden[0]!r} is disabled in viewports" if hidden
             else "its collection is excluded from the view layer or disabled in viewports")
    return SceneError(f"armature {armature.name!r} is not evaluated in view layer {view_layer.name!r} "
                      f"({where}), so its constraints/drivers cannot be sampled; enable the collection "
                      f"(Outliner checkbox and monitor icon) or read with method='fast'")


def read_exact(scene, armature, names: Collection[str], frames: np.ndarray, progress) -> dict[str, np.ndarray]:
    """World heads ``{bone: (T, 3)}`` of ``names`` at scene ``frames``, from the evaluated depsgraph."""
    names = list(names)
    order = {pb.name: i for i, pb in enumerate(armature.pose.bones)}
    idx = np.array([order[n] for n in names])
    n_bones = len(armature.pose.bones)
    buf = np.empty(3 * n_bones, dtype=np.float32)
    out = np.empty((frames.size, len(names), 3))
    step = max(1, frames.size // 50)
    with stepping_frames(scene, armature, hide=_deforming_meshes(scene, armature)) as evaluated_at:
        for i, frame in enumerate(frames.tolist()):
            ev = evaluated_at(frame)
            if not ev.is_evaluated:
                raise _not_evaluated_error(scene, armature)
            ev.pose.bones.foreach_get("head", buf)
            world = as_matrix(ev.matrix_world)
            heads = buf.reshape(n_bones, 3)[idx].astype(float)
            out[i] = heads @ world[:3, :3].T + world[:3, 3]
            if progress is not None and i % step == 0:
                progress(0.95 * i / frames.size)
    return {n: out[:, j] for j, n in enumerate(names)}
