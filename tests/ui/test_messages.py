"""Every message the operators can show speaks the panel's words: field names as the panel labels them,
units, no command-line flags or code identifiers; and a run leaves one message in the status bar that
carries its warnings (Blender shows only an operator's last report)."""

from __future__ import annotations

import re

import bpy
import pytest

from tests.ui.harness import ui_context

#: Identifiers of the code that must never reach the user: option and field names, role ids.
UNITS = r"(?:s|m|m/s|BPM|Hz|ms)"


def _identifiers() -> set[str]:
    import dataclasses

    from dance_keypose.core.params import ALL_ROLES, BeatParams, KeyPoseParams
    from dance_keypose.run_options import RunOptions

    names = {f.name for cls in (BeatParams, KeyPoseParams, RunOptions) for f in dataclasses.fields(cls)}
    return {n for n in names | set(ALL_ROLES) if "_" in n}


def _drawn_labels() -> set[str]:
    from tests.ui import harness

    props: list = []
    harness.tree("after_detect", props=props)
    return {rna.name for _, _, rna in props}


def problems(message: str, labels: set[str]) -> list[str]:
    """How ``message`` fails to speak the panel's words."""
    out = []
    if not message[:1].isupper():
        out.append("starts in lower case")
    if re.search(r"(?<![\w-])--[a-z]", message):
        out.append("names a command-line flag")
    if re.search(r"\b[a-z]+(?:_[a-z]+)+=", message) or re.search(r"\w+Params\.", message):
        out.append("names a code identifier")
    words = set(re.findall(r"\b[a-z]+(?:_[a-z]+)+\b", message))
    out += [f"names {w!r}" for w in sorted(words & _identifiers())]
    for field in re.findall(rf"((?:[A-Z][a-z]+ )*[A-Z][a-z]+ \({UNITS}\))", message):
        if field not in labels:
            out.append(f"{field!r} is no label of the panel")
    return out


def test_the_mapping_from_the_cores_words(registered):
    from dance_keypose.messages import panel_words

    cases = {
        "tempo_min_bpm=10.0 is outside 20-400 BPM": "Tempo Min (BPM) 10.0 is outside 20-400 BPM",
        "hop_s=0.5 is longer than window_s=0.032": "Hop (s) 0.5 is longer than Window (s) 0.032",
        "meter=1 must be a whole number of beats per bar, 2 to 12":
            "Beats per Bar 1 must be a whole number of beats per bar, 2 to 12",
        "cannot map role 'waist' (pelvis) on armature 'A'; likely bones: x; set an override waist=<bone name>":
            "Cannot map the Waist (pelvis) on armature 'A'; likely bones: x; choose the Waist bone in Bone Mapping",
        "the music's beats (131.6 BPM) against the dancer's (65.8 BPM): ratio 1/2; halve the tempo "
        "(Adjust Beats: Halve, or --tempo-hint 66)":
            "The music's beats (131.6 BPM) against the dancer's (65.8 BPM): ratio 1/2; halve the tempo "
            "(Correct Beats > Halve, or a Tempo Hint of 66 BPM in Beat Tracking)",
        "object 'dkp_analysis' is a empty, not an armature": "Object 'dkp_analysis' is an empty, not an armature",
    }
    labels = _drawn_labels()
    for core, panel in cases.items():
        assert panel_words(core) == panel
        assert not problems(panel, labels), (panel, problems(panel, labels))
        assert problems(core, labels), core  # the check would have caught the core's words


def _reports(capfd, call) -> list[str]:
    """What Blender reported around ``call`` (the bpy module prints each report; an ERROR also raises)."""
    capfd.readouterr()
    try:
        call()
    except RuntimeError as err:
        text = str(err).strip()
        return [text.split(".poll() ", 1)[-1] if ".poll() " in text else re.sub(r"^Error: ", "", text)]
    out = capfd.readouterr().out
    return [m[1] for m in re.finditer(r"^(?:Info|Warning|Error): (.*)$", out, re.M)]


def _set(**values):
    def change(scene):
        for k, v in values.items():
            setattr(scene.dance_keypose, k, v)
    return change


