"""A sweep in its folder: create or continue it, run its runs side by side, keep its table.

The runs come from :mod:`ljbreak.plan`, the folder layout from
:mod:`ljbreak.layout`, the processes from :mod:`ljbreak.processes`, the table
from :mod:`ljbreak.table`. Every run is its own process
(:mod:`ljbreak.runner`), at most ``jobs`` at a time, or each under
``mpirun -np N``.

The words: a run has *ended* once its ``summary.json`` exists: ``status`` ``ok`` (it
completed), or ``failed`` with the reason (exit status, the log's last ``ERROR`` line). A
sweep is *continued* when its command is given its existing folder again: it skips the
runs that ended, clears and redoes the others (:func:`needs_running`). A run is *resumed*
only from its own stage-2 restart (``-var resume``: a SLURM task taking up a run its time
limit stopped, :meth:`Sweep.prepare_run`). A run that failed because of its environment (a
full disk, a kill from outside: :meth:`Sweep.record`) still needs running: the next sweep of
the folder runs it again; one that failed by itself stays failed until ``retry_failed``.

Runs that share every stage-1 variable share one stage-1 restart: the first of them runs
alone and computes it, the others start once it is there (:meth:`Sweep.seeded_groups`).

What a sweep is (deck and its hash, ranks, runs) is its folder's ``sweep.json``, written
once by :meth:`Sweep.write_manifest` and read only by :func:`read_manifest`: when a sweep is
continued, and by :meth:`Sweep.open`, which ``status``, ``report`` and the SLURM tasks use;
the sweep process running in the folder holds its ``sweep.lock`` (:meth:`Sweep.lock`).
"""

import fcntl
import hashlib
import heapq
import json
import os
import shutil
import sys
import time
from collections import Counter, deque
from pathlib import Path

from . import processes
from . import layout, parts, scenario, table
from .deckvars import check_names
from .errors import LJBreakInputError
from .fileio import read_json, write_atomic
from .logio import last_error
from .mpirun import mpirun_prefix
from .plan import Run, build_runs, load_spec_file, make_run_id, parse_assignment  # noqa: F401
from .text import plural
from .table import METRICS, read_table  # noqa: F401  (the sweep's public names)


def deck_hash(deck):
    """SHA-256 of the deck with the files it includes (a changed include is another deck).

    The one identity of a deck: ``sweep.json``'s ``deck_sha256``, and the name of
    scripts/main.sh's folder (``ljbreak deck-hash``).
    """
    from .deckvars import deck_files
    h = hashlib.sha256()
    for path in deck_files(deck) or [Path(deck)]:
        h.update(path.read_bytes())
    return h.hexdigest()


def read_manifest(folder):
    """``folder/sweep.json``, checked: the one reader of it (:meth:`Sweep.open`, and a
    sweep continued in its folder).

    Raises
    ------
    LJBreakInputError
        No such folder, no manifest (not a sweep folder), or a damaged one (naming it).
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise LJBreakInputError(f"{folder}: no such folder" if not folder.exists()
                                else f"{folder} is a file, not a sweep folder")
    path = folder / layout.MANIFEST
    if not path.is_file():
        raise LJBreakInputError(f"{folder}: no {layout.MANIFEST}: not a sweep folder")
    data = read_json(path)
    runs = data.get("runs") if isinstance(data, dict) else None
    if (not isinstance(runs, list) or not all(isinstance(r, dict) and {"run_id", "name", "vars"}
                                              <= r.keys() for r in runs)
            or not isinstance(data.get("deck"), str) or not isinstance(data.get("nprocs"), int)):
        raise LJBreakInputError(f"{path}: damaged sweep manifest (no deck, nprocs or list of runs "
                                f"with run_id, name, vars); restore it, or give a new folder")
    return data


def _write_lines(path, pieces):
    """:func:`ljbreak.fileio.write_atomic` for text given in pieces (strings, or iterables of
    them), written as they come: a manifest of 10^6 runs is never one string in memory."""
    tmp = Path(str(path) + ".tmp")
    try:
        with open(tmp, "w") as f:
            for piece in pieces:
                f.writelines([piece] if isinstance(piece, str) else piece)
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise OSError(err.errno, err.strerror, str(path)) from None


def _same_runs(runs, recorded):
    """Are ``runs`` the manifest's ``recorded`` runs (IDs, names, variables, in order)?"""
    return len(runs) == len(recorded) and all(
        r.run_id == o["run_id"] and r.name == o["name"] and r.vars == o["vars"]
        for r, o in zip(runs, recorded))


