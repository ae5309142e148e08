"""The job type compiled under node (``flamenco_stub.js``) and its tasks run as a worker would.

A job reaches ``compileJob`` in one of two ways, and the tests run both: as the Blender add-on
submits it (every setting, the untouched ones at their defaults, the take count evaluated) and as a
bare REST API submission (only the settings its caller gives; the Manager fills nothing in).
"""

from __future__ import annotations

import functools
import json
import shutil
import subprocess
import sys
from pathlib import Path

from tests.conftest import ROOT
from tests.farm import flamenco_sim as sim

JOB_TYPE_JS = ROOT / "farm" / "flamenco" / "dance_keypose.js"
STUB = Path(__file__).with_name("flamenco_stub.js")
STANDIN = Path(__file__).with_name("blender_standin.py")
NODE = shutil.which("node")
SUBMISSIONS = ("addon", "api")


def compile_script(script: Path, settings: dict, *, ok: bool = True) -> dict:
    run = subprocess.run([NODE, str(STUB), str(script), json.dumps(settings)],
                         capture_output=True, text=True, timeout=60)
    assert (run.returncode == 0) == ok, run.stdout + run.stderr
    return json.loads(run.stdout)


@functools.cache
def _job_type_json() -> str:
    return json.dumps(compile_script(JOB_TYPE_JS, {"manifest": "/m.txt", "out_dir": "/out", "n_takes": 1})["job_type"])


def job_type() -> dict:
    """JOB_TYPE as the Manager exports it (compiled once with settings it accepts)."""
    return json.loads(_job_type_json())


def settings_for(submission: str, values: dict, *, blend_file: Path = Path("/studio/submit.blend")) -> dict:
    """What reaches ``compileJob``: the add-on's full set, or the API caller's ``values`` as they are."""
    if submission == "api":
        return dict(values)
    return sim.addon_settings(job_type(), values, blend_file=blend_file)


def compile_job(values: dict, *, submission: str = "api", ok: bool = True, **kwargs) -> dict:
    return compile_script(JOB_TYPE_JS, settings_for(submission, values, **kwargs), ok=ok)


def command(task: dict) -> dict:
    (cmd,) = task["commands"]
    assert cmd["name"] == "blender-render"
    return cmd


def argv_on_worker(task: dict, *, platform: str = "linux", blender: str = "{blender}",
                   blender_args: str = sim.DEFAULT_BLENDER_ARGS, two_way=None, version=(3, 9)) -> list[str]:
    """The task's command line on a worker: variables expanded, then the worker's argument order."""
    params = sim.dispatch(command(task), platform=platform, one_way={"blender": blender, "blenderArgs": blender_args},
                          two_way=two_way)
    return sim.worker_argv(params, version=version)


def run_on_worker(task: dict, cwd: Path) -> tuple[subprocess.CompletedProcess, int, list[str]]:
    """Run the task here, the bpy module standing in for ``{blender}``: (process, steps, previews)."""
    argv = argv_on_worker(task, blender="BLENDER")
    assert argv[0] == "BLENDER"
    run = subprocess.run([sys.executable, str(STANDIN), *argv[1:]], cwd=cwd,
                         capture_output=True, text=True, timeout=900)
    steps, outputs = sim.worker_progress(run.stdout)
    return run, steps, outputs
