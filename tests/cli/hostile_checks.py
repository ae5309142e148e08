"""What must hold after each fault of a hostile batch (:mod:`tests.cli.hostile`), and one round of it.

:class:`Hostile` keeps the takes, the hashes of every input as the tool last left them, and a ledger:
for each take, the hash of the music its result on disk was made from. :meth:`Hostile.play` makes some
work (removes a few takes' results), throws one fault, checks (a) the exit status, (b) that the summary
tells the truth, (c) that no input changed and the out-dir holds only our files, then (d) reruns without
a fault and checks that it redid exactly the takes without an up-to-date result. Each check returns the
violations it found, as text.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
import time
from pathlib import Path

from dance_keypose.cli.summary import SUMMARY_NAME
from tests.cli import hostile as h

#: What a batch may leave in its out-dir: the takes' results and reports, the summary, Blender's catalogs.
OURS_SUFFIXES = ("_keyposes.blend", "_keyposes.json")
OURS_NAMES = (SUMMARY_NAME, "blender_assets.cats.txt")


@dataclasses.dataclass
class Round:
    fault: str
    target: str = ""
    code: int | None = None
    summary: str = ""  # what the summary said (or why there is none)
    ran: int | None = None  # takes the faulted batch ran (None: no summary to say)
    redone: int = 0
    kept: int = 0
    violations: list = dataclasses.field(default_factory=list)


def expected_codes(fault: str, target: str, out_touched: bool) -> set[int]:
    """The documented exit status after ``fault`` (README "Exit codes": 128 + signal; 1 a take failed)."""
    if fault == "music_replaced":
        return {0}
    if fault == "disk_full":
        return {0, 1}  # 0 when every write fitted; the checks then ask that nothing failed
    signum = int(signal.Signals[fault])
    if target == "none":
        return {0}
    if target == "worker":  # workers ignore SIGINT/SIGHUP (the batch decides); SIGTERM/SIGKILL fail the take
        return {0} if fault in ("SIGINT", "SIGHUP") else {0, 1}
    if fault == "SIGKILL":
        return {0, -signum}
    allowed = {0, 128 + signum}
    if not out_touched:  # stopped while Python was starting: before our handlers the signal kills it
        allowed |= {-signum, 130 if fault == "SIGINT" else 128 + signum}
    return allowed


@contextlib.contextmanager
def quiet():
    """Blender's "Read blend:" line off the table."""
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


