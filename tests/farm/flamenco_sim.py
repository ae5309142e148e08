"""What Flamenco 3.5-3.9 does around a job compiler, as read in its source, for the farm tests.

- :func:`addon_settings`: the settings the Blender add-on submits (``addon/flamenco/``:
  ``as_jobsettings`` sends every setting's property, its default when untouched;
  ``eval_hidden_settings_of_job`` evaluates hidden settings and linked ones, whose link button
  starts on; ``abspath`` resolves ``//`` against the .blend file and returns a ``Path``).
- :func:`two_way_at_submission`: the Manager replaces a string setting that *starts with* a two-way
  variable's value for the submitter's platform by ``{variable}...`` (``api_impl/varrepl.go``,
  ``config/variables.go``).
- :func:`dispatch`: when a worker gets a task, every string (or list of strings) parameter is
  expanded for the worker's platform; a value that held a two-way variable gets its separators
  converted.
- :func:`worker_argv`: the worker's ``blender-render`` command line (``worker/command_blender.go``):
  ``exe``, shlex-split ``exeArgs``, ``argsBefore``, ``blendfile`` (left out when empty from 3.5;
  refused when empty before), ``args``, no shell.
- :func:`worker_progress`: the lines it reads: ``^Time: [0-9:.]+`` and ``^skipping existing frame``
  are a step each (3.8+), ``^Saved: '(.*)'`` an output uploaded as the job's preview.
"""

from __future__ import annotations

import os
import re
import shlex
from pathlib import Path, PureWindowsPath
from types import SimpleNamespace

_TYPE_ZERO = {"string": "", "int32": 0, "float": 0.0, "bool": False}
_TIME = re.compile(r"^Time: ([0-9:.]+)")
_SKIPPED = re.compile(r"^skipping existing frame")
_SAVED = re.compile(r"^Saved: '(.*)'")

#: Flamenco's default ``blenderArgs`` (internal/manager/config/defaults.go).
DEFAULT_BLENDER_ARGS = "-b -y"


def addon_settings(job_type: dict, values: dict, *, blend_file: Path) -> dict:
    """The settings the add-on submits: ``values`` typed in, every other setting at its default."""
    props = {s["key"]: values.get(s["key"], s.get("default", _TYPE_ZERO[s["type"]])) for s in job_type["settings"]}
    settings = SimpleNamespace(**props)
    for s in job_type["settings"]:
        visible = s.get("visible", "visible") in ("visible", "submission")
        linked = s.get("evalInfo", {}).get("showLinkButton", False)
        if s.get("eval") and (not visible or linked) and s["key"] not in values:
            props[s["key"]] = addon_eval(s["eval"], settings, blend_file=blend_file)
        elif not visible and "default" in s:
            props[s["key"]] = s["default"]
    return props


def addon_eval(expression: str, settings, *, blend_file: Path):
    """A setting's ``eval`` as the add-on runs it: ``eval(expr, {}, locals)``."""

    def abspath(filepath) -> Path:  # job_types_propgroup.abspath: bpy.path.abspath, then absolute
        text = str(filepath)
        if text.startswith("//"):
            text = str(blend_file.parent / text[2:])
        return Path(os.path.abspath(text))

    local = {"bpy": None, "C": None, "jobname": "job", "Path": Path, "abspath": abspath,
             "last_n_dir_parts": None, "settings": settings}
    return eval(expression, {}, local)  # noqa: S307 - the job type's own expression, as Flamenco runs it


def _starts_with(value: str, prefix: str) -> bool:
    value, prefix = value.lower(), prefix.lower()
    return value.startswith(prefix) or value.replace("\\", "/").startswith(prefix.replace("\\", "/"))


def two_way_at_submission(settings: dict, two_way: dict[str, dict[str, str]], platform: str) -> dict:
    """``{var}`` for the submitter's platform's value at the start of every string setting."""
    out = dict(settings)
    for key, value in settings.items():
        if not isinstance(value, str):
            continue
        for name, per_platform in two_way.items():
            prefix = per_platform[platform]
            if _starts_with(value, prefix):
                value = "{" + name + "}" + value[len(prefix):]
        out[key] = value
    return out


def _expand(value: str, one_way: dict[str, str], two_way: dict[str, dict[str, str]], platform: str) -> str:
    for name, text in one_way.items():
        value = value.replace("{" + name + "}", text)
    is_path = False
    for name, per_platform in two_way.items():
        if "{" + name + "}" in value:
            value = value.replace("{" + name + "}", per_platform[platform])
            is_path = True
    if is_path:
        value = str(PureWindowsPath(value)) if platform == "windows" else value.replace("\\", "/")
    return value


def dispatch(command: dict, *, platform: str, one_way: dict[str, str],
             two_way: dict[str, dict[str, str]] | None = None) -> dict:
    """A command's parameters with the variables expanded for a worker of ``platform``."""
    two_way = two_way or {}
    params = {}
    for key, value in command["parameters"].items():
        if isinstance(value, str):
            params[key] = _expand(value, one_way, two_way, platform)
        elif isinstance(value, list) and all(isinstance(v, str) for v in value):
            params[key] = [_expand(v, one_way, two_way, platform) for v in value]
        else:
            params[key] = value
    return params


def worker_argv(params: dict, *, version: tuple[int, int] = (3, 9)) -> list[str]:
    """The worker's ``blender-render`` command line; raises ValueError where the worker refuses the task."""
    if not params.get("exe"):
        raise ValueError("missing 'exe' parameter")
    blendfile = params.get("blendfile")
    if not isinstance(blendfile, str) or (version < (3, 5) and not blendfile):
        raise ValueError("missing 'blendfile' parameter")
    argv = [params["exe"], *shlex.split(params.get("exeArgs", "")), *params["argsBefore"]]
    if blendfile or version < (3, 5):
        argv.append(blendfile)
    return [*argv, *params["args"]]


def worker_progress(output: str) -> tuple[int, list[str]]:
    """(steps, outputs) the worker reports from a command's output."""
    lines = output.splitlines()
    steps = sum(1 for line in lines if _TIME.match(line) or _SKIPPED.match(line))
    return steps, [m[1] for m in map(_SAVED.match, lines) if m]
