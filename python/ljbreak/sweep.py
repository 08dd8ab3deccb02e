"""A sweep in its folder: create or resume it, run its runs side by side, keep its table.

The runs come from :mod:`ljbreak.plan`, the folder layout from
:mod:`ljbreak.layout`, the processes from :mod:`ljbreak.processes`, the table
from :mod:`ljbreak.table`. Every run is its own process
(:mod:`ljbreak.runner`), at most ``jobs`` at a time, or each under
``mpirun -np N``. A run is finished once its ``summary.json`` exists:
``status`` ``ok``, or ``failed`` with the reason (exit status, the log's
last ``ERROR`` line). A restarted sweep skips finished runs, clears and
redoes unfinished ones. Runs that share every stage-1 variable share one
stage-1 restart: the first of them runs alone and computes it, the others
start once it is there.

What a sweep is (deck and its hash, ranks, runs) is its folder's ``sweep.json``, written
once by :meth:`Sweep.write_manifest` and read only by :func:`read_manifest`: on a resume,
and by :meth:`Sweep.open`, which ``status``, ``report`` and the SLURM tasks use; the
sweep process running in the folder holds its ``sweep.lock`` (:meth:`Sweep.lock`).
"""

import fcntl
import hashlib
import json
import os
import shutil
import sys
import time
from pathlib import Path

from . import processes
from . import layout, parts, scenario, table
from .deckvars import check_names
from .errors import LJBreakInputError
from .fileio import read_json, write_atomic
from .logio import last_error
from .mpirun import mpirun_prefix
from .plan import Run, build_runs, load_spec_file, make_run_id, parse_assignment  # noqa: F401
from .table import METRICS, read_table  # noqa: F401  (the sweep's public names)


def deck_hash(deck):
    """SHA-256 of the deck with the files it includes (a changed include is another deck)."""
    from .deckvars import deck_files
    h = hashlib.sha256()
    for path in deck_files(deck) or [Path(deck)]:
        h.update(path.read_bytes())
    return h.hexdigest()


