"""Lint over the registered RNA: Title Case names, a tooltip on every drawn setting, enum item and operator
property, no tooltip ending in '.', no paper jargon, and every operator under ``dance_keypose.*``."""

from __future__ import annotations

import re

import bpy
import pytest

from tests.ui import harness

#: Words Title Case leaves in lower case (MLA, as Blender's own labels: "Frame Range", "Beats per Bar").
SMALL_WORDS = {"a", "an", "the", "and", "or", "of", "per", "as", "at", "by", "for", "from", "in", "on", "to",
               "with"}
#: Paper and code jargon an animator should never read in a tooltip.
JARGON = re.compile(r"§|\beq\. ?\(?\d|\bCM\b|\bSTFT\b|novelty|self-similarity|\b[a-z]+_[a-z_]+=")


def title_case_problems(name: str) -> list[str]:
    """Words of ``name`` that break Title Case (units in parentheses and numbers are left alone)."""
    words = re.sub(r"\([^)]*\)", "", name).split()
    bad = []
    for i, word in enumerate(words):
        first = word.lstrip("+-×")[:1]
        if not first.isalpha() or word.isupper():
            continue
        if first.islower() and (i == 0 or word not in SMALL_WORDS):
            bad.append(word)
    return bad


def test_the_title_case_rule():
    assert title_case_problems("Beats per Bar") == [] and title_case_problems("Tempo Min (BPM)") == []
    assert title_case_problems("Sound strip") == ["strip"] and title_case_problems("of Bars") == ["of"]


def _drawn_settings() -> dict[str, object]:
    """``"Struct.property"`` -> RNA property of every setting a panel draws, over the six states of the harness."""
    props: list = []
    for name in harness.STATES:
        harness.tree(name, props=props)
    return {f"{struct}.{prop}": rna for struct, prop, rna in props}


def _operators():
    from dance_keypose import grid_operator, operators

    return operators.CLASSES + grid_operator.CLASSES


def _problems(owner: str, rna) -> list[str]:
    out = [f"{owner}: {rna.name!r} is not Title Case ({w})" for w in title_case_problems(rna.name)]
    desc = rna.description
    if not desc:
        out.append(f"{owner}: no tooltip")
    elif desc.rstrip().endswith(".") or "\n" in desc:
        out.append(f"{owner}: tooltip ends in '.' or spans lines: {desc!r}")
    if JARGON.search(desc or ""):
        out.append(f"{owner}: jargon in {desc!r}")
    for item in getattr(rna, "enum_items", ()) if rna.type == "ENUM" else ():
        out += [f"{owner} item {item.identifier}: {item.name!r} ({w})" for w in title_case_problems(item.name)]
        if not item.description or item.description.endswith(".") or JARGON.search(item.description):
            out.append(f"{owner} item {item.identifier}: tooltip {item.description!r}")
    return out


def test_every_drawn_setting_has_a_title_case_name_and_a_tooltip(registered):
    drawn = _drawn_settings()
    assert len(drawn) >= 45, "the harness drew too few settings"  # 31 settings and 18 bone roles today
    problems = []
    for owner, rna in sorted(drawn.items()):
        problems += _problems(owner, rna)
    assert not problems, "\n".join(problems)


def test_every_setting_is_named_in_title_case(registered):
    from dance_keypose.blender import properties

    problems = []
    for cls in properties.CLASSES:
        for rna in cls.bl_rna.properties:
            if rna.identifier != "rna_type":
                problems += [f"{cls.__name__}.{rna.identifier}: {rna.name!r}" for _ in title_case_problems(rna.name)]
    assert not problems, problems


def test_every_operator_is_ours_by_name_with_a_tooltip_and_described_properties(registered):
    ops = _operators()
    assert len(ops) == 9
    problems = []
    for cls in ops:
        assert cls.bl_idname.startswith("dance_keypose."), cls.bl_idname
        module, name = cls.bl_idname.split(".")
        rna = getattr(getattr(bpy.ops, module), name).get_rna_type()
        problems += [f"{cls.bl_idname}: label {rna.name!r} ({w})" for w in title_case_problems(rna.name)]
        if not rna.description or rna.description.endswith(".") or "\n" in rna.description:
            problems.append(f"{cls.bl_idname}: tooltip {rna.description!r}")
        for prop in rna.properties:
            if prop.identifier != "rna_type":
                problems += _problems(f"{cls.bl_idname}.{prop.identifier}", prop)
    assert not problems, "\n".join(problems)
    assert not [n for n in dir(bpy.ops) if n == "dance" and dir(getattr(bpy.ops, n))]  # nothing left in dance.*


def test_every_button_that_carries_its_argument_says_what_it_does(registered, fresh_blend):
    """Each Correct Beats button has a tooltip of its own (Downbeat Here is not Adjust Beats' tooltip)."""
    props: list = []
    text = harness.tree("after_detect", props=props)
    tips = re.findall(r'button "([^"]+)" -> dance_keypose\.adjust_beats.*\n\s+tooltip: "([^"]+)"', text)
    assert [b for b, _ in tips] == ["Halve", "Double", "-10 ms", "+10 ms", "Downbeat Here"]
    assert len({t for _, t in tips}) == 5, tips
    assert dict(tips)["-10 ms"].startswith("Move every beat by -10 ms")


@pytest.mark.parametrize("struct", ["DanceKeyposeSettings", "DanceKeyposeBones"])
def test_no_setting_shows_a_role_or_option_identifier(struct, registered):
    from dance_keypose.blender import properties

    rna = getattr(properties, struct).bl_rna
    shown = [p.name for p in rna.properties if p.identifier != "rna_type"]
    assert not [n for n in shown if re.search(r"\b[a-z]+_[a-z]+\b", n)], shown
