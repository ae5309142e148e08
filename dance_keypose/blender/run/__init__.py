"""One run in a scene: beats from their source, key poses from the take, the results written back.

The one API behind the operators, the bpy-module command line and ``blender --command``:

* :mod:`.runs` — ``detect_beats_in_scene``, ``detect_key_poses_in_scene``,
  ``adjust_beats_in_scene``: each returns a frozen :class:`~dance_keypose.run_result.RunResult`;
* :mod:`.beats` — where the beats come from (audio, markers, a file, the last run) and hand
  corrections (a beats file is read by :func:`dance_keypose.core.beat_file.read_beat_file`);
* :mod:`.beat_check` — the dancer checks the music's beat grid (and corrects it);
* :mod:`.curves` — the analysis curves on scene frames;
* :mod:`.state` — what is kept on ``Scene.dance_keypose``; ``clear_results``.
"""

from .beats import TEMPO_ADJUSTMENTS, adjusted_beats, beat_key, get_beats, stored_beats
from .runs import adjust_beats_in_scene, detect_beats_in_scene, detect_key_poses_in_scene
from .state import clear_results, settings

__all__ = ["TEMPO_ADJUSTMENTS", "adjust_beats_in_scene", "adjusted_beats", "beat_key", "clear_results",
           "detect_beats_in_scene", "detect_key_poses_in_scene", "get_beats", "settings",
           "stored_beats"]