def read_manifest(folder):
    """``folder/sweep.json``, checked: the one reader of it (:meth:`Sweep.open` and a resume).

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
    """A sweep in a folder: create or resume it, run it, write its table.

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
        self.folder = Path(folder).resolve()
        self.deck = Path(deck).resolve()
        self.runs = list(runs)
        self.nprocs = int(nprocs)
        self.gpus = int(gpus)
        names = sorted({k for r in self.runs for k in r.vars})
        check_names(names, self.deck, reserved=scenario.RESERVED)
        self.stage1_vars = tuple(stage1_vars or scenario.stage1_variables(self.deck))
        self.identity = {
            "deck": str(self.deck), "deck_sha256": deck_hash(self.deck), "nprocs": self.nprocs,
            "runs": [{"run_id": r.run_id, "name": r.name, "vars": r.vars} for r in self.runs],
        }
        if self.gpus:  # (absent for CPU sweeps: their manifests stay as they were)
            self.identity["gpus"] = self.gpus
        self._check_folder()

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
        runs = build_runs(runs=[{"name": r["name"], **r["vars"]} for r in data["runs"]])
        manifest = folder / layout.MANIFEST
        if [r.run_id for r in runs] != [r["run_id"] for r in data["runs"]]:
            raise LJBreakInputError(f"{manifest}: its run IDs do not match its runs' variables")
        if check_deck:
            if not Path(data["deck"]).is_file():
                raise LJBreakInputError(f"{manifest}: its deck {data['deck']} is gone")
            if deck_hash(data["deck"]) != data.get("deck_sha256"):
                raise LJBreakInputError(f"{data['deck']} changed since this sweep was made "
                                        f"({manifest}: deck_sha256); restore it")
        self = cls.__new__(cls)
        self.folder, self.deck, self.runs = folder, Path(data["deck"]), runs
        self.nprocs, self.gpus = data["nprocs"], int(data.get("gpus", 0))
        self.stage1_vars = tuple(data.get("stage1_vars")
                                 or scenario.stage1_variables(self.deck))
        self.identity = {k: data.get(k) for k in ("deck", "deck_sha256", "nprocs", "runs")}
        if self.gpus:
            self.identity["gpus"] = self.gpus
        self.recorded = data
        self.resuming = True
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
            self.resuming = False
            return
        if not self.manifest.is_file():
            raise LJBreakInputError(
                f"{f} is not empty and holds no {layout.MANIFEST}: it is not a sweep folder; "
                f"give a new or empty folder")
        old = read_manifest(f)
        mine = self.identity
        theirs = {k: old.get(k) for k in mine}
        if mine != theirs:
            what = [k for k in mine if mine[k] != theirs[k]]
            raise LJBreakInputError(
                f"{f} holds another sweep (its {', '.join(what).replace('deck_sha256', 'deck contents')} "
                f"differ from this one's); give a new folder, or rerun that sweep's own command "
                f"to resume it")
        self.resuming = True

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
        """Write ``sweep.json`` once (kept on resume)."""
        if self.manifest.is_file():
            return
        from . import __version__
        self.folder.mkdir(parents=True, exist_ok=True)
        data = {**self.identity, "created": time.strftime("%Y-%m-%d %H:%M:%S"),
                "ljbreak_version": __version__, "stage1_vars": list(self.stage1_vars)}
        write_atomic(self.manifest, json.dumps(data, indent=2) + "\n")

    # -- state of runs ----------------------------------------------------------
    def summary(self, run):
        """A run's ``summary.json`` (None while unfinished, or when damaged: it is redone)."""
        s = read_json(self.run_dir(run) / layout.SUMMARY, default=None, corrupt=None)
        return s if isinstance(s, dict) and s.get("status") in ("ok", "failed") else None

    def finished(self, run, retry_failed=False):
        s = self.summary(run)
        return s is not None and (s.get("status") == "ok" or not retry_failed)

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
        """Clear an unfinished attempt, write ``params.json`` and ``command.txt``; the argv.

        With ``resume`` (a SLURM task), an unfinished attempt that wrote a whole stage-2
        restart is kept as the run's next part and continued (``-var resume``,
        :func:`ljbreak.parts.shelve`); ``extra``: more deck variables for this attempt.
        """
        rd = self.run_dir(run)
        extra = dict(extra or {})
        if rd.exists():  # an unfinished attempt (nothing finished is in it)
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
        """Record a run whose process ended (or was stopped after ``timed_out`` s); its summary."""
        rd = self.run_dir(run)
        s = self.summary(run)
        wall += parts.earlier_wall(rd)  # a run continued from earlier parts: all of them
        if rc == 0 and s is not None and s.get("status") == "ok" and not timed_out:
            s["wall_time"] = wall
        else:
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
            if not reason and rc == 0:
                reason = "the runner exited without writing summary.json"
            code = f"killed by signal {-rc}" if rc < 0 else f"exit status {rc}"
            s = {"status": "failed", "reason": f"{reason} ({code})" if reason else code,
                 "exit_code": rc, "wall_time": wall, "run_id": run.run_id, "name": run.name,
                 "params": run.vars, "lammps_version": runner.get("lammps_version", ""),
                 "plugin_version": runner.get("plugin_version", "")}
        (rd / layout.PGID).unlink(missing_ok=True)
        write_atomic(rd / layout.SUMMARY, json.dumps(s, indent=2, sort_keys=True) + "\n")
        return s

    def run(self, jobs=1, progress=True, retry_failed=False, stream=None, run_timeout=None):
        """Run every unfinished run; return the list of summaries (None: not run).

        Parameters
        ----------
        jobs : int
            Runs at the same time.
        run_timeout : float, optional
            Seconds a run may take; a run still going then is stopped and
            recorded as failed (timed out). None or 0: no limit.
        progress : bool
            A tqdm bar (done, running, failed, ETA); else one line per run.
        retry_failed : bool
            Run again the runs recorded as failed.
        stream : file, optional
            Where progress goes (default stderr).

        Raises
        ------
        KeyboardInterrupt
            After stopping the running runs (they are redone on resume).
        """
        from tqdm import tqdm

        stream = stream or sys.stderr
        self.lock()
        self.write_manifest()
        (self.folder / layout.CACHE).mkdir(exist_ok=True)
        pending = [r for r in self.runs if not self.finished(r, retry_failed)]
        for r in self.runs:  # a runner that finished while no sweep was there to record it
            if r not in pending:
                (self.run_dir(r) / layout.PGID).unlink(missing_ok=True)
        done_before = len(self.runs) - len(pending)
        failed = sum(1 for r in self.runs if (self.summary(r) or {}).get("status") == "failed"
                     and r not in pending)
        # A stage-1 group is seeded once one of its runs has finished ok: its restart exists.
        # (After a failed first run, the next run of the group computes it, again alone.)
        seeded = {self.stage1_key(r) for r in self.runs
                  if (self.summary(r) or {}).get("status") == "ok"}
        running = {}
        bar = tqdm(total=len(self.runs), initial=done_before, unit="run", file=stream,
                   disable=not progress, dynamic_ncols=True, desc="sweep")

        def status():
            bar.set_postfix_str(f"running {len(running)}, failed {failed}", refresh=True)

        status()
        try:
            while pending or running:
                for r in list(pending):
                    if len(running) >= max(1, jobs):
                        break
                    key = self.stage1_key(r)
                    if key not in seeded and any(self.stage1_key(o) == key for o, _, _ in running.values()):
                        continue  # the group's first run is computing stage 1
                    running[r.run_id] = (r, self._start(r), time.time())
                    pending.remove(r)
                    status()
                for rid, (r, proc, t0) in list(running.items()):
                    rc = proc.poll()
                    late = run_timeout and rc is None and time.time() - t0 > run_timeout
                    if rc is None and not late:
                        continue
                    if late:
                        processes.stop(proc)
                        rc = proc.returncode
                    del running[rid]
                    s = self.record(r, rc, time.time() - t0, timed_out=run_timeout if late else None)
                    if s["status"] == "ok":
                        seeded.add(self.stage1_key(r))
                    else:
                        failed += 1
                    bar.update(1)
                    status()
                    if not progress:
                        print(f"[sweep] {r.label}: {s['status']}"
                              + (f" ({s.get('reason')})" if s["status"] != "ok" else ""),
                              file=stream, flush=True)
                    self.write_table()
                time.sleep(0.1)
        except BaseException:
            for r, proc, _ in running.values():
                processes.stop(proc)
            try:
                self.write_table()
            except OSError:
                pass  # the error being raised (e.g. the disk is full) is the one to report
            raise
        finally:
            bar.close()
        self.write_table()
        return [self.summary(r) for r in self.runs]

    # -- the table ----------------------------------------------------------------
    def table_rows(self):
        """Rows of the results table (dicts), in sweep order."""
        return table.rows(self.runs, [self.summary(r) for r in self.runs])

    def write_table(self):
        """Write ``results.csv`` atomically; return its path."""
        return table.write_table(self.folder / layout.TABLE, self.table_rows())
