"""Fixtures shared by every Blender test (reading, writing, operators).

* ``fresh_blend``: a factory-startup file; returns its scene. Every Blender test starts here so
  no state leaks between tests.
* ``synth_dancer_scene``: a factory-startup file with a synthetic dancer (BVH armature) and its
  music strip, built through :func:`dance_keypose_synth.scene.build_scene_from_scenario`.
  Parametrise it indirectly to choose the scenario::

      @pytest.mark.parametrize("synth_dancer_scene", [{"name": "misstep", "fps": 60.0}], indirect=True)
      def test_x(synth_dancer_scene): ...

  It yields a :class:`SynthScene` (scene, armature, strip, scenario, workdir).
* ``make_rig``: a function building a small keyed armature in code (see :func:`make_test_rig`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import bpy  # noqa: E402  (both venvs ship the bpy module)
import numpy as np
import pytest

from dance_keypose_synth import make_scenario
from dance_keypose_synth.scene import build_scene_from_scenario

#: Scenario used by ``synth_dancer_scene`` unless parametrised: short, so building is quick.
DEFAULT_SCENARIO = {"name": "clean", "seed": 0, "fps": 60.0, "sr": 16000, "n_beats": 12}


@pytest.fixture
def fresh_blend():
    """Reset Blender to its factory startup file and return the scene."""
    bpy.ops.wm.read_homefile(use_factory_startup=True)
    return bpy.context.scene


@dataclass
class SynthScene:
    """What ``synth_dancer_scene`` built."""

    scene: object
    armature: object
    strip: object
    scenario: object
    workdir: Path


@pytest.fixture
def synth_dancer_scene(request, fresh_blend, tmp_path):
    """A scene holding a synthetic dancer armature and its music strip (see module docstring)."""
    spec = dict(DEFAULT_SCENARIO)
    spec.update(getattr(request, "param", None) or {})
    name = spec.pop("name")
    scenario = make_scenario(name, **spec)
    armature, strip = build_scene_from_scenario(scenario, workdir=tmp_path, scene=fresh_blend)
    return SynthScene(scene=fresh_blend, armature=armature, strip=strip, scenario=scenario,
                      workdir=tmp_path)


def new_action(obj, name: str = "Take"):
    """Assign a new slotted action to ``obj`` and return its channelbag (4.5 and 5.x)."""
    action = bpy.data.actions.new(name)
    slot = action.slots.new(id_type="OBJECT", name=obj.name)
    layer = action.layers.new("Layer")
    strip = layer.strips.new(type="KEYFRAME")
    bag = strip.channelbag(slot, ensure=True)
    obj.animation_data_create()
    obj.animation_data.action = action
    obj.animation_data.action_slot = slot
    return bag


def add_fcurve(bag, data_path: str, index: int, frames, values, *, interpolation: str = "BEZIER"):
    """One F-curve with keys at ``frames`` holding ``values`` (auto-clamped handles)."""
    fc = bag.fcurves.new(data_path, index=index)
    fc.keyframe_points.add(len(frames))
    co = np.column_stack([np.asarray(frames, float), np.asarray(values, float)]).astype(np.float32)
    fc.keyframe_points.foreach_set("co", co.ravel())
    for kp in fc.keyframe_points:
        kp.interpolation = interpolation
    fc.update()
    return fc


#: (name, parent, head, tail) of the small test rig, Blender units, z up.
TEST_RIG = (
    ("Hips", None, (0.0, 0.0, 1.0), (0.0, 0.0, 1.1)),
    ("Spine", "Hips", (0.0, 0.0, 1.1), (0.0, 0.0, 1.4)),
    ("Head", "Spine", (0.0, 0.0, 1.5), (0.0, 0.0, 1.7)),
    ("LeftUpLeg", "Hips", (0.1, 0.0, 0.95), (0.1, 0.0, 0.5)),
    ("LeftLeg", "LeftUpLeg", (0.1, 0.0, 0.5), (0.1, 0.02, 0.1)),
    ("LeftFoot", "LeftLeg", (0.1, 0.02, 0.1), (0.1, -0.1, 0.0)),
    ("RightUpLeg", "Hips", (-0.1, 0.0, 0.95), (-0.1, 0.0, 0.5)),
    ("RightLeg", "RightUpLeg", (-0.1, 0.0, 0.5), (-0.1, 0.02, 0.1)),
    ("RightFoot", "RightLeg", (-0.1, 0.02, 0.1), (-0.1, -0.1, 0.0)),
    ("LeftArm", "Spine", (0.2, 0.0, 1.4), (0.45, 0.05, 1.4)),
    ("LeftForeArm", "LeftArm", (0.45, 0.05, 1.4), (0.7, 0.0, 1.42)),
    ("LeftHand", "LeftForeArm", (0.7, 0.0, 1.42), (0.8, 0.0, 1.42)),
    ("RightArm", "Spine", (-0.2, 0.0, 1.4), (-0.45, 0.05, 1.4)),
    ("RightForeArm", "RightArm", (-0.45, 0.05, 1.4), (-0.7, 0.0, 1.42)),
    ("RightHand", "RightForeArm", (-0.7, 0.0, 1.42), (-0.8, 0.0, 1.42)),
)

#: Rotation mode per bone of the test rig (every mode the fast path handles).
TEST_RIG_MODES = {"Hips": "QUATERNION", "Spine": "XYZ", "Head": "ZXY", "LeftUpLeg": "YXZ",
                  "LeftLeg": "XZY", "LeftFoot": "ZYX", "RightUpLeg": "YZX", "RightLeg": "AXIS_ANGLE",
                  "LeftArm": "ZXY", "LeftForeArm": "XYZ", "RightArm": "QUATERNION"}


def make_test_rig(scene, *, name: str = "Rig", n_keys: int = 6, key_step: int = 8,
                  interpolation: str = "BEZIER", seed: int = 0, connect_spine: bool = True):
    """A 15-bone armature keyed on every channel, ``n_keys`` keys ``key_step`` frames apart.

    Bones use every rotation mode (quaternion, axis-angle, all six Euler orders) and carry
    location, rotation and scale keys with ``interpolation``; "Spine" is connected to "Hips"
    (its location keys must be ignored). Returns the armature object (active, object mode).
    """
    rng = np.random.default_rng(seed)
    arm = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, arm)
    scene.collection.objects.link(obj)
    view_layer = scene.view_layers[0]
    view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    made = {}
    for bone_name, parent, head, tail in TEST_RIG:
        eb = arm.edit_bones.new(bone_name)
        eb.head, eb.tail = head, tail
        eb.roll = float(rng.uniform(-1, 1))
        if parent:
            eb.parent = made[parent]
        made[bone_name] = eb
    made["Spine"].use_connect = connect_spine
    bpy.ops.object.mode_set(mode="OBJECT")
    bag = new_action(obj)
    frames = 1 + key_step * np.arange(n_keys)
    for pb in obj.pose.bones:
        pb.rotation_mode = TEST_RIG_MODES.get(pb.name, "XYZ")
        base = f'pose.bones["{pb.name}"].'
        for i in range(3):
            add_fcurve(bag, base + "location", i, frames, rng.normal(0, 0.05, n_keys), interpolation=interpolation)
            add_fcurve(bag, base + "scale", i, frames, rng.uniform(0.9, 1.1, n_keys), interpolation=interpolation)
        if pb.rotation_mode == "QUATERNION":
            quat = rng.normal(0, 0.3, (n_keys, 4))
            quat[:, 0] += 1.0
            for i in range(4):
                add_fcurve(bag, base + "rotation_quaternion", i, frames, quat[:, i], interpolation=interpolation)
        elif pb.rotation_mode == "AXIS_ANGLE":
            aa = np.column_stack([rng.uniform(-1, 1, n_keys), rng.normal(0, 1, (n_keys, 3))])
            for i in range(4):
                add_fcurve(bag, base + "rotation_axis_angle", i, frames, aa[:, i], interpolation=interpolation)
        else:
            for i in range(3):
                add_fcurve(bag, base + "rotation_euler", i, frames, rng.uniform(-math.pi / 3, math.pi / 3, n_keys),
                           interpolation=interpolation)
    return obj


@pytest.fixture
def make_rig(fresh_blend):
    """``make_rig(**kwargs)`` -> a keyed test armature in the fresh scene (see :func:`make_test_rig`)."""

    def _make(**kwargs):
        return make_test_rig(fresh_blend, **kwargs)

    return _make