#: name -> (change to the scene, operator): the runs whose messages are checked.
RUNS = {
    "tempo inverted": (_set(tempo_min_bpm=200.0, tempo_max_bpm=100.0), "detect_key_poses"),
    "hop longer than window": (_set(hop_s=0.05, window_s=0.01), "detect_beats"),
    "bad bands": (_set(bands="abc"), "detect_beats"),
    "missing beats file": (_set(beat_source="file", beat_file="/nonexistent/beats.txt"), "detect_key_poses"),
    "absurd thresholds": (_set(thresholds="absolute", min_speed_mps=3.0, max_speed_mps=0.5), "detect_key_poses"),
    "frame range outside": (_set(use_frame_range=True, frame_range_start=5000, frame_range_end=9000),
                            "detect_key_poses"),
    "frame range beyond": (_set(use_frame_range=True, frame_range_start=300, frame_range_end=9000),
                           "detect_key_poses"),
    "override missing": (lambda scene: setattr(scene.dance_keypose.bones, "hand_l", "Nope"), "detect_key_poses"),
    "a good run": (lambda scene: None, "detect_key_poses"),
    "adjust": (lambda scene: None, "adjust_beats"),
    "jump out of range": (lambda scene: None, "jump_to_key_pose"),
    "clear": (lambda scene: None, "clear_results"),
    "follow music": (lambda scene: _move_music(scene, 12), "follow_music"),
}


def _move_music(scene, frames: int) -> None:
    from dance_keypose.blender.read import find_sound_strip

    strip = find_sound_strip(scene)
    name = "content_start" if hasattr(strip, "content_start") else "frame_start"
    setattr(strip, name, getattr(strip, name) + frames)


@pytest.mark.parametrize("name", list(RUNS))
def test_every_message_speaks_the_panels_words(name, registered, synth_dancer_scene, capfd):
    ss = synth_dancer_scene
    change, op_name = RUNS[name]
    if op_name in ("adjust_beats", "jump_to_key_pose", "clear_results", "follow_music"):
        with ui_context(ss.armature):
            bpy.ops.dance_keypose.detect_key_poses()
    change(ss.scene)
    op = getattr(bpy.ops.dance_keypose, op_name)
    kwargs = {"index": 99} if op_name == "jump_to_key_pose" else {"tempo": "halve"} if op_name == "adjust_beats" else {}
    with ui_context(ss.armature):
        messages = _reports(capfd, lambda: op(**kwargs))
    assert len(messages) == 1, messages  # one message per run: the status bar shows only the last
    labels = _drawn_labels()
    assert not problems(messages[0], labels), (messages[0], problems(messages[0], labels))


def test_every_poll_message_speaks_the_panels_words(registered, fresh_blend):
    from dance_keypose import operators

    labels = _drawn_labels()
    bpy.ops.wm.read_homefile(use_factory_startup=True)
    with ui_context():
        for cls in operators.CLASSES:
            module, name = cls.bl_idname.split(".")
            op = getattr(getattr(bpy.ops, module), name)
            assert not op.poll(), cls.bl_idname  # nothing to do in the factory scene
            with pytest.raises(RuntimeError) as err:
                op()
            message = str(err.value).split(".poll() ", 1)[-1]
            assert not problems(message, labels), (message, problems(message, labels))


@pytest.mark.parametrize("synth_dancer_scene", [{"name": "offbeat", "n_beats": 40}], indirect=True)
def test_a_corrected_grid_is_said_once_with_the_reason_and_no_contradicting_advice(registered, synth_dancer_scene,
                                                                                    capfd):
    ss = synth_dancer_scene
    with ui_context(ss.armature):
        messages = _reports(capfd, lambda: bpy.ops.dance_keypose.detect_key_poses())
    assert len(messages) == 1, messages
    message = messages[0]
    check = __import__("json").loads(ss.scene.dance_keypose.report_json)["beat_check"]
    assert check["corrected"] and check["correction"] == "shifted by half a beat"
    want = (f"Dance: {ss.scene.dance_keypose.n_beats} beats at {ss.scene.dance_keypose.tempo_bpm:.1f} BPM "
            f"(shifted by half a beat: the dancer moves at {check['motion_tempo_bpm']:.1f} BPM; Beat Check: Off "
            f"keeps the music's grid), {len(ss.scene.dance_keypose.key_poses)} key poses")
    assert message.startswith(want), message
    assert "Correct Beats > Shift" not in message and "shift by half" not in message  # not the advice to do it again
