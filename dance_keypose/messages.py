"""What the operators tell the user, in the panel's words.

The core and the adapter speak the command line's and the code's language (``tempo_min_bpm=10.0``,
``--tempo-hint 66``, ``waist=<bone name>``); :func:`panel_words` maps their messages at the operator's
edge onto the labels the panel shows (read from the registered properties, so a renamed label is
renamed here too), and :func:`run_message` makes the one message a run leaves in the status bar,
warnings included. Pure Python apart from reading the labels of ``Scene.dance_keypose``.
"""

from __future__ import annotations

import re

#: Core/CLI option name -> the ``Scene.dance_keypose`` property that shows it (its label is used).
OPTION_PROPERTIES = {
    "tempo_min_bpm": "tempo_min_bpm", "tempo_max_bpm": "tempo_max_bpm", "tempo_hint_bpm": "tempo_hint_bpm",
    "window_s": "window_s", "hop_s": "hop_s", "search_fraction": "search_fraction", "meter": "meter",
    "bands_hz": "bands", "sigma_s": "sigma_s", "min_speed_mps": "min_speed_mps", "max_speed_mps": "max_speed_mps",
    "foot_length_m": "foot_length_m", "window_fraction": "window_fraction",
    "coincidence_window_s": "coincidence_window_s", "min_components": "min_components",
    "cm_frame": "cm_frame", "thresholds": "thresholds", "beat_names": "beat_names", "beat_check": "beat_check",
    "mode": "mode",
}
#: Command-line advice -> the panel's way to do it.
CLI_ADVICE = (
    (re.compile(r"\(Adjust Beats: (Halve|Double), or --tempo-hint (\d+(?:\.\d+)?)\)"),
     r"(Correct Beats > \1, or a Tempo Hint of \2 BPM in Beat Tracking)"),
    (re.compile(r"\(Adjust Beats: shift by half the interval\)"), "(Correct Beats > Shift)"),
    (re.compile(r"--tempo-hint (\d+(?:\.\d+)?)"), r"a Tempo Hint of \1 BPM in Beat Tracking"),
    (re.compile(r"\b(?:KeyPoseParams|BeatParams|RunOptions)\."), ""),
    (re.compile(r"--beat-check none"), "Beat Check: Off"),
    (re.compile(r"--frame-range"), "Frame Range"),
    (re.compile(r"\(a new --vocabulary file\)"), "(a new Move Vocabulary file)"),
    (re.compile(r"\bthe move vocabulary('s)?\b"), r"the Move Vocabulary\1"),
    (re.compile(r"^beats file\b"), "Beats File"),
    (re.compile(r"\bbeat check: "), "Beat Check: "),
    (re.compile(r"\bset an override (\w+)=<bone name>"), "set_role_bone:\\1"),
    (re.compile(r"\boverride (\w+)=('[^']*')"), "override_role:\\1:\\2"),
    (re.compile(r"\bis a (empty|armature|image)\b"), r"is an \1"),
)
_ROLE_REF = re.compile(r"\brole '(\w+)'")


def labels() -> dict[str, str]:
    """Property identifier -> label, of the registered ``Scene.dance_keypose`` settings."""
    import bpy

    group = bpy.types.Scene.bl_rna.properties["dance_keypose"].fixed_type
    return {p.identifier: p.name for p in group.properties}


def _role_names() -> dict[str, str]:
    from .blender.bones import ROLE_NAMES

    return ROLE_NAMES


def panel_words(text: str) -> str:
    """``text`` (a core or adapter message) in the panel's words, starting with a capital letter."""
    names = labels()
    roles = _role_names()
    for pattern, repl in CLI_ADVICE:
        text = pattern.sub(repl, text)
    text = re.sub(r"set_role_bone:(\w+)", lambda m: f"choose the {roles.get(m[1], m[1])} bone in Bone Mapping",
                  text)
    text = re.sub(r"override_role:(\w+):('[^']*')",
                  lambda m: f"Bone Mapping's {roles.get(m[1], m[1])} bone {m[2]}", text)
    for option, prop in OPTION_PROPERTIES.items():
        label = names.get(prop, prop)
        text = re.sub(rf"\b{option}=", f"{label} ", text)
        if "_" in option:  # a bare "meter" or "mode" is a plain word too
            text = re.sub(rf"\b{option}\b(?!')", label, text)
    text = _ROLE_REF.sub(lambda m: f"the {roles[m[1]]}" if m[1] in roles else m[0], text)
    return text[:1].upper() + text[1:]


def _check_note(check: dict | None) -> tuple[str, set[str]]:
    """What the dancer's beat check did, for the summary, and the warnings it replaces."""
    if not check or not check.get("corrected"):
        return "", set()
    tempo = check.get("motion_tempo_bpm")
    moves = f": the dancer moves at {tempo:.1f} BPM" if tempo else ""
    replaced = {check.get("why") or ""}
    return f" ({check.get('correction')}{moves}; Beat Check: Off keeps the music's grid)", replaced


def run_message(result) -> tuple[str, str]:
    """The one message of a run (level, text): what it found, what the beat check did, and its warnings.

    Blender's status bar shows only an operator's last report, so everything the user must see is in
    this one line; the Info log keeps it whole and the Results panel lists the warnings again.
    """
    beats = result.beats
    check = None if beats is None else beats.check
    note, replaced = _check_note(check)
    tempo = f" at {beats.tempo_bpm:.1f} BPM" if beats is not None and beats.tempo_bpm else ""
    what = f"{0 if beats is None else beats.frames.size} beats{tempo}{note}"
    if getattr(result, "beats_reused", False):
        what += " (reused from the last run)"
    if result.armature:
        n = result.key_pose_frames().size
        what += f", {n} key pose{'' if n == 1 else 's'}"
    warnings = shown_warnings(result.warnings, replaced)
    if not warnings:
        return "INFO", f"Dance: {what}"
    return "WARNING", f"Dance: {what}. " + " · ".join(warnings)


def grid_message(result, *, now: str, was: str) -> tuple[str, str]:
    """The one message of a run on another kept grid (Use ...): which grid, which it replaced, then
    :func:`run_message`'s."""
    level, text = run_message(result)
    return level, f"Dance: now on {now} (was {was}): " + text.removeprefix("Dance: ")


def shown_warnings(warnings, replaced: set[str] = frozenset()) -> list[str]:
    """The warnings in the panel's words, without those a correction made moot (the beat check's advice
    to do what it already did, and its own "corrected" line, which the summary says)."""
    return [panel_words(w) for w in warnings
            if w not in replaced and not w.startswith("beat check: corrected the beat grid")]
