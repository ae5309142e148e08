"""Body role -> bone mapping for the common rig naming schemes.

Bone names are normalised (namespace and rig prefixes stripped, camel case and
digits split, side tokens recognised, any case) and the remaining *core* is
looked up in one synonym table per role. The table covers BVH/CMU
(``LeftHand``), Bandai Namco (``Hand_L``), Mixamo (``mixamorig:LeftHand``),
Rigify (``hand.L``, ``DEF-hand.L``, ``hand_ik.L``), Unreal (``hand_l``), SMPL
(``L_Wrist``, ``left_wrist``) and the generic ``.L/.R``, ``_l/_r``,
``Left/Right`` conventions. Deform bones beat control bones when both exist;
overrides always win.

A role's joint is the bone's HEAD: ``hand_l`` = the head of the left hand bone
(the wrist), ``hip_l`` = the head of the left thigh, ``knee_l`` = the head of
the shin, ``shoulder_l`` = the head of the upper arm, ``waist`` = the head of
the hips/pelvis bone.

The matching itself (:func:`map_bone_names`) works on plain names, so it is
testable without Blender; :func:`map_bones` reads them from an armature object.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Mapping

from ..core.errors import BoneMappingError
from ..core.params import CM_ROLES, REQUIRED_ROLES

#: One line per role: which joint it is and which bone's head gives it.
ROLE_HELP: dict[str, str] = {
    "waist": "waist / pelvis: head of the hips (pelvis) bone",
    "hip_l": "left hip joint: head of the left thigh (upper leg) bone",
    "hip_r": "right hip joint: head of the right thigh (upper leg) bone",
    "hand_l": "left wrist: head of the left hand bone",
    "hand_r": "right wrist: head of the right hand bone",
    "foot_l": "left ankle: head of the left foot bone",
    "foot_r": "right ankle: head of the right foot bone",
    "head": "head: head of the head bone (top of the neck)",
    "neck": "neck: head of the neck bone (base of the neck)",
    "chest": "chest: head of the chest (upper spine) bone",
    "shoulder_l": "left shoulder joint: head of the left upper arm bone",
    "shoulder_r": "right shoulder joint: head of the right upper arm bone",
    "elbow_l": "left elbow: head of the left forearm (lower arm) bone",
    "elbow_r": "right elbow: head of the right forearm (lower arm) bone",
    "knee_l": "left knee: head of the left shin (lower leg) bone",
    "knee_r": "right knee: head of the right shin (lower leg) bone",
    "toe_l": "left toe base: head of the left toe bone",
    "toe_r": "right toe base: head of the right toe bone",
}

#: What the panel calls each role ("Left Hip", not ``hip_l``).
ROLE_NAMES: dict[str, str] = {
    "waist": "Waist", "hip_l": "Left Hip", "hip_r": "Right Hip", "hand_l": "Left Hand", "hand_r": "Right Hand",
    "foot_l": "Left Foot", "foot_r": "Right Foot", "head": "Head", "neck": "Neck", "chest": "Chest",
    "shoulder_l": "Left Shoulder", "shoulder_r": "Right Shoulder", "elbow_l": "Left Elbow",
    "elbow_r": "Right Elbow", "knee_l": "Left Knee", "knee_r": "Right Knee", "toe_l": "Left Toe",
    "toe_r": "Right Toe",
}

#: Core name (tokens joined, lower case, digits without leading zeros) -> score, per role kind.
#: Higher wins; a bone must match one core exactly to be a candidate.
SYNONYMS: dict[str, dict[str, int]] = {
    "waist": {"hips": 10, "pelvis": 10, "hip": 9, "waist": 8, "spine": 2},
    "hip": {"upleg": 10, "upperleg": 10, "thigh": 10, "hip": 8, "femur": 7, "hipjoint": 3},
    "knee": {"leg": 8, "lowerleg": 10, "loleg": 9, "shin": 10, "calf": 10, "knee": 10,
             "tibia": 7, "crus": 6},
    # SMPL names the ankle 'L_Ankle' and the toe point 'L_Foot', the wrist 'L_Wrist' and the
    # knuckles 'L_Hand': 'ankle'/'wrist' outrank 'foot'/'hand', and 'foot' is a last-resort toe.
    "foot": {"foot": 10, "ankle": 11},
    "toe": {"toebase": 10, "toe": 10, "toes": 10, "ball": 9, "toe0": 5, "toe1": 4, "foot": 2},
    "hand": {"hand": 10, "wrist": 11, "palm": 6},
    "elbow": {"forearm": 10, "lowerarm": 10, "loarm": 9, "elbow": 10, "radius": 5},
    "shoulder": {"upperarm": 10, "uparm": 10, "arm": 8, "humerus": 7, "shoulder": 3},
    "neck": {"neck": 10, "neck1": 5},
    "head": {"head": 10, "skull": 6},
    "chest": {"chest": 10, "thorax": 8, "spine3": 7, "upperchest": 6, "spine2": 6,
              "spine1": 4},
}

#: role -> (kind, side) where side is "l", "r" or None (unsided).
ROLE_KIND: dict[str, tuple[str, str | None]] = {
    "waist": ("waist", None), "head": ("head", None), "neck": ("neck", None),
    "chest": ("chest", None),
    **{f"{k}_{s}": (kind, s) for s in ("l", "r") for k, kind in (
        ("hip", "hip"), ("hand", "hand"), ("foot", "foot"), ("shoulder", "shoulder"),
        ("elbow", "elbow"), ("knee", "knee"), ("toe", "toe"))},
}

_SIDE_TOKENS = {"l": "l", "left": "l", "r": "r", "right": "r", "lf": "l", "rt": "r"}
#: Tokens that mark a control or helper bone: removed from the core, cost points. A control bone
#: plays a required role only when nothing else can, and never an optional (centre of mass) one.
_CONTROL_TOKENS = {"ik", "fk", "ctrl", "ctl", "control", "con", "tweak", "target", "tgt", "pole",
                   "mch", "parent", "socket", "ref", "poser", "pivot", "master"}
#: Tokens that mark a deform bone (``Left_Hand_Def``): removed from the core, worth points.
_DEFORM_TOKENS = {"def", "deform"}
#: Score a candidate needs at least (a weak synonym with penalties is no candidate).
MIN_SCORE = 1
#: Rig-specific name heads rewritten before anything else: Mixamo exports with ``mixamorig:``,
#: ``mixamorig_`` or ``mixamorig1:``; VRoid's ``J_Bip_L_Hand`` keeps its side letter.
_HEAD_RES = ((re.compile(r"^mixamorig\d*[_:]", re.IGNORECASE), ""),
             (re.compile(r"^j_bip_c_", re.IGNORECASE), ""),
             (re.compile(r"^j_bip_([lr])_", re.IGNORECASE), r"\1_"))
#: Tokens that make a bone no candidate at all (twist/roll helpers, end sites, ...).
_EXCLUDE_TOKENS = {"twist", "roll", "end", "nub", "tip", "site", "helper", "corrective", "bend",
                   "jiggle", "share", "null", "effector", "dummy", "top"}
#: Rig prefixes (case-insensitive) stripped before tokenising, with their score change.
_PREFIXES = (("def-", 3), ("def_", 3), ("org-", 0), ("mch-", -4), ("ctrl-", -3), ("ctl-", -3),
             ("cc_base_", 0), ("m_avg_", 0), ("f_avg_", 0), ("bip01", 0), ("bip001", 0),
             ("b_", 0), ("j_", 0), ("jnt_", 0))
_TOKEN_RE = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")


def normalise_bone_name(name: str) -> tuple[str | None, str, int, bool]:
    """Split a bone name into side, core and penalties.

    Parameters
    ----------
    name : str
        A bone name such as ``"mixamorig:LeftUpLeg"`` or ``"DEF-thigh.L"``.

    Returns
    -------
    side : {"l", "r", None}
    core : str
        The remaining tokens joined in lower case, digits without leading zeros
        (``"upleg"``, ``"thigh"``, ``"spine2"``).
    bonus : int
        Score change from rig prefixes and control tokens (DEF- +3, MCH- -4, ``_ik`` -5, ...).
    excluded : bool
        True for twist/roll helpers and end sites, which never map.
    """
    side, core, bonus, excluded, _ = _parse(name)
    return side, core, bonus, excluded


def _parse(name: str) -> tuple[str | None, str, int, bool, bool]:
    """:func:`normalise_bone_name` plus whether the name marks a control/mechanism bone."""
    stem = name.strip()
    for pattern, repl in _HEAD_RES:
        stem = pattern.sub(repl, stem, count=1)
    stem = stem.rsplit(":", 1)[-1].strip()  # 'namespace:LeftHand' -> 'LeftHand'
    bonus = 0
    control = False
    lowered = stem.lower()
    for prefix, value in _PREFIXES:
        if lowered.startswith(prefix) and len(stem) > len(prefix):
            stem = stem[len(prefix):]
            bonus += value
            control = value < 0  # MCH-, CTRL-: mechanism and control bones
            break
    tokens = [t.lower() for t in _TOKEN_RE.findall(stem)]
    # 'lefthand', 'LEFTUPLEG': no case boundary, so peel a leading/trailing side word off
    for i in sorted({0, len(tokens) - 1}, reverse=True) if tokens else ():
        for word in ("left", "right"):
            tok = tokens[i]
            if tok != word and (tok.startswith(word) or tok.endswith(word)) and tok.isalpha():
                rest = tok[len(word):] if tok.startswith(word) else tok[:-len(word)]
                tokens[i:i + 1] = [word, rest] if tok.startswith(word) else [rest, word]
                break
    side = None
    core: list[str] = []
    excluded = False
    # 'Hand_L_Def', 'hand_L_IK': a side letter before trailing marker tokens still ends the name
    markers = _DEFORM_TOKENS | _CONTROL_TOKENS
    last = max([i for i, tok in enumerate(tokens) if tok not in markers], default=len(tokens) - 1)
    for i, tok in enumerate(tokens):
        if tok in _SIDE_TOKENS and side is None and (i in (0, last, len(tokens) - 1) or tok in ("left", "right")
                                                     or (i + 1 < len(tokens) and tokens[i + 1].isdigit())):
            side = _SIDE_TOKENS[tok]
        elif tok in _CONTROL_TOKENS:
            bonus -= 5
            control = True
        elif tok in _DEFORM_TOKENS:
            bonus += 3
        elif tok in _EXCLUDE_TOKENS:
            excluded = True
        elif tok.isdigit():
            core.append(str(int(tok)))
        else:
            core.append(tok)
    return side, "".join(core), bonus, excluded, control


def _is_def(name: str) -> bool:
    return name.rsplit(":", 1)[-1].lower().startswith(("def-", "def_"))


def _candidates(role: str, names: Iterable[str], deform: Mapping[str, bool],
                taken: Iterable[str] = ()) -> list[tuple[int, str]]:
    """(score, name) of the bones that can play ``role``, best first.

    Control bones (``foot_ik.L``, ``knee_pole.L``, ``MCH-...``) sit elsewhere than the joint:
    they are candidates only for a required role that no other bone can play.
    """
    kind, want_side = ROLE_KIND[role]
    table = SYNONYMS[kind]
    taken = set(taken)
    out, controls = [], []
    for name in names:
        if name in taken:
            continue
        side, core, bonus, excluded, control = _parse(name)
        if excluded or side != want_side or core not in table:
            continue
        score = table[core] + bonus + (1 if deform.get(name, True) else 0)
        if score >= MIN_SCORE:
            (controls if control else out).append((score, name))
    if not out and role in REQUIRED_ROLES:
        out = controls
    # A generated Rigify rig: when DEF- bones can play the role, only they do (the controls
    # 'hips', 'hand_ik.L', ... sit elsewhere than the joint).
    if any(_is_def(n) for _, n in out):
        out = [(s, n) for s, n in out if _is_def(n)]
    out.sort(key=lambda sn: (-sn[0], len(sn[1]), sn[1]))
    return out


def likely_bones(role: str, names: Iterable[str], *, limit: int = 6) -> list[str]:
    """Bone names that look closest to a role, for error messages."""
    names = list(names)
    kind, want_side = ROLE_KIND.get(role, (role, None))
    keys = list(SYNONYMS.get(kind, {role: 1}))
    scored = []
    for name in names:
        side, core, _, _ = normalise_bone_name(name)
        ratio = max(difflib.SequenceMatcher(None, core, k).ratio() for k in keys)
        ratio += 0.3 if side == want_side else 0.0
        scored.append((ratio, name))
    scored.sort(key=lambda rn: -rn[0])
    return [n for _, n in scored[:limit]]


def map_bone_names(names: Iterable[str], *, deform: Mapping[str, bool] | None = None,
                   overrides: Mapping[str, str] | None = None,
                   armature_name: str = "armature") -> dict[str, str]:
    """Map body roles to bone names.

    Parameters
    ----------
    names : iterable of str
        Every bone name of the armature.
    deform : mapping str -> bool, optional
        ``Bone.use_deform`` per name; deform bones win ties against control bones.
    overrides : mapping role -> bone name, optional
        Always used as given (after checking the role and the bone exist).
    armature_name : str
        Named in error messages.

    Returns
    -------
    dict role -> bone name
        Every role of ``REQUIRED_ROLES``, and each of ``CM_ROLES`` that was found.

    Raises
    ------
    BoneMappingError
        A required role cannot be mapped (the message lists the likely bones), an
        override names an unknown role or a bone that does not exist.
    """
    names = list(names)
    deform = dict(deform or {})
    overrides = dict(overrides or {})
    present = set(names)
    for role, bone in overrides.items():
        if role not in ROLE_KIND:
            raise BoneMappingError(
                f"unknown body role {role!r} in the bone overrides; roles are: "
                f"{', '.join(REQUIRED_ROLES + CM_ROLES)}")
        if bone not in present:
            close = difflib.get_close_matches(bone, names, n=5, cutoff=0.4)
            raise BoneMappingError(
                f"override {role}={bone!r}: armature {armature_name!r} has no bone {bone!r}"
                + (f"; did you mean: {', '.join(close)}" if close else ""))
    mapping = _mapped(names, deform, overrides)
    for role in REQUIRED_ROLES:
        if role not in mapping:
            raise BoneMappingError(
                f"cannot map role {role!r} ({ROLE_HELP[role]}) on armature {armature_name!r}; "
                f"likely bones: {', '.join(likely_bones(role, names)) or '(the armature has no bones)'}; "
                f"set an override {role}=<bone name>")
    return mapping


def _mapped(names: list[str], deform: Mapping[str, bool], overrides: Mapping[str, str]) -> dict[str, str]:
    """Role -> bone for every role that an override or the synonyms give (in role order: a bone taken by
    an earlier role is not offered to a later one)."""
    mapping: dict[str, str] = {}
    for role in tuple(REQUIRED_ROLES) + tuple(CM_ROLES):
        if role in overrides:
            mapping[role] = overrides[role]
            continue
        found = _candidates(role, names, deform, taken=mapping.values())
        if found:
            mapping[role] = found[0][1]
    return mapping


def map_bones(armature_obj, overrides: Mapping[str, str] | None = None) -> dict[str, str]:
    """Map body roles to the bones of an armature object.

    Parameters
    ----------
    armature_obj : bpy.types.Object
        An object of type ``'ARMATURE'``.
    overrides : mapping role -> bone name, optional

    Returns
    -------
    dict role -> bone name
        See :func:`map_bone_names`.
    """
    bones = armature_obj.data.bones
    names = [b.name for b in bones]
    deform = {b.name: bool(b.use_deform) for b in bones}
    return map_bone_names(names, deform=deform, overrides=overrides, armature_name=armature_obj.name)


def preview_bones(armature_obj, overrides: Mapping[str, str] | None = None) -> dict[str, str]:
    """What :func:`map_bones` would map, for the panel before a run: never raises.

    Returns
    -------
    dict role -> bone name
        The roles that can be mapped (an override naming a missing bone is left out; a required
        role that cannot be mapped is missing).
    """
    bones = armature_obj.data.bones
    names = [b.name for b in bones]
    present = set(names)
    given = {r: b for r, b in (overrides or {}).items() if r in ROLE_KIND and b in present}
    return _mapped(names, {b.name: bool(b.use_deform) for b in bones}, given)
