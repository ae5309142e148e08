"""Role -> bone mapping over every naming scheme the add-on promises (table-driven)."""

from __future__ import annotations

import pytest

from dance_keypose.blender import bones
from dance_keypose.core.body import CM_ROLES, REQUIRED_ROLES
from dance_keypose.core.errors import BoneMappingError


def _sided(template: str, sides=("Left", "Right")) -> list[str]:
    return [template.format(s=s) for s in sides]


CMU = ["Hips", "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head"] + [
    n for side, s in (("Left", "L"), ("Right", "R")) for n in (
        f"{s}HipJoint", f"{side}UpLeg", f"{side}Leg", f"{side}Foot", f"{side}ToeBase",
        f"{side}Shoulder", f"{side}Arm", f"{side}ForeArm", f"{side}Hand", f"{side}FingerBase",
        f"{side}HandIndex1", f"{s}Thumb")]
BANDAI = ["joint_Root", "Hips", "Spine", "Chest", "Neck", "Head"] + [
    n for s in "LR" for n in (f"Shoulder_{s}", f"UpperArm_{s}", f"LowerArm_{s}", f"Hand_{s}",
                              f"UpperLeg_{s}", f"LowerLeg_{s}", f"Foot_{s}", f"Toes_{s}")]
MIXAMO = [f"mixamorig:{n}" for n in ["Hips", "Spine", "Spine1", "Spine2", "Neck", "Head", "HeadTop_End"] + [
    n for side in ("Left", "Right") for n in (
        f"{side}Shoulder", f"{side}Arm", f"{side}ForeArm", f"{side}Hand", f"{side}HandThumb1",
        f"{side}UpLeg", f"{side}Leg", f"{side}Foot", f"{side}ToeBase", f"{side}Toe_End")]]
RIGIFY = ["root", "torso", "hips", "chest", "neck", "head", "DEF-spine"] + [
    f"DEF-spine.{i:03d}" for i in range(1, 7)] + [f"ORG-spine.{i:03d}" for i in range(1, 7)] + [
    n for s in "LR" for n in (
        f"DEF-pelvis.{s}", f"DEF-thigh.{s}", f"DEF-thigh.{s}.001", f"DEF-shin.{s}", f"DEF-shin.{s}.001",
        f"DEF-foot.{s}", f"DEF-toe.{s}", f"DEF-shoulder.{s}", f"DEF-upper_arm.{s}",
        f"DEF-upper_arm.{s}.001", f"DEF-forearm.{s}", f"DEF-forearm.{s}.001", f"DEF-hand.{s}",
        f"ORG-hand.{s}", f"ORG-thigh.{s}", f"MCH-hand_fk.{s}", f"hand_ik.{s}", f"hand_fk.{s}",
        f"thigh_ik.{s}", f"thigh_fk.{s}", f"foot_ik.{s}", f"upper_arm_fk.{s}", f"forearm_fk.{s}",
        f"shin_fk.{s}", f"toe_fk.{s}", f"hand_tweak.{s}")]
METARIG = ["spine", "spine.001", "spine.002", "spine.003", "spine.004", "spine.005", "spine.006"] + [
    n for s in "LR" for n in (f"pelvis.{s}", f"thigh.{s}", f"shin.{s}", f"foot.{s}", f"toe.{s}",
                              f"heel.02.{s}", f"shoulder.{s}", f"upper_arm.{s}", f"forearm.{s}", f"hand.{s}")]
UNREAL = ["root", "pelvis", "spine_01", "spine_02", "spine_03", "neck_01", "head", "ik_foot_root",
          "ik_hand_root", "ik_hand_gun"] + [
    n for s in "lr" for n in (f"clavicle_{s}", f"upperarm_{s}", f"lowerarm_{s}", f"hand_{s}",
                              f"upperarm_twist_01_{s}", f"lowerarm_twist_01_{s}", f"thigh_{s}", f"calf_{s}",
                              f"foot_{s}", f"ball_{s}", f"thigh_twist_01_{s}", f"calf_twist_01_{s}",
                              f"ik_foot_{s}", f"ik_hand_{s}")]
SMPL = ["Pelvis", "Spine1", "Spine2", "Spine3", "Neck", "Head"] + [
    f"{s}_{n}" for s in "LR" for n in ("Hip", "Knee", "Ankle", "Foot", "Collar", "Shoulder", "Elbow",
                                      "Wrist", "Hand")]
SMPLX = ["pelvis", "spine1", "spine2", "spine3", "neck", "head", "jaw"] + [
    f"{s}_{n}" for s in ("left", "right") for n in ("hip", "knee", "ankle", "foot", "collar", "shoulder",
                                                    "elbow", "wrist", "index1")]
