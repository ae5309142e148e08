"""Scene in: armature -> world joint positions (metres), sound strip -> samples, markers -> frames.

One module per step: :mod:`.armature` (which armature), :mod:`.animation` (its action, range and
playable state), :mod:`.rig` (what forces the exact path), :mod:`.take` (``read_take``),
:mod:`.fcurves` and :mod:`.fk` (the fast path), :mod:`.exact` (the exact path), :mod:`.sound`
(the music strip and its samples), :mod:`.markers` (beat markers).

Two ways to read joint positions, which agree to 1e-5 m on plain rigs:

* **fast**: evaluate the action's F-curves (linear/constant keys straight from the key arrays,
  anything else with ``FCurve.evaluate``) and do the forward kinematics in numpy, only for the
  bones on the path to the mapped role bones.
* **exact**: step ``scene.frame_set`` over the range and read the evaluated depsgraph, for rigs the
  fast path cannot reproduce (constraints, drivers, IK, NLA, F-curve modifiers, unusual
  inheritance, animated or non-plain parents, a curve parent with Path Animation). Deforming
  meshes are hidden and a rig disabled in viewports is shown while sampling; everything (current
  frame, visibility) is restored in ``finally``, also when reading fails.

States in which Blender itself would not play the keyed animation (Edit Mode, Rest Position,
NLA-only animation with the NLA turned off) are refused with a :class:`SceneError` that names the
setting. Nothing here modifies the user's data.
"""

from .animation import take_frame_range
from .armature import find_armature, get_armature
from .fcurves import evaluate_fcurve
from .fk import object_world_matrix
from .markers import read_beat_markers
from .rig import exact_reasons
from .sound import StripAudio, find_sound_strip, read_strip_audio
from .take import METHODS, Take, read_take

__all__ = ["METHODS", "StripAudio", "Take", "evaluate_fcurve", "exact_reasons", "find_armature",
           "find_sound_strip", "get_armature", "object_world_matrix", "read_beat_markers", "read_strip_audio",
           "read_take", "take_frame_range"]