def _clear_attempt(run_dir):
    """Remove what a stopped attempt left in ``run_dir`` but its earlier parts."""
    keep = {layout.PARTS, *(p["folder"] for p in parts.earlier_parts(run_dir))}
    for path in run_dir.iterdir():
        if path.name in keep:
            continue
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink()


class Sweep:
    """A sweep in a folder: create or continue it, run it, write its table.

    Parameters
    ----------
    folder : str or os.PathLike
    runs : list of Run
    deck : str or os.PathLike
    nprocs : int
        MPI ranks per run (1: no mpirun).
    stage1_vars : sequence of str, optional
        Variables that decide stage 1 (default: the deck's, see
        :func:`ljbreak.scenario.stage1_variables`).
    gpus : int
        Devices per run for the GPU package (``-sf gpu -pk gpu G neigh no``;
        0: the CPU styles).

    Raises
    ------
    LJBreakInputError
        Unknown deck variables, or a folder that holds something else
        (checked before anything is written).
    """

    def __init__(self, folder, runs, deck=scenario.DECK, nprocs=1, stage1_vars=None, gpus=0):
        deck = Path(deck).resolve()
        runs = list(runs)
        check_names(sorted({k for r in runs for k in r.vars}), deck, reserved=scenario.RESERVED,
                    declared={w for r in runs for w in r.vars.get("extra_vars", "").split()})
        self._describe(folder, runs, deck, nprocs, gpus,
                       stage1_vars or scenario.stage1_variables(deck), deck_hash(deck))
        self._check_folder()

    def _describe(self, folder, runs, deck, nprocs, gpus, stage1_vars, deck_sha256):
        """Set what the sweep is; its identity (what ``sweep.json`` records and a sweep
        continued in the folder must match) is made here alone."""
        self.folder, self.deck, self.runs = Path(folder).resolve(), Path(deck), runs
        self.nprocs, self.gpus = int(nprocs), int(gpus)
        self.stage1_vars = tuple(stage1_vars)
        # (the runs are compared and written from self.runs: no second copy of a large sweep)
        self.identity = {"deck": str(self.deck), "deck_sha256": deck_sha256,
                         "nprocs": self.nprocs}
        if self.gpus:  # (absent for CPU sweeps: their manifests stay as they were)
            self.identity["gpus"] = self.gpus

    @classmethod
    def open(cls, folder, check_deck=False):
        """The sweep of an existing folder, as its ``sweep.json`` describes it.

        For ``status``, ``report`` and a SLURM task. The deck is read only with
        ``check_deck`` (a task about to run it: it must be the deck the sweep was made with);
        a report or a status needs only the folder, which may have moved off the machine
        that ran it.

        Raises
        ------
        LJBreakInputError
            Not a sweep folder, a damaged manifest, run IDs that do not match their
            variables, or (``check_deck``) a deck changed since.
        """
        folder = Path(folder).resolve()
        data = read_manifest(folder)
        # (each run's ID from its variables, as build_runs makes it: checked just below)
        runs = [Run(dict(r["vars"]), str(r["name"])) for r in data["runs"]]
        manifest = folder / layout.MANIFEST
        if [r.run_id for r in runs] != [r["run_id"] for r in data["runs"]]:
            raise LJBreakInputError(f"{manifest}: its run IDs do not match its runs' variables")
        if check_deck:
            if not Path(data["deck"]).is_file():
                raise LJBreakInputError(f"{manifest}: its deck {data['deck']} is gone")
            if deck_hash(data["deck"]) != data.get("deck_sha256"):
                raise LJBreakInputError(f"{data['deck']} changed since this sweep was made "
                                        f"({manifest}: deck_sha256); restore it")
        self = cls.__new__(cls)   # (not __init__: it would read the deck, which may be gone)
        self._describe(folder, runs, data["deck"], data["nprocs"], data.get("gpus", 0),
                       data.get("stage1_vars") or scenario.stage1_variables(data["deck"]),
                       data.get("deck_sha256"))
        self.recorded = data
        self.continuing = True
        return self

    # -- the folder -------------------------------------------------------------
    @property
    def manifest(self):
        return self.folder / layout.MANIFEST

    def run_dir(self, run):
        return layout.run_dir(self.folder, run.run_id)

    def _check_folder(self):
        f = self.folder
        if f.exists() and not f.is_dir():
            raise LJBreakInputError(f"{f} is a file, not a sweep folder")
        # (a lone sweep.lock: a sweep that died before writing its manifest)
        if not f.exists() or not [p for p in f.iterdir() if p.name != layout.LOCK]:
            self.continuing = False
            return
        if not self.manifest.is_file():
            raise LJBreakInputError(
                f"{f} is not empty and holds no {layout.MANIFEST}: it is not a sweep folder; "
                f"give a new or empty folder")
        old = read_manifest(f)
        mine = self.identity
        what = [k for k in mine if mine[k] != old.get(k)]
        if not _same_runs(self.runs, old["runs"]):
            what.append("runs")
        if what:
            raise LJBreakInputError(
                f"{f} holds another sweep (its {', '.join(what).replace('deck_sha256', 'deck contents')} "
                f"differ from this one's); give a new folder, or rerun that sweep's own command "
                f"to continue it")
        self.continuing = True

    def lock(self):
        """Take the folder's lock (refuse a second sweep process in it)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        # "a": a refused second sweep must not truncate the running one's pid
        self._lock_file = open(self.folder / layout.LOCK, "a")
        try:
            fcntl.flock(self._lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise LJBreakInputError(f"{self.folder}: another sweep process is running in this "
                                    f"folder") from None
        self._lock_file.truncate(0)
        self._lock_file.write(f"{os.getpid()}\n")
        self._lock_file.flush()

    def write_manifest(self):
        """Write ``sweep.json`` once (kept when the sweep is continued): its header indented,
        one line per run."""
        if self.manifest.is_file():
            return
        from . import __version__
        self.folder.mkdir(parents=True, exist_ok=True)
        head = {**self.identity, "created": time.strftime("%Y-%m-%d %H:%M:%S"),
                "ljbreak_version": __version__, "stage1_vars": list(self.stage1_vars)}
        lines = (("    " if i == 0 else ",\n    ")
                 + json.dumps({"run_id": r.run_id, "name": r.name, "vars": r.vars})
                 for i, r in enumerate(self.runs))
        _write_lines(self.manifest, [json.dumps(head, indent=2)[:-2] + ',\n  "runs": [\n',
                                     lines, "\n  ]\n}\n"])

    # -- state of runs ----------------------------------------------------------
    def summary(self, run):
        """A run's ``summary.json`` (None until it ended, or when damaged: it is redone)."""
        s = read_json(self.run_dir(run) / layout.SUMMARY, default=None, corrupt=None)
        return s if isinstance(s, dict) and s.get("status") in ("ok", "failed") else None

    def summaries(self):
        """``{run_id: summary or None}`` of every run (only the run folders there are read)."""
        try:
            present = set(os.listdir(self.folder / layout.RUNS))
        except OSError:
            present = set()
        return {r.run_id: self.summary(r) if r.run_id in present else None for r in self.runs}

    def needs_running(self, run, retry_failed=False):
        """Does a sweep of the folder (re)run ``run``? (:func:`needs_running`)"""
        return needs_running(self.summary(run), retry_failed)

    def seeded_groups(self, summaries=None):
        """The stage-1 keys whose restart is computed: a run of the group completed ok.

        The one rule of both schedulers (here and :mod:`ljbreak.slurm`): a seeded group's
        runs all start at once; an unseeded group's first run computes stage 1 alone (after
        a failed first run, the group's next run, again alone). ``summaries``: as
        :meth:`summaries` reads them (default: read now).
        """
        summaries = self.summaries() if summaries is None else summaries
        return {self.stage1_key(r) for r in self.runs
                if (summaries.get(r.run_id) or {}).get("status") == "ok"}

    def stage1_key(self, run):
        """Runs with equal keys share a stage-1 restart (a deck that names no
        stage-1 variables: none do)."""
        if not self.stage1_vars:
            return (("run_id", run.run_id),)
        return tuple((k, run.vars.get(k)) for k in self.stage1_vars)

    # -- running ----------------------------------------------------------------
    def run_command(self, run, launcher=None, extra=None):
        """The argv of one run: ``launcher`` (default: mpirun for ``nprocs`` ranks) and the
        runner, with the run's variables and ``extra`` ones (``resume``, ``restart_dt``)."""
        rd = self.run_dir(run)
        variables = {**run.vars, **(extra or {}), "outdir": str(rd / layout.OUT),
                     "cache": str(self.folder / layout.CACHE)}
        launcher = mpirun_prefix(self.nprocs) if launcher is None else list(launcher)
        cmd = [*launcher, sys.executable, "-m", "ljbreak.runner",
               "--deck", str(self.deck), "--run-dir", str(rd)]
        if self.gpus:
            cmd += ["--gpu", str(self.gpus)]
        for k, v in variables.items():
            cmd += ["--var", k, v]
        return cmd

    def prepare_run(self, run, launcher=None, resume=False, extra=None):
        """Clear an attempt that did not end, write ``params.json`` and ``command.txt``; the argv.

        With ``resume`` (a SLURM task), an attempt stopped after it wrote a whole stage-2
        restart is kept as the run's next part and resumed from it (``-var resume``,
        :func:`ljbreak.parts.shelve`); ``extra``: more deck variables for this attempt.
        """
        rd = self.run_dir(run)
        extra = dict(extra or {})
        if rd.exists():  # an attempt that did not end (no run that ended is prepared again)
            processes.stop_leftovers(rd)
            source = parts.shelve(rd) if resume and self.summary(run) is None else None
            if source is None:
                shutil.rmtree(rd)
            else:
                _clear_attempt(rd)
                extra["resume"] = str(source)
        rd.mkdir(parents=True, exist_ok=True)
        write_atomic(rd / layout.PARAMS, json.dumps(
            {"run_id": run.run_id, "name": run.name, "vars": run.vars,
             "deck": str(self.deck), "nprocs": self.nprocs}, indent=2) + "\n")
        cmd = self.run_command(run, launcher, extra)
        write_atomic(rd / layout.COMMAND, " ".join(cmd) + "\n")
        return cmd

    def _start(self, run):
        return processes.start(self.prepare_run(run), self.run_dir(run))

    def record(self, run, rc, wall, timed_out=None):
        """Record a run whose process ended (or was stopped after ``timed_out`` s); its summary.

        A failure is the run's own (``"failure": "run"``: a LAMMPS ERROR, a bad value, a
        crash, a timeout) or its environment's (``"environment"``: a full disk or quota, a
        read-only file system, a kill from outside, its folder gone; redone by the next
        sweep of the folder, :func:`needs_running`).
        """
        rd = self.run_dir(run)
        vanished = not rd.is_dir()
        s = None if vanished else self.summary(run)
        wall += parts.earlier_wall(rd)  # a run continued from earlier parts: all of them
        if rc == 0 and s is not None and s.get("status") == "ok" and not timed_out:
            s["wall_time"] = wall
        else:
            s = self._failure(run, rc, wall, s, timed_out, vanished)
        rd.mkdir(parents=True, exist_ok=True)
        (rd / layout.PGID).unlink(missing_ok=True)
        write_atomic(rd / layout.SUMMARY, json.dumps(s, indent=2, sort_keys=True) + "\n")
        return s

    def _failure(self, run, rc, wall, s, timed_out, vanished):
        """The summary of a failed run: its reason, and whose failure it is."""
        rd = self.run_dir(run)
        reason = None
        if timed_out:
            reason = (f"timed out: still running after {timed_out:g} s, stopped "
                      f"(the sweep's --run-timeout)")
        elif s is not None and s.get("reason"):
            reason = s["reason"]
        runner = read_json(rd / layout.RUNNER, corrupt={})
        reason = (reason or last_error(rd / layout.OUT / scenario.LOG)
                  or last_error(rd / layout.STARTUP) or runner.get("reason")
                  or processes.reason_from_output(rd / layout.STDOUT))
        cause = None if timed_out else processes.environment_cause(
            rc, rd, [reason or ""] + [processes.tail(rd / name) for name in (
                layout.STDOUT, layout.STARTUP, f"{layout.OUT}/{scenario.LOG}")],
            vanished=vanished)
        if not reason and rc == 0:
            reason = "the runner exited without writing summary.json"
        reason = reason or cause
        code = f"killed by signal {-rc}" if rc < 0 else f"exit status {rc}"
        out = {"status": "failed", "reason": f"{reason} ({code})" if reason else code,
               "failure": ENVIRONMENT if cause else "run",
               "exit_code": rc, "wall_time": wall, "run_id": run.run_id, "name": run.name,
               "params": run.vars, "lammps_version": runner.get("lammps_version", ""),
               "plugin_version": runner.get("plugin_version", "")}
        if cause:
            out["environment"] = cause
        return out

    def run(self, jobs=1, progress=True, retry_failed=False, stream=None, run_timeout=None):
        """Run every run that needs running; return the list of summaries (None: not run).

        Parameters
        ----------
        jobs : int
            Runs at the same time.
        run_timeout : float, optional
            Seconds a run may take; a run still going then is stopped and
            recorded as failed (timed out). None or 0: no limit.
        progress : bool
            A tqdm bar (ended, running, failed, ETA) on a terminal, plain lines
            elsewhere (one per run that ended, one a minute while none ends);
            False: one line per run that ended.
        retry_failed : bool
            Run again the runs recorded as failed (those failed by their
            environment are run again anyway).
        stream : file, optional
            Where progress goes (default stderr).

        Raises
        ------
        KeyboardInterrupt
            After stopping the running runs (they are redone when the sweep is continued).
        """
        self.lock()
        self.write_manifest()
        (self.folder / layout.CACHE).mkdir(exist_ok=True)
        summaries = self.summaries()
        state = self._plan(summaries, retry_failed)
        shown = _Progress(len(self.runs), self.ended_count, state.failed, stream or sys.stderr,
                          progress)
        table = _TableWrites(lambda: self.write_table(summaries))
        try:
            self._run_all(state, jobs, run_timeout, summaries, shown, table)
        except BaseException:
            for r, proc, _ in state.running.values():
                processes.stop(proc)
            try:
                table.flush()
            except OSError:
                pass  # the error being raised (e.g. the disk is full) is the one to report
            raise
        finally:
            shown.close()
        self.write_table(summaries)
        return [summaries[r.run_id] for r in self.runs]

    def _plan(self, summaries, retry_failed):
        """The state of the sweep about to run: the runs that need running, queued by
        stage-1 group, the groups already seeded, the failures so far (``ended_count``
        set)."""
        pending = [r for r in self.runs if needs_running(summaries[r.run_id], retry_failed)]
        todo = {r.run_id for r in pending}
        for rid, s in summaries.items():  # a runner that ended while no sweep was there to record it
            if s is not None and rid not in todo:
                (layout.run_dir(self.folder, rid) / layout.PGID).unlink(missing_ok=True)
        failed = sum(1 for rid, s in summaries.items()
                     if s is not None and s["status"] == "failed" and rid not in todo)
        self.ended_count = len(self.runs) - len(pending)
        return _State(_Queue(pending, self.stage1_key), self.seeded_groups(summaries), failed)

    def _run_all(self, state, jobs, run_timeout, summaries, shown, table):
        """Start runs, record those that ended, until none is left (``summaries`` updated)."""
        while state.queue.left or state.running:
            processes.check_stop()
            self._start_more(state, jobs, shown)
            for r, rc, wall, late in self._ended(state, run_timeout):
                s = self.record(r, rc, wall, timed_out=run_timeout if late else None)
                summaries[r.run_id] = s
                self.ended_count += 1
                state.ended(self.stage1_key(r), s)
                shown.ended(r, s, state)
                table.due()
            shown.tick(state)
            time.sleep(0.1)

    def _start_more(self, state, jobs, shown):
        """Start pending runs up to ``jobs`` at a time (a group's first run alone)."""
        def blocked(key):  # the group's first run is computing stage 1
            return key not in state.seeded and state.groups[key] > 0

        while len(state.running) < max(1, jobs):
            r = state.queue.take(blocked)
            if r is None:
                return
            state.running[r.run_id] = (r, self._start(r), time.time())
            state.groups[self.stage1_key(r)] += 1
            shown.update(state)

    @staticmethod
    def _ended(state, run_timeout):
        """``(run, rc, wall, timed out)`` of the runs that ended (or were stopped, late)."""
        ended = []
        for rid, (r, proc, t0) in list(state.running.items()):
            rc = proc.poll()
            late = bool(run_timeout) and rc is None and time.time() - t0 > run_timeout
            if rc is None and not late:
                continue
            if late:
                processes.stop(proc)
                rc = proc.returncode
            del state.running[rid]
            ended.append((r, rc, time.time() - t0, late))
        return ended

    # -- the table ----------------------------------------------------------------
    def table_rows(self, summaries=None):
        """Rows of the results table (dicts), in sweep order (``summaries``: the runs'
        summaries by run ID, as :meth:`summaries` reads them)."""
        summaries = self.summaries() if summaries is None else summaries
        return table.rows(self.runs, [summaries.get(r.run_id) for r in self.runs])

    def write_table(self, summaries=None):
        """Write ``results.csv`` atomically; return its path."""
        return table.write_table(self.folder / layout.TABLE, self.table_rows(summaries))