SMPL_AVG = [f"m_avg_{n}" for n in SMPL]
BIPED = ["Bip01", "Bip01 Pelvis", "Bip01 Spine", "Bip01 Spine1", "Bip01 Neck", "Bip01 Head"] + [
    f"Bip01 {s} {n}" for s in "LR" for n in ("Thigh", "Calf", "Foot", "Toe0", "Clavicle", "UpperArm",
                                             "Forearm", "Hand")]
GENERIC = ["HIPS", "Left Thigh", "Right Thigh", "left_shin", "right_shin", "FOOT.L", "FOOT.R",
           "hand.l", "hand.r", "UpperArm.L", "UpperArm.R"]


def _expect(waist, hip, knee, foot, toe, shoulder, elbow, hand, chest, neck, head, side=("L", "R")):
    """role -> bone for both sides; templates use {s} for the side text."""
    out = {"waist": waist, "chest": chest, "neck": neck, "head": head}
    for role, template in (("hip", hip), ("knee", knee), ("foot", foot), ("toe", toe),
                           ("shoulder", shoulder), ("elbow", elbow), ("hand", hand)):
        if template is None:
            continue
        for suffix, s in zip(("l", "r"), side):
            out[f"{role}_{suffix}"] = template.format(s=s)
    return {k: v for k, v in out.items() if v is not None}


SCHEMES = [
    ("cmu", CMU, _expect("Hips", "{s}UpLeg", "{s}Leg", "{s}Foot", "{s}ToeBase", "{s}Arm", "{s}ForeArm",
                         "{s}Hand", "Spine1", "Neck", "Head", side=("Left", "Right"))),
    ("bandai", BANDAI, _expect("Hips", "UpperLeg_{s}", "LowerLeg_{s}", "Foot_{s}", "Toes_{s}", "UpperArm_{s}",
                               "LowerArm_{s}", "Hand_{s}", "Chest", "Neck", "Head")),
    ("mixamo", MIXAMO, _expect("mixamorig:Hips", "mixamorig:{s}UpLeg", "mixamorig:{s}Leg", "mixamorig:{s}Foot",
                               "mixamorig:{s}ToeBase", "mixamorig:{s}Arm", "mixamorig:{s}ForeArm",
                               "mixamorig:{s}Hand", "mixamorig:Spine2", "mixamorig:Neck", "mixamorig:Head",
                               side=("Left", "Right"))),
    ("rigify", RIGIFY, _expect("DEF-spine", "DEF-thigh.{s}", "DEF-shin.{s}", "DEF-foot.{s}", "DEF-toe.{s}",
                               "DEF-upper_arm.{s}", "DEF-forearm.{s}", "DEF-hand.{s}", "DEF-spine.003",
                               "neck", "head")),
    ("metarig", METARIG, _expect("spine", "thigh.{s}", "shin.{s}", "foot.{s}", "toe.{s}", "upper_arm.{s}",
                                 "forearm.{s}", "hand.{s}", "spine.003", None, None)),
    ("unreal", UNREAL, _expect("pelvis", "thigh_{s}", "calf_{s}", "foot_{s}", "ball_{s}", "upperarm_{s}",
                               "lowerarm_{s}", "hand_{s}", "spine_03", "neck_01", "head", side=("l", "r"))),
    ("smpl", SMPL, _expect("Pelvis", "{s}_Hip", "{s}_Knee", "{s}_Ankle", "{s}_Foot", "{s}_Shoulder",
                           "{s}_Elbow", "{s}_Wrist", "Spine3", "Neck", "Head")),
    ("smplx", SMPLX, _expect("pelvis", "{s}_hip", "{s}_knee", "{s}_ankle", "{s}_foot", "{s}_shoulder",
                             "{s}_elbow", "{s}_wrist", "spine3", "neck", "head", side=("left", "right"))),
    ("smpl_avg", SMPL_AVG, _expect("m_avg_Pelvis", "m_avg_{s}_Hip", "m_avg_{s}_Knee", "m_avg_{s}_Ankle",
                                   "m_avg_{s}_Foot", "m_avg_{s}_Shoulder", "m_avg_{s}_Elbow", "m_avg_{s}_Wrist",
                                   "m_avg_Spine3", "m_avg_Neck", "m_avg_Head")),
    ("biped", BIPED, _expect("Bip01 Pelvis", "Bip01 {s} Thigh", "Bip01 {s} Calf", "Bip01 {s} Foot",
                             "Bip01 {s} Toe0", "Bip01 {s} UpperArm", "Bip01 {s} Forearm", "Bip01 {s} Hand",
                             "Bip01 Spine1", "Bip01 Neck", "Bip01 Head")),
    ("generic", GENERIC, _expect("HIPS", "{s} Thigh", "{s}_shin", "FOOT.{s}", None, "UpperArm.{s}", None,
                                 "hand.{s}", None, None, None, side=("L", "R"))),
]


