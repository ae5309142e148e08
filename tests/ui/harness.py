"""A headless UI harness: every Dance panel drawn with a recording stand-in layout, as text.

The bpy module has no screen, so :class:`Recorder` stands in for ``Panel.layout``: it records the
containers, labels, properties (with the RNA's label, tooltip, value and enum items), operator buttons
(label, tooltip, poll and the poll's message) and the key-pose list (drawn through the real
``UIList.draw_item``). :func:`draw_state` draws every panel of the 3D View's set plus the Timeline
header in one scene state; :data:`STATES` builds the six states the docs show. ``make ui-trees``
(``python -m tests.ui.harness``) writes ``docs/ui/<state>.txt``; ``tests/ui/test_ui_trees.py`` checks
that the files match what the code draws today.
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path
from types import SimpleNamespace

import bpy

ROOT = Path(__file__).resolve().parents[2]
TREES = ROOT / "docs" / "ui"
SAMPLE = ROOT / "sample_scenes" / "aizu_clean.blend"


class Recorder:
    """A stand-in for ``bpy.types.UILayout`` that records what a panel draws as an indented tree."""

    def __init__(self, lines: list[str], depth: int = 0, *, props: list | None = None):
        self.lines, self.depth = lines, depth
        self.props = [] if props is None else props  # (struct, identifier, RNA property) of every drawn setting
        self.use_property_split = self.use_property_decorate = False
        self.active = self.enabled = self.alert = True
        self.operator_calls: list[tuple[str, dict]] = []

    def _say(self, text: str) -> None:
        self.lines.append("  " * self.depth + text)

    def _child(self, kind: str, **kwargs) -> Recorder:
        extra = " ".join(f"{k}={v!r}" for k, v in kwargs.items() if v not in (None, False, ""))
        self._say(f"[{kind}{' ' + extra if extra else ''}]")
        child = Recorder(self.lines, self.depth + 1, props=self.props)
        child.operator_calls = self.operator_calls
        return child

    def __setattr__(self, name, value):
        if name == "active" and value is False and hasattr(self, "lines"):
            self._say("(inactive)")
        object.__setattr__(self, name, value)

    def row(self, align=False, heading="", **kwargs):
        return self._child("row", heading=heading)

    def column(self, align=False, heading="", **kwargs):
        return self._child("column", heading=heading)

    def box(self):
        return self._child("box")

    def grid_flow(self, columns=0, **kwargs):
        return self._child("grid", columns=columns)

    def split(self, **kwargs):
        return self._child("split")

    def separator(self, **kwargs):
        self._say("---")

    def label(self, text="", icon="NONE", **kwargs):
        self._say(f'label "{text}"' + (f"  ({icon})" if icon != "NONE" else ""))

    def _prop_line(self, kind: str, data, name: str, text, extra: str = "") -> None:
        rna = data.bl_rna.properties[name]
        self.props.append((data.bl_rna.identifier, name, rna))
        shown = rna.name if text is None else text
        value = getattr(data, name)
        if rna.type == "POINTER":
            value = getattr(value, "name", None) or ""
        elif rna.type == "FLOAT":
            value = round(float(value), 4)
        elif rna.type == "ENUM" and not rna.is_enum_flag:
            value = rna.enum_items[value].name if value in rna.enum_items else value
        self._say(f'{kind} "{shown}" = {value!r}{extra}')
        self._say(f'    tooltip: "{rna.description}"')
        if rna.type == "ENUM":
            for item in rna.enum_items:
                self._say(f'    item {item.identifier!r} "{item.name}": "{item.description}"')

    def prop(self, data, name, text=None, expand=False, **kwargs):
        self._prop_line("prop", data, name, text, "  [expanded]" if expand else "")

    def prop_search(self, data, name, search_data, search_prop, text=None, **kwargs):
        n = len(getattr(search_data, search_prop))
        self._prop_line("prop_search", data, name, text, f"  (search over {n})")

    def operator(self, idname, text=None, icon="NONE", **kwargs):
        module, op = idname.split(".")
        fn = getattr(getattr(bpy.ops, module), op)
        rna = fn.get_rna_type()
        props = SimpleNamespace()
        self.operator_calls.append((idname, vars(props)))  # the dict fills in as the draw code sets them
        lines, indent = self.lines, "  " * self.depth
        lines.append(None)  # filled in by _flush(), once the draw code has set the button's properties
        at = len(lines) - 1

        def emit(properties):
            enabled = fn.poll()
            label = rna.name if text is None else text
            given = "".join(f" {k}={v!r}" for k, v in sorted(vars(properties).items()))
            out = [f'button "{label}" -> {idname}{given} [{"enabled" if enabled else "DISABLED"}]']
            cls = getattr(bpy.types, rna.identifier, None)
            tip = rna.description
            if cls is not None and callable(getattr(cls, "description", None)):
                tip = cls.description(bpy.context, _Props(rna, vars(properties)))
            out.append(f'    tooltip: "{tip}"')
            if not enabled:
                out.append(f'    disabled because: "{_poll_message(fn)}"')
            lines[at] = "\n".join(indent + line for line in out)

        _PENDING.append((emit, props))
        return props

    def template_list(self, list_type, list_id, data, prop, active_data, active_prop, rows=5, **kwargs):
        items = getattr(data, prop)
        self._say(f"list {list_type} over {prop} ({len(items)} items, {rows} rows shown)")
        ui_list = getattr(bpy.types, list_type)
        child = Recorder(self.lines, self.depth + 1, props=self.props)
        for index, item in enumerate(list(items)[:rows]):
            ui_list.draw_item(None, bpy.context, child, data, item, 0, active_data, active_prop, index)

    def popover(self, panel, text="", icon="NONE", **kwargs):
        self._say(f'popover {panel} "{text}"')


class _Props:
    """The operator properties a button sets, with the RNA defaults for the others."""

    def __init__(self, rna, given):
        self._rna, self._given = rna, given

    def __getattr__(self, name):
        if name in self._given:
            return self._given[name]
        return self._rna.properties[name].default


#: Buttons drawn but not yet emitted: their properties are set after ``operator()`` returns.
_PENDING: list = []


def flush() -> None:
    """Write out the buttons drawn so far (their properties are set after ``operator()`` returns)."""
    while _PENDING:
        emit, props = _PENDING.pop(0)
        emit(props)


def _poll_message(fn) -> str:
    try:
        fn()
    except RuntimeError as err:
        text = str(err).strip()
        return text.split(".poll() ", 1)[-1] if ".poll() " in text else text
    return "(no message)"


def panel_classes(space: str = "VIEW_3D") -> list:
    from dance_keypose import panels

    return [c for c in panels.CLASSES if getattr(c, "bl_space_type", "") == space]


@contextlib.contextmanager
def ui_context(active=None):
    """A window/screen/area override (operators' poll and Show Curves need them in the bpy module)."""
    window = bpy.context.window_manager.windows[0]
    area = next(a for a in window.screen.areas if a.type == "VIEW_3D")
    kwargs = {"window": window, "screen": window.screen, "area": area}
    if active is not None:
        kwargs.update(active_object=active, object=active)
    with bpy.context.temp_override(**kwargs):
        yield


def draw_state(title: str, *, props: list | None = None) -> str:
    """Every panel of the 3D View's set and the Timeline header, drawn in the current scene, as text."""
    from dance_keypose import panels

    scene = bpy.context.scene
    objects = ", ".join(f"{o.name} ({o.type.lower()})" for o in scene.objects) or "none"
    lines = [f"# {title}", f"(scene {scene.name!r}; objects: {objects}; markers: {len(scene.timeline_markers)})", ""]
    with ui_context(bpy.context.view_layer.objects.active):
        for cls in panel_classes():
            parent = getattr(cls, "bl_parent_id", "")
            where = f"sub-panel, {'closed' if 'DEFAULT_CLOSED' in getattr(cls, 'bl_options', set()) else 'open'}" \
                if parent else "main panel, tab Dance"
            lines.append(f'== Panel "{cls.bl_label}" ({where}) ==')
            rec = Recorder(lines, 1, props=props)
            cls.draw(SimpleNamespace(layout=rec), bpy.context)
            flush()
            lines.append("")
        lines.append("== Timeline header ==")
        context = SimpleNamespace(scene=scene, space_data=SimpleNamespace(mode="TIMELINE"))
        panels.draw_timeline_header(SimpleNamespace(layout=Recorder(lines, 1)), context)
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- the six states


def _open_sample() -> None:
    bpy.ops.wm.open_mainfile(filepath=str(SAMPLE), load_ui=False)


def _run(op, **kwargs) -> None:
    with ui_context(bpy.context.view_layer.objects.active):
        result = op(**kwargs)
    assert result == {"FINISHED"}, result


def state_fresh() -> None:
    _open_sample()


def state_after_detect() -> None:
    _open_sample()
    _run(bpy.ops.dance_keypose.detect_key_poses)


def state_moves_with_clips() -> None:
    _open_sample()
    s = bpy.context.scene.dance_keypose
    s.mode, s.write_clips = "moves", True
    _run(bpy.ops.dance_keypose.detect_key_poses)


def state_other_grid() -> None:
    _open_sample()
    _run(bpy.ops.dance_keypose.detect_key_poses)
    doubled = next(i for i, g in enumerate(bpy.context.scene.dance_keypose.grids) if g.how == "doubled")
    _run(bpy.ops.dance_keypose.use_grid, index=doubled)


def state_no_armature() -> None:
    _open_sample()
    for obj in [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]:
        bpy.data.objects.remove(obj)


def state_factory() -> None:
    bpy.ops.wm.read_homefile(use_factory_startup=True)


#: name -> (title, how to build it)
STATES = {
    "fresh": ("A fresh scene: sample_scenes/aizu_clean.blend as opened", state_fresh),
    "after_detect": ("After Detect Key Poses on aizu_clean", state_after_detect),
    "moves_clips": ("Mode Moves with Segments as Clips, after Detect Key Poses", state_moves_with_clips),
    "other_grid": ("After Detect Key Poses, then Use on the grid of twice the tempo", state_other_grid),
    "no_armature": ("No armature: aizu_clean with its dancer deleted", state_no_armature),
    "factory": ("Blender's factory startup scene (cube, light, camera)", state_factory),
}


@contextlib.contextmanager
def registered():
    import dance_keypose

    dance_keypose.register()
    try:
        yield
    finally:
        dance_keypose.unregister()


def tree(name: str, *, props: list | None = None) -> str:
    """The text of state ``name`` (the add-on must be registered)."""
    title, build = STATES[name]
    build()
    return draw_state(title, props=props)


def main(argv: list[str]) -> int:
    """``python -m tests.ui.harness [--check]``: write (or compare) docs/ui/<state>.txt."""
    check = "--check" in argv
    TREES.mkdir(parents=True, exist_ok=True)
    stale = []
    with registered():
        for name in STATES:
            text = tree(name)
            path = TREES / f"{name}.txt"
            if check:
                if not path.exists() or path.read_text(encoding="utf-8") != text:
                    stale.append(path.name)
            else:
                path.write_text(text, encoding="utf-8")
                print(f"wrote {path.relative_to(ROOT)}")
    if stale:
        print(f"stale: {', '.join(stale)} (run make ui-trees)")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