#: ``summary["failure"]`` of a run that failed because of its environment, not itself.
ENVIRONMENT = "environment"


def needs_running(summary, retry_failed=False):
    """Does a sweep of its folder (re)run a run with this summary (None: it has not ended)?

    No for a run that completed ok, or failed by itself (unless ``retry_failed``); yes for
    one that has not ended, or failed by its environment (:meth:`Sweep.record`).
    """
    if summary is None:
        return True
    if summary.get("status") == "ok":
        return False
    return retry_failed or summary.get("failure") == ENVIRONMENT


class _Queue:
    """The pending runs in sweep order, by stage-1 group: the first one that may start.

    A heap of each group's first pending run: taking a run costs the log of the groups,
    not a pass over every pending run (a sweep of 10^6 runs in one group).
    """

    def __init__(self, runs, key):
        self._groups = {}
        for i, r in enumerate(runs):
            self._groups.setdefault(key(r), deque()).append((i, r))
        self._heads = [(q[0][0], k) for k, q in self._groups.items()]  # (indices are unique)
        heapq.heapify(self._heads)
        self.left = len(runs)

    def take(self, blocked):
        """The first pending run whose group is not ``blocked(key)``; None if none may start."""
        aside, found = [], None
        while self._heads and found is None:
            i, k = heapq.heappop(self._heads)
            if blocked(k):
                aside.append((i, k))
                continue
            q = self._groups[k]
            found = q.popleft()[1]
            if q:
                heapq.heappush(self._heads, (q[0][0], k))
        for head in aside:
            heapq.heappush(self._heads, head)
        self.left -= found is not None
        return found