def _fix_generic(expected: dict) -> dict:
    # GENERIC mixes the conventions per bone: spell each side the way its bone is spelled.
    fixed = dict(expected)
    fixed.update({"hip_l": "Left Thigh", "hip_r": "Right Thigh", "knee_l": "left_shin", "knee_r": "right_shin",
                  "hand_l": "hand.l", "hand_r": "hand.r"})
    return fixed


@pytest.mark.parametrize("scheme, names, expected", SCHEMES, ids=[s[0] for s in SCHEMES])
def test_every_scheme_maps_to_the_known_bones(scheme, names, expected):
    if scheme == "generic":
        expected = _fix_generic(expected)
    mapping = bones.map_bone_names(names)
    assert set(REQUIRED_ROLES) <= set(mapping)
    assert set(mapping) <= set(REQUIRED_ROLES) | set(CM_ROLES)
    assert mapping == expected
    assert len(set(mapping.values())) == len(mapping), "two roles share one bone"


@pytest.mark.parametrize("scheme, names, expected", SCHEMES[:3], ids=[s[0] for s in SCHEMES[:3]])
def test_case_does_not_matter(scheme, names, expected):
    lower = bones.map_bone_names([n.lower() for n in names])
    assert lower == {role: bone.lower() for role, bone in expected.items()}


@pytest.mark.parametrize("name, side, core, excluded", [
    ("mixamorig:LeftUpLeg", "l", "upleg", False),
    ("DEF-thigh.L", "l", "thigh", False),
    ("DEF-thigh.L.001", "l", "thigh1", False),
    ("hand_ik.L", "l", "hand", False),
    ("L_Wrist", "l", "wrist", False),
    ("right_wrist", "r", "wrist", False),
    ("LHipJoint", "l", "hipjoint", False),
    ("upperarm_twist_01_l", "l", "upperarm1", True),
    ("mixamorig:HeadTop_End", None, "head", True),
    ("spine_03", None, "spine3", False),
    ("Bip01 R Calf", "r", "calf", False),
    ("mixamorig_LeftHand", "l", "hand", False),   # Mixamo exported with '_' instead of ':'
    ("mixamorig1:RightFoot", "r", "foot", False),
    ("J_Bip_L_Hand", "l", "hand", False),         # VRoid: the side letter survives the prefix
    ("J_Bip_C_Hips", None, "hips", False),
    ("Left_Hand_Def", "l", "hand", False),        # 'def' marks a deform bone, not a control
])
def test_normalise_bone_name(name, side, core, excluded):
    got_side, got_core, _, got_excluded = bones.normalise_bone_name(name)
    assert (got_side, got_core, got_excluded) == (side, core, excluded)


def test_deform_and_def_bones_beat_control_bones():
    # a DEF- bone wins over the plain and the control bone of the same joint
    names = ["Hips", "LeftUpLeg", "RightUpLeg", "LeftFoot", "RightFoot", "RightHand",
             "hand.L", "DEF-hand.L", "hand_ik.L"]
    assert bones.map_bone_names(names)["hand_l"] == "DEF-hand.L"
    # without DEF-, a deform bone beats a non-deform one with an equally good name
    names = ["Hips", "LeftUpLeg", "RightUpLeg", "LeftFoot", "RightFoot", "RightHand", "Hand_L", "hand.L"]
    got = bones.map_bone_names(names, deform={"Hand_L": False, "hand.L": True})
    assert got["hand_l"] == "hand.L"
    # a control bone alone still maps
    names = ["Hips", "LeftUpLeg", "RightUpLeg", "LeftFoot", "RightFoot", "RightHand", "hand_ik.L"]
    assert bones.map_bone_names(names)["hand_l"] == "hand_ik.L"


BASIC = ["Hips", "LeftUpLeg", "RightUpLeg", "LeftFoot", "RightFoot", "LeftHand", "RightHand"]


@pytest.mark.parametrize("extra, role", [
    (["LeftFootIK", "RightFootIK"], "toe_l"),         # an IK control is no toe (nor a foot fallback)
    (["foot_ik.L", "foot_ik.R"], "toe_l"),
    (["knee_pole.L", "knee_pole.R"], "knee_l"),        # a pole target is not the knee
    (["MCH-forearm.L"], "elbow_l"),
    (["LeftFoot_Ctrl"], "toe_l"),
])
def test_control_bones_never_play_optional_roles(extra, role):
    mapping = bones.map_bone_names(BASIC + extra)
    assert role not in mapping, mapping
    assert set(mapping.values()) <= set(BASIC)


