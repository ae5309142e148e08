"""Write a run's results into the scene: markers, pose assets, analysis curves, clips; clear them again.

Everything written here is marked as ours and nothing else is ever touched:

- timeline markers named ``dkp_beat_###`` / ``dkp_key_###``, beats also ``dkp 12.1`` or unnamed
  (:mod:`.beat_markers`) (the caller keeps their names on
  ``Scene.dance_keypose`` and only markers with our prefix *and* a listed name are removed);
- pose-asset Actions and the analysis object/Action carry the ID property
  ``dance_keypose_owned = True`` and the scene's name in ``dance_keypose_scene``; they are removed
  only when their name is also listed by the caller;
- the clips' muted NLA track ``dkp_clips`` (:mod:`.clips`), removed only when listed by the caller.

The take's Action, its keys and bones, the user's markers and the user's own assets are read-only.
Frames here are scene frames; the conversion from seconds happens in the run's ``TakeClock``.

One module per job: :mod:`.owned` (our mark), :mod:`.markers`, :mod:`.pose_assets` (with
:mod:`.poses` sampling, :mod:`.preview` drawing, :mod:`.catalogs`), :mod:`.curves` (F-curves
in bulk and the analysis curves), :mod:`.clips` (the segments as NLA strips).
"""

from ..pose_state import keep_pose
from .beat_markers import COUNT_PREFIX, bars_per_phrase, beat_marker_names
from .catalogs import (
                       CATALOG_FILE,
                       CATALOG_ROOT,
                       NO_CATALOG,
                       catalog_for,
                       ensure_catalog,
                       ensure_save_handler,
                       remove_save_handler,
                       write_catalogs,
)
from .clips import STRIP_PREFIX, TRACK_PREFIX, clip_name, remove_clips, write_clips
from .curves import ANALYSIS_NAME, analysis_curve_at, write_analysis_curves
from .markers import BEAT_PREFIX, KEY_PREFIX, key_marker_names, marker_names, remove_markers, write_markers
from .owned import OWNED_KEY, SCENE_KEY, is_owned, remove_owned
from .pose_assets import (
                       FRAME_KEY,
                       LABEL_KEY,
                       MAX_NAME_LEN,
                       POSE_FRAME_KEY,
                       SEGMENT_KEY,
                       TAG,
                       TAKE_KEY,
                       KeyPoseSpec,
                       label_tag,
                       pose_asset_name,
                       write_pose_assets,
)
from .poses import sample_poses
from .preview import PREVIEW_SIZE_PX, stick_figure_rgba

__all__ = [
    "ANALYSIS_NAME",
    "BEAT_PREFIX",
    "CATALOG_FILE",
    "CATALOG_ROOT",
    "FRAME_KEY",
    "KEY_PREFIX",
    "LABEL_KEY",
    "MAX_NAME_LEN",
    "NO_CATALOG",
    "OWNED_KEY",
    "PREVIEW_SIZE_PX",
    "SCENE_KEY",
    "SEGMENT_KEY",
    "STRIP_PREFIX",
    "TAG",
    "TAKE_KEY",
    "TRACK_PREFIX",
    "KeyPoseSpec",
    "analysis_curve_at",
    "catalog_for",
    "clip_name",
    "label_tag",
    "remove_clips",
    "write_clips",
    "ensure_catalog",
    "ensure_save_handler",
    "is_owned",
    "keep_pose",
    "key_marker_names",
    "marker_names",
    "pose_asset_name",
    "remove_markers",
    "remove_owned",
    "remove_save_handler",
    "sample_poses",
    "stick_figure_rgba",
    "write_analysis_curves",
    "write_catalogs",
    "write_markers",
    "write_pose_assets",
]
__all__ += ["COUNT_PREFIX", "bars_per_phrase", "beat_marker_names"]
__all__ += ["POSE_FRAME_KEY"]