class _State:
    """A running sweep: its queue, running runs, seeded stage-1 groups, failures."""

    def __init__(self, queue, seeded, failed):
        self.queue, self.seeded, self.failed = queue, seeded, failed
        self.running = {}           # run ID -> (run, process, start time)
        self.groups = Counter()     # stage-1 key -> runs of it running

    def ended(self, key, summary):
        self.groups[key] -= 1
        if summary["status"] == "ok":
            self.seeded.add(key)
        else:
            self.failed += 1


class _TableWrites:
    """When to rewrite ``results.csv`` (``write()``): after a run, unless the last write was so
    recent that writing would take more than a sixth of the time (a table of 10^6 rows takes
    seconds)."""

    def __init__(self, write, clock=time.monotonic):
        self.write, self.clock = write, clock
        self.at, self.took, self.dirty = 0.0, 0.0, False

    def due(self):
        self.dirty = True
        if self.clock() - self.at >= 5 * self.took:
            self.flush()

    def flush(self):
        if self.dirty:
            t0 = self.clock()
            self.dirty = False
            self.write()
            self.at = self.clock()
            self.took = self.at - t0


class _Progress:
    """What a running sweep says: a tqdm bar on a terminal; elsewhere (a log file, a pipe)
    plain lines, one per run that ended and one every :attr:`EVERY` s while none ends.
    Without ``progress`` (``--no-progress``): one line per run that ended only."""

    EVERY = 60.0

    def __init__(self, total, ended, failed, stream, progress):
        self.total, self.stream, self.progress = total, stream, progress
        self.last = time.time()
        self.bar = None
        if progress and getattr(stream, "isatty", lambda: False)():
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=ended, unit="run", file=stream,
                            dynamic_ncols=True, desc="sweep")
            self.bar.set_postfix_str(f"running 0, failed {failed}", refresh=True)

    def _counts(self, state):
        ended = self.total - state.queue.left - len(state.running)
        return (f"{ended:,} of {plural(self.total, 'run')} ended, {state.failed:,} failed, "
                f"{len(state.running)} running")

    def update(self, state):
        if self.bar is not None:
            self.bar.set_postfix_str(f"running {len(state.running)}, failed {state.failed}",
                                     refresh=True)

    def ended(self, run, s, state):
        if self.bar is not None:
            self.bar.update(1)
            self.update(state)
            return
        why = f" ({s.get('reason')})" if s["status"] != "ok" else ""
        print(f"[sweep] {run.label}: {s['status']}{why}; {self._counts(state)}",
              file=self.stream, flush=True)
        self.last = time.time()

    def tick(self, state):
        if self.bar is None and self.progress and time.time() - self.last >= self.EVERY:
            print(f"[sweep] {self._counts(state)}", file=self.stream, flush=True)
            self.last = time.time()

    def close(self):
        if self.bar is not None:
            self.bar.close()