def test_control_bone_plays_a_required_role_only_as_a_last_resort():
    names = [n for n in BASIC if n != "LeftHand"] + ["IK_Hand_L"]
    assert bones.map_bone_names(names)["hand_l"] == "IK_Hand_L"
    assert bones.map_bone_names(names + ["Hand_L_Def"])["hand_l"] == "Hand_L_Def"


@pytest.mark.parametrize("prefix", ["mixamorig_", "mixamorig1:", "mixamorig2_"])
def test_mixamo_prefix_variants(prefix):
    assert bones.map_bone_names([prefix + n for n in BASIC]) == {
        role: prefix + bone for role, bone in bones.map_bone_names(BASIC).items()}


def test_vroid_names():
    names = ["J_Bip_C_Hips", "J_Bip_C_Spine", "J_Bip_C_Chest", "J_Bip_C_Neck", "J_Bip_C_Head"] + [
        f"J_Bip_{s}_{n}" for s in "LR" for n in ("UpperLeg", "LowerLeg", "Foot", "ToeBase", "UpperArm",
                                                 "LowerArm", "Hand")]
    got = bones.map_bone_names(names)
    assert got == {"waist": "J_Bip_C_Hips", "chest": "J_Bip_C_Chest", "neck": "J_Bip_C_Neck",
                   "head": "J_Bip_C_Head", **{f"{role}_{s.lower()}": f"J_Bip_{s}_{n}" for s in "LR" for role, n in (
                       ("hip", "UpperLeg"), ("knee", "LowerLeg"), ("foot", "Foot"), ("toe", "ToeBase"),
                       ("shoulder", "UpperArm"), ("elbow", "LowerArm"), ("hand", "Hand"))}}


def test_overrides_win_and_are_checked():
    got = bones.map_bone_names(CMU, overrides={"hand_l": "LeftHandIndex1", "chest": "Spine"})
    assert got["hand_l"] == "LeftHandIndex1" and got["chest"] == "Spine"
    with pytest.raises(BoneMappingError, match=r"override hand_l='LeftHnd'.*no bone 'LeftHnd'.*LeftHand"):
        bones.map_bone_names(CMU, overrides={"hand_l": "LeftHnd"})
    with pytest.raises(BoneMappingError, match=r"unknown body role 'hand_left'"):
        bones.map_bone_names(CMU, overrides={"hand_left": "LeftHand"})


@pytest.mark.parametrize("drop, role, likely", [
    (("LeftHand",), "hand_l", "LeftHandIndex1"),
    (("RightUpLeg",), "hip_r", "RHipJoint"),
    (("Hips", "Spine"), "waist", "LowerBack"),  # 'Spine' is a last-resort waist (Rigify's DEF-spine)
])
def test_unmappable_role_names_the_role_and_likely_bones(drop, role, likely):
    names = [n for n in CMU if n not in drop]
    if role == "hip_r":  # RHipJoint is a (weak) hip candidate: take it away too, keep it listed
        names = [n for n in names if n != "RHipJoint"] + ["RHipJnt"]
        likely = "RHipJnt"
    with pytest.raises(BoneMappingError, match=rf"cannot map role '{role}'.*likely bones: .*{likely}") as err:
        bones.map_bone_names(names, armature_name="Dancer")
    assert "'Dancer'" in str(err.value)


def test_optional_roles_are_omitted_when_absent():
    names = ["Hips", "LeftUpLeg", "RightUpLeg", "LeftFoot", "RightFoot", "LeftHand", "RightHand"]
    assert bones.map_bone_names(names) == {
        "waist": "Hips", "hip_l": "LeftUpLeg", "hip_r": "RightUpLeg", "foot_l": "LeftFoot",
        "foot_r": "RightFoot", "hand_l": "LeftHand", "hand_r": "RightHand"}


def test_role_help_covers_every_role():
    assert set(bones.ROLE_HELP) == set(REQUIRED_ROLES) | set(CM_ROLES)
    assert all(text and "\n" not in text for text in bones.ROLE_HELP.values())


def test_map_bones_reads_an_armature(make_rig):
    rig = make_rig()
    got = bones.map_bones(rig)
    assert got["hand_l"] == "LeftHand" and got["waist"] == "Hips" and got["knee_r"] == "RightLeg"
    with pytest.raises(BoneMappingError, match="'Rig'"):
        bones.map_bones(rig, overrides={"foot_l": "NoSuchBone"})