class Hostile:
    """The takes, the out-dir and the ledger of a hostile batch."""

    def __init__(self, folder: Path, names: list[str], out: Path):
        self.folder, self.names, self.out = folder, names, out
        self.inputs = {p: h.sha(p) for p in sorted(folder.rglob("*")) if p.is_file()}
        self.ledger: dict[str, str | None] = dict.fromkeys(names)  # take -> music hash of its result
        self.reports: dict[str, int | None] = dict.fromkeys(names)  # take -> report mtime when last seen
        self.opened: set = set()
        self.same_time: bool | None = None  # a replaced music keeps its old time: None = at random
        self.pace_s = h.MAX_DELAY_S / 4  # a batch's seconds per take (:meth:`first_batch` measures it)

    def first_batch(self) -> h.Outcome:
        """Every take run once (the rounds start from results); measures the batch's pace."""
        run = h.run_batch(self.folder, self.out)
        self.pace_s = max(0.1, (time.time_ns() - run.started_ns) / 1e9 - h.START_S) / len(self.names)
        self.note_new_results()
        return run

    def music(self, name: str) -> Path:
        return self.folder / "media" / f"{name}.wav"

    def paths(self, name: str) -> tuple[Path, Path]:
        return self.out / f"{name}_keyposes.blend", self.out / f"{name}_keyposes.json"

    # ------------------------------------------------------------ what is on disk

    def _report(self, name: str):
        try:
            return json.loads(self.paths(name)[1].read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None

    def note_new_results(self) -> None:
        """A report written since we last looked was made from the music there now (music changes only
        between runs)."""
        for name in self.names:
            report = self.paths(name)[1]
            stamp = report.stat().st_mtime_ns if report.exists() else None
            if stamp != self.reports[name]:
                self.reports[name] = stamp
                self.ledger[name] = self.inputs[self.music(name)] if stamp else None

    def up_to_date(self, name: str) -> bool:
        """A whole result made from the music there now."""
        blend, _ = self.paths(name)
        report = self._report(name)
        return (isinstance(report, dict) and report.get("status") == "ok" and blend.is_file()
                and blend.stat().st_size > 0 and self.ledger[name] == self.inputs[self.music(name)])

    # ------------------------------------------------------------ the checks

    def check_result(self, name: str) -> list[str]:
        """A take called ``ok``: its .blend opens with the markers its report names, its report parses and
        records the inputs as they are, and it was made from the music there now."""
        import bpy

        blend, report_path = self.paths(name)
        report = self._report(name)
        if not blend.is_file() or not isinstance(report, dict) or report.get("status") != "ok":
            return [f"{name}: listed ok, but its result or report is missing or not ok"]
        bad = []
        run = report.get("run") or {}
        for entry in [*run.get("inputs", {}).values(), *run.get("used", [])]:
            st = os.stat(entry["path"])
            if (entry.get("size"), entry.get("mtime_ns")) != (st.st_size, st.st_mtime_ns):
                bad.append(f"{name}: report records {entry['path']} other than it is")
        if self.ledger[name] != self.inputs[self.music(name)]:
            bad.append(f"{name}: listed ok, but made from music that was replaced since")
        stamp = (name, blend.stat().st_mtime_ns)
        if stamp not in self.opened:
            try:
                with quiet():
                    bpy.ops.wm.open_mainfile(filepath=str(blend), load_ui=False, use_scripts=False)
            except RuntimeError as exc:
                return [*bad, f"{name}: the result does not open ({exc})"]
            markers = {m.name for s in bpy.data.scenes for m in s.timeline_markers}
            if not {b["marker"] for b in report["beats"] if b["marker"]} <= markers:
                bad.append(f"{name}: the result lacks the markers its report names")
            self.opened.add(stamp)
        return bad

    def check_summary(self, run: h.Outcome, fault: str) -> tuple[dict | None, list[str]]:
        """(b) The summary this run wrote tells the truth; a killed batch may leave none (or an older one)."""
        path = self.out / SUMMARY_NAME
        fresh = path.exists() and path.stat().st_mtime_ns >= run.started_ns
        if not fresh:
            # killed by the signal itself (SIGKILL; another before our handlers are in place), or Ctrl-C
            # before the batch's own handler: no summary, and none of an earlier run
            killed = run.code < 0 or (run.code == 130 and run.stderr.strip().endswith("interrupted"))
            unwritable = run.code == 1 and "cannot write the summary" in run.stderr
            if not (killed or unwritable):
                return None, [f"exit {run.code} and no summary written"]
            if path.exists() and self._touched:  # an older run's summary would speak for this one
                return None, ["the summary of an earlier run is left beside this run's results"]
            return None, []
        doc = json.loads(path.read_text(encoding="utf-8"))
        bad = []
        listed = sorted(Path(t["input"]).stem for t in doc["takes"])
        if listed != self.names:
            bad.append(f"summary lists {len(listed)} takes, not the {len(self.names)}")
        for row in doc["takes"]:
            name = Path(row["input"]).stem
            if row["status"] == "ok":
                bad += self.check_result(name)
            elif self.up_to_date(name) and not row.get("error"):
                bad.append(f"{name}: listed {row['status']}, but its result is whole and up to date")
        if run.code > 128 and doc.get("interrupted_by") != signal.Signals(run.code - 128).name:
            bad.append(f"exit {run.code}, summary says interrupted_by {doc.get('interrupted_by')}")
        if doc.get("complete") is not (doc.get("interrupted_by") is None):
            bad.append("summary: complete and interrupted_by disagree")
        if (run.code == 1) != (doc["n_failed"] > 0):
            bad.append(f"exit {run.code} with {doc['n_failed']} failed takes")
        return doc, bad

    def check_files(self, killed_all: bool = False) -> list[str]:
        """(c) Every input as the tool left it; the out-dir holds only our files (no temporaries, no locks).

        ``killed_all``: SIGKILL to the whole group, which no process outlives to tidy up: a take's lock
        file and temporaries may be left (the rerun must remove them)."""
        bad = [f"input changed: {p.relative_to(self.folder)}" for p, s in self.inputs.items()
               if not p.is_file() or h.sha(p) != s]
        now = {p for p in self.folder.rglob("*") if p.is_file()}
        bad += [f"new file among the inputs: {p.relative_to(self.folder)}" for p in sorted(now - set(self.inputs))]
        for p in sorted(self.out.iterdir()) if self.out.exists() else ():
            if killed_all and p.name.startswith(".") and p.name.endswith((".lock", ".part.blend", ".part.blend@")):
                continue
            if not (p.name in OURS_NAMES or (p.name.endswith(OURS_SUFFIXES) and not p.name.startswith("."))):
                bad.append(f"out-dir holds {p.name}")
        return bad

    # ------------------------------------------------------------ a round

    def make_work(self, rng, n_max: int = 5) -> None:
        """Remove the results of a few takes that have one (ours), so that the round's batch has work."""
        done = [n for n in self.names if self.paths(n)[1].exists()]
        for name in rng.sample(done, min(len(done), rng.randint(1, n_max))):
            for p in self.paths(name):
                p.unlink(missing_ok=True)

    def fault(self, fault: str, rng, *, blend_size: int) -> h.Outcome:
        if fault in h.SIGNAL_FAULTS:  # at a random moment of the batch's expected run
            work = sum(not self.up_to_date(n) for n in self.names)
            return h.signal_batch(self.folder, self.out, fault, rng, max_delay_s=h.START_S + self.pace_s * work,
                                  take_s=2 * self.pace_s)  # 2 workers
        if fault == "disk_full":  # from a few KB (reports fail) to past a result (the summary may fail)
            limit = int(2 ** rng.uniform(11, blend_size.bit_length()))
            run = h.run_batch(self.folder, self.out, fsize=limit)
            run.target = f"{limit // 1024}K"
            return run
        name = rng.choice([n for n in self.names if self.up_to_date(n)] or self.names)  # one that would be kept
        music = self.music(name)
        st = os.stat(music)
        h.other_music(music, rng)
        same_time = rng.random() < 0.5 if self.same_time is None else self.same_time
        if same_time:  # the same size and the same time: only what changed says so
            os.utime(music, ns=(st.st_atime_ns, st.st_mtime_ns))
        self.inputs[music] = h.sha(music)
        run = h.run_batch(self.folder, self.out)
        run.target = "old-time" if same_time else "new-time"
        return run

    def play(self, fault: str, rng, *, blend_size: int) -> Round:
        self.make_work(rng)
        before = {p.name: p.stat().st_mtime_ns for p in self.out.iterdir()} if self.out.exists() else {}
        run = self.fault(fault, rng, blend_size=blend_size)
        after = {p.name: p.stat().st_mtime_ns for p in self.out.iterdir()} if self.out.exists() else {}
        self._touched = before != after
        self.note_new_results()
        rnd = Round(fault, run.target, run.code)
        if run.code not in expected_codes(fault, run.target, self._touched):
            rnd.violations.append(f"exit {run.code} after {fault} to {run.target or 'the batch'}")
        if "Traceback" in run.stderr:
            rnd.violations.append("a traceback: " + run.stderr[-300:].replace("\n", " | "))
        if getattr(run, "left_running", 0):
            rnd.violations.append("workers of the killed batch went on running after it")
        doc, bad = self.check_summary(run, fault)
        rnd.violations += bad
        rnd.summary = "none" if doc is None else f"{doc['n_ok']} ok/{doc['n_failed']} failed/" \
                                                  f"{doc['n_interrupted'] + doc['n_not_started']} stopped"
        rnd.ran = None if doc is None else sum(not t["reused"] for t in doc["takes"] if t["status"] != "not_started")
        rnd.violations += self.check_files(killed_all=fault == "SIGKILL" and run.target == "group")
        rnd.violations += self.rerun(rnd)
        return rnd

    def rerun(self, rnd: Round) -> list[str]:
        """(d) The same command without a fault redoes exactly the takes without an up-to-date result."""
        expected = {n for n in self.names if not self.up_to_date(n)}
        self._touched = True
        run = h.run_batch(self.folder, self.out)
        self.note_new_results()
        bad = [] if run.code == 0 else [f"rerun: exit {run.code}: {run.stderr.strip()[-300:]}"]
        doc, more = self.check_summary(run, "rerun")
        bad += [f"rerun: {m}" for m in more]
        if doc is not None:
            redone = {Path(t["input"]).stem for t in doc["takes"] if not t["reused"]}
            rnd.redone, rnd.kept = len(redone), doc["n_reused"]
            if redone != expected:
                bad.append(f"rerun redid {sorted(redone)}, expected {sorted(expected)}")
        bad += [f"rerun: {m}" for m in self.check_files()]
        return bad
