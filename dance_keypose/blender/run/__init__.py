"""One run in a scene: beats from their source, key poses from the take, the results written back.

The one API behind the operators, the bpy-module command line and ``blender --command``:

* :mod:`.runs` — ``detect_beats_in_scene``, ``detect_key_poses_in_scene``,
  ``adjust_beats_in_scene``, ``use_grid_in_scene``: each returns a frozen :class:`~dance_keypose.run_result.RunResult`;
* :mod:`.key_pose_run` — the key-pose run as resumable steps (read the take, the music, analyse, write),
  and :mod:`.beats_run` the beats-only one, run to the end at once or one per timer tick by :mod:`.stepper`
  (the modal operators; Esc cancels);
* :mod:`.parts` — what the beats-only and the key-pose runs share; :mod:`.frame_range` — a frame range
  asked for, checked against the take (the panel and ``--frame-range``);
* :mod:`.follow` — Follow Music: our beat markers moved with the sound strip;
* :mod:`.beats` — where the beats come from (audio, markers, a file, the last run) and hand
  corrections (a beats file is read by :func:`dance_keypose.core.beat_file.read_beat_file`);
* the grid and everything after it: :func:`dance_keypose.core.analyse.analyse` (read -> analyse -> write);
* :mod:`.curves` — the analysis curves on scene frames;
* :mod:`.grids` — the grid a key-pose run chose and its alternatives, kept for the Results' buttons;
* :mod:`.state` — what is kept on ``Scene.dance_keypose``; ``clear_results``.
"""

from .beats import TEMPO_ADJUSTMENTS, adjusted_beats, beat_key, get_beats, stored_beats
from .runs import adjust_beats_in_scene, detect_beats_in_scene, detect_key_poses_in_scene, use_grid_in_scene
from .state import clear_results, settings

__all__ = ["TEMPO_ADJUSTMENTS", "adjust_beats_in_scene", "adjusted_beats", "beat_key", "clear_results",
           "detect_beats_in_scene", "detect_key_poses_in_scene", "get_beats", "settings",
           "stored_beats", "use_grid_in_scene"]
