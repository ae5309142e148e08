"""A hostile batch (issue 22): takes, each with its own music, and the faults thrown at their batch.

:func:`make_takes` builds ``n`` short takes once (the test take of :mod:`tests.cli.takes`, each pointed at
its own WAV copy of the music: two renditions of the same length are the same size, so a replaced
music can keep both size and time). :class:`Hostile` runs ``detect TAKES --jobs 2 --out-dir OUT`` with
one fault (:data:`FAULTS`) and checks what must hold after it (:mod:`tests.cli.hostile_checks`).

"Disk full" is emulated without root: the batch starts under ``RLIMIT_FSIZE`` (set in ``preexec_fn``,
inherited by the workers), so that a write past the limit fails with EFBIG ("File too large") as a
full disk fails it with ENOSPC: mid-file, from the same ``write()`` calls, while smaller files (lock
files, short reports) still fit. Python ignores SIGXFSZ, so the write fails instead of killing the
process. The limit holds for every file the batch writes, not only in the out-dir.
"""

from __future__ import annotations

import dataclasses
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.cli.takes import _env, build_takes
from tests.cli.takes import _sha as sha  # noqa: F401 - the checks hash with it
from tests.conftest import ROOT

#: The faults, one per round.
SIGNAL_FAULTS = ("SIGINT", "SIGTERM", "SIGHUP", "SIGKILL")
FAULTS = (*SIGNAL_FAULTS, "disk_full", "music_replaced")
#: 8 beats: the truth's 2 key poses (as tests/cli/test_batch_interrupt.py), short to detect.
SCENARIO = {"name": "clean", "seed": 3, "fps": 30.0, "sr": 16000, "n_beats": 8}
#: Longest wait before a signal when the batch's pace is not known (a round runs a few takes, 2 at a time).
MAX_DELAY_S = 7.0
#: About the time a batch takes to start (Python, bpy) before its first take.
START_S = 2.5


def make_takes(root: Path, n: int) -> tuple[Path, list[str]]:
    """``root/takes/take_NN.blend`` (N = 1..n), each with its music ``root/takes/media/take_NN.wav``."""
    import bpy
    import soundfile as sf

    made = build_takes(root / "build", SCENARIO)
    folder = root / "takes"
    (folder / "media").mkdir(parents=True)
    samples, rate = sf.read(made["audio"], always_2d=True)
    names = []
    for k in range(1, n + 1):
        stem = f"take_{k:02d}"
        music = folder / "media" / f"{stem}.wav"
        sf.write(music, samples, rate, subtype="PCM_16")
        bpy.ops.wm.open_mainfile(filepath=str(made["take"]), load_ui=False)
        (sound,) = bpy.data.sounds
        sound.filepath = str(music)
        bpy.ops.wm.save_as_mainfile(filepath=str(folder / f"{stem}.blend"))
        names.append(stem)
    bpy.ops.wm.read_homefile(use_factory_startup=True)
    return folder, names


def other_music(path: Path, rng) -> None:
    """Replace the WAV at ``path`` by different music of the same length (so the same size)."""
    import numpy as np
    import soundfile as sf

    samples, rate = sf.read(path, always_2d=True)
    shift = rng.randrange(rate // 10, max(rate // 10 + 1, samples.shape[0] // 2))
    sf.write(path, np.roll(samples, shift, axis=0), rate, subtype="PCM_16")


@dataclasses.dataclass
class Outcome:
    """One run of the batch: how it ended and what it printed."""

    code: int
    stdout: str
    stderr: str
    started_ns: int
    target: str = ""  # who got the signal: batch, group, worker, or none (it had ended)


def _children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as f:
            return [int(p) for p in f.read().split()]
    except OSError:
        return []


def workers(pid: int) -> list[int]:
    found = []
    for child in _children(pid):
        try:
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
        except OSError:
            continue
        if b"spawn_main" in cmdline and b"resource_tracker" not in cmdline:
            found.append(child)
    return found


def _limit(size: int | None):
    if size is None:
        return None

    def preexec():
        resource.setrlimit(resource.RLIMIT_FSIZE, (size, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

    return preexec


def start_batch(folder: Path, out: Path, *, fsize: int | None = None, jobs: int = 2) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dance_keypose", "detect", str(folder), "--jobs", str(jobs),
                             "--out-dir", str(out)], cwd=ROOT, env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True, preexec_fn=_limit(fsize))


def run_batch(folder: Path, out: Path, *, fsize: int | None = None, timeout: float = 900) -> Outcome:
    started = time.time_ns()
    proc = start_batch(folder, out, fsize=fsize)
    stdout, stderr = proc.communicate(timeout=timeout)
    reap_group(proc.pid)
    return Outcome(proc.returncode, stdout, stderr, started)


def signal_batch(folder: Path, out: Path, how: str, rng, *, max_delay_s: float = MAX_DELAY_S,
                 take_s: float = 2.0) -> Outcome:
    """Run the batch and send it (its process, its process group, or one worker) ``how`` at a random moment
    (within ``max_delay_s`` of the start; a worker within ``take_s``, a take's time, of its own start)."""
    signum = signal.Signals[how]
    started = time.time_ns()
    proc = start_batch(folder, out)
    target = rng.choice(["batch", "group", "worker"])
    if target == "worker":  # once a worker runs, at a random moment of a take (from its Python's start)
        deadline = time.monotonic() + 60
        while not workers(proc.pid) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        live = workers(proc.pid)
        time.sleep(rng.uniform(0.0, max(0.5, take_s)))
        live = [w for w in live if w in workers(proc.pid)]
        if live:
            os.kill(rng.choice(live), signum)
        else:
            target = "none"
    else:
        time.sleep(rng.uniform(0.5, max_delay_s))
        try:
            (os.killpg if target == "group" else os.kill)(proc.pid, signum)
        except ProcessLookupError:
            target = "none"
    stdout, stderr = proc.communicate(timeout=900)
    left = reap_group(proc.pid, wait_s=3.0)  # a worker of a killed batch must not go on (writing)
    outcome = Outcome(proc.returncode, stdout, stderr, started, target)
    outcome.left_running = left
    return outcome


def reap_group(pgid: int, wait_s: float = 20.0) -> int:
    """Wait for what is left of the batch's process group (a killed batch's workers); the number that
    were still running after ``wait_s`` (then killed, so that the next round starts clean)."""
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return 0
        time.sleep(0.2)
    try:
        os.killpg(pgid, signal.SIGKILL)
    except ProcessLookupError:
        return 0
    return 1
