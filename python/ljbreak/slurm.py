"""Sweeps on SLURM: each run one task of a job array, in the sweep's own folder.

``ljbreak sweep OUT ... --scheduler slurm [--partition P] [--time T] [--np R]
[--nodes N] [--account A] [--sbatch "OPTIONS"] [--resubmit [S]]`` plans the sweep as a local
sweep does (same ``sweep.json``, ``runs/ID/``, ``stage1-cache/``), then submits
the runs that need running (:func:`ljbreak.sweep.needs_running`) and are not already
queued or running as at most
two arrays of ``OUT/slurm/task.sh``, whose task ``I`` runs
``python -m ljbreak.slurm task OUT I``: run ``I`` of the sweep, under ``srun``
(or ``mpirun``) with R ranks, recorded exactly as the local sweep records it
(``summary.json``, ``results.csv``).

Stage 1 once per group (:meth:`ljbreak.sweep.Sweep.seeded_groups`): the first run that
needs running of each stage-1 group whose packing is not yet computed goes into a first array; every other run goes into
a second array with ``--dependency=afterany:FIRST``. ``afterany``, not
``afterok``: a first run can fail for reasons of its own (a stage-2 value, a
too small ``stack_tmax``) and ``afterok`` would then leave the whole second
array pending for ever. Instead a task whose group has no successful run yet
takes the group's lock (``flock`` on ``OUT/slurm/locks/``) for its whole run,
so after a failed first run the group's next run computes stage 1 alone and
the others wait for it and reuse it.

Never twice: a run is submitted only when it has no ``summary.json`` (or a
failed one, with ``--retry-failed``) and the scheduler (``squeue``, then
``sacct`` where accounting is on) does not hold its last job as pending or
running; a task also locks its run and does nothing when the run needs no running.

Time limits: a task that the scheduler stops (``scancel``, its time limit, a
preemption) leaves its run unfinished, without a summary. The next task of that
run (the next submission, a requeue) resumes it from its last whole stage-2
restart (:mod:`ljbreak.parts`: the stopped ``out/`` becomes ``part-K``), or, stopped
in stage 1 or before its first restart, runs it again (stage 1 from the cache
when another run computed it). With ``--time``, a task chooses ``restart_dt`` from
its limit (:func:`restart_choice`). With ``--resubmit S`` (``--signal=B:USR1@S``),
a task warned S seconds before its limit stops its run and, if it wrote a new
restart, submits its successor (``--dependency=afterany`` on itself: it starts
once this one has ended and resumes the run, and ``jobs.json`` names it at once, so that a submission
meanwhile does not submit the run again).

``OUT/slurm/``: ``task.sh``, ``jobs.json`` (run ID to its last job ``A_I``, with the
options and task arguments it was submitted with), ``logs/A_I.out`` (each task's
output), ``locks/``.
"""

import argparse
import fcntl
import getpass
import hashlib
import json
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field

from . import layout, parts
from .errors import LJBreakInputError
from .fileio import read_json, write_atomic
from .runparams import RunParams
from .table import summary_value
from .text import plural

#: Scheduler states of a job that will still run, or is running.
ACTIVE = {"PENDING": "queued", "REQUEUED": "queued", "REQUEUE_HOLD": "queued",
          "REQUEUE_FED": "queued", "RESV_DEL_HOLD": "queued", "SUSPENDED": "running",
          "CONFIGURING": "running", "RUNNING": "running", "COMPLETING": "running",
          "RESIZING": "running", "SIGNALING": "running", "STAGE_OUT": "running"}

_TIME = re.compile(r"(?:(?P<d>\d+)-(?P<dh>\d+)(?::(?P<dm>\d+)(?::(?P<ds>\d+))?)?"
                   r"|(?P<a>\d+)(?::(?P<b>\d+)(?::(?P<c>\d+))?)?)")


def parse_time(text):
    """A SLURM time limit (MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS) in seconds.

    Raises
    ------
    LJBreakInputError
        Any other text.
    """
    m = _TIME.fullmatch(str(text).strip())
    if not m:
        raise LJBreakInputError(
            f"--time {text!r}: not a SLURM time limit; give MM, MM:SS, HH:MM:SS, D-HH, "
            f"D-HH:MM or D-HH:MM:SS (e.g. 30, 2:00:00, 1-12)")
    n = {k: int(v) for k, v in m.groupdict().items() if v is not None}
    if "d" in n:
        return ((n["d"] * 24 + n["dh"]) * 60 + n.get("dm", 0)) * 60 + n.get("ds", 0)
    if "c" in n:
        return (n["a"] * 60 + n["b"]) * 60 + n["c"]
    return n["a"] * 60 + n.get("b", 0)


@dataclass
class Options:
    """What ``sbatch`` gets for every task: one run with ``ranks`` MPI ranks."""

    ranks: int = 1
    partition: str = None
    time: str = None
    nodes: int = None
    account: str = None
    extra: list = field(default_factory=list)
    launcher: str = "auto"
    throttle: int = None
    resubmit: int = None

    def sbatch_args(self):
        args = [f"--ntasks={self.ranks}", "--cpus-per-task=1"]
        for flag, value in (("--partition", self.partition), ("--time", self.time),
                            ("--nodes", self.nodes), ("--account", self.account)):
            if value is not None:
                args.append(f"{flag}={value}")
        if self.resubmit:  # to the batch shell only: the task stops its run itself
            args.append(f"--signal=B:USR1@{self.resubmit}")
        return args + list(self.extra)

    def task_args(self, retry_failed=False):
        """The task's own options (``python -m ljbreak.slurm task``) for these options."""
        args = ["--launcher", self.launcher] + (["--retry-failed"] if retry_failed else [])
        if self.time is not None:
            args += ["--time-limit", str(parse_time(self.time))]
        return args + (["--resubmit"] if self.resubmit else [])


def _tool(name):
    path = shutil.which(name)
    if not path:
        raise LJBreakInputError(
            f"--scheduler slurm: no {name} on PATH: run on a SLURM login node, or load the "
            f"cluster's slurm module (module load slurm)")
    return path


def _query(cmd, what):
    """stdout of a SLURM command, or a named error with its message."""
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    except (OSError, subprocess.TimeoutExpired) as err:
        raise LJBreakInputError(f"{what}: {' '.join(cmd)}: {err}") from None
    if p.returncode != 0:
        msg = (p.stderr.strip() or p.stdout.strip() or f"exit status {p.returncode}").splitlines()[-1]
        raise LJBreakInputError(f"{what}: {' '.join(cmd[:2])} failed: {msg}")
    return p.stdout


def check(opts, runs=None):
    """Named errors for what ``sbatch`` would refuse later, before anything is written.

    ``runs``: the sweep's number of runs, which the scheduler's ``MaxArraySize`` bounds.
    """
    _tool("sbatch")
    if opts.time is not None:
        parse_time(opts.time)
    if opts.resubmit is not None and opts.time is None:
        raise LJBreakInputError(f"--resubmit {opts.resubmit}: needs --time (SLURM sends its "
                                f"warning signal only before a time limit)")
    if opts.resubmit is not None and opts.resubmit >= parse_time(opts.time):
        raise LJBreakInputError(
            f"--resubmit {opts.resubmit}: SLURM signals a task that many seconds before its "
            f"time limit, which must be longer (--time {opts.time}: {parse_time(opts.time)} s)")
    if opts.launcher not in LAUNCHERS:
        raise LJBreakInputError(f"--launcher {opts.launcher!r}: must be auto, srun or mpirun")
    _check_partition(opts.partition)
    limit = _max_array_size() if runs is not None else None
    if limit is not None and runs > limit:
        raise LJBreakInputError(f"the sweep has {plural(runs, 'run')}; the scheduler's "
                                f"MaxArraySize ({limit}) allows array indices below "
                                f"it only: split the sweep (nothing was written)")


def _check_partition(partition):
    """The partition must be one ``sinfo`` lists; none given: the cluster needs a default."""
    out = _query([_tool("sinfo"), "-h", "-o", "%P"], "--partition")
    known = [p.rstrip("*") for p in out.split()]
    if partition is None and not any(p.endswith("*") for p in out.split()):
        raise LJBreakInputError(f"--scheduler slurm: this cluster has no default partition "
                                f"(sinfo lists: {', '.join(known) or 'none'}): give --partition")
    if partition is not None and partition not in known:
        raise LJBreakInputError(f"--partition {partition!r}: no such partition "
                                f"(sinfo lists: {', '.join(known) or 'none'})")


#: How a task starts its ranks: ``auto`` is ``mpirun`` for MPICH, else ``srun``.
LAUNCHERS = ("auto", "srun", "mpirun")


def launcher_words(kind, ranks):
    """Words before the runner for ``ranks`` ranks inside the allocation (none for 1).

    ``srun --mpi=TYPE`` with the PMI the environment's MPI speaks (Debian's Open MPI: PMIx
    only; MPICH: PMI-2; a set ``SLURM_MPI_TYPE`` wins). ``auto`` takes MPICH's own
    ``mpirun`` (hydra, which starts its proxies through SLURM): the PyPI wheel's MPICH under
    ``srun --mpi=pmi2`` failed in MPI_Init (UCX "Message truncated") in 5 of 10 tries here.
    """
    from .mpirun import flavor_of, mpirun_prefix, real_mpirun

    if ranks <= 1:
        return []
    try:
        flavor = flavor_of(real_mpirun())
    except FileNotFoundError:
        flavor = "unknown"
    if kind == "mpirun" or (kind == "auto" and flavor == "mpich"):
        return mpirun_prefix(ranks)
    words = ["srun", f"--ntasks={ranks}"]
    mpi = {"openmpi": "pmix", "mpich": "pmi2"}.get(flavor)
    if mpi and not os.environ.get("SLURM_MPI_TYPE"):
        words.append(f"--mpi={mpi}")
    return words


# -------------------------------------------------------------------- the scheduler's view
def job_states(job_ids):
    """``{job_id: STATE}`` the scheduler reports for these ``A_I`` ids (missing: unknown).

    ``squeue`` knows pending, running and recently ended jobs; ``sacct`` (if
    accounting is on) the older ones.

    Raises
    ------
    LJBreakInputError
        When ``squeue`` cannot answer: without it nothing can be resubmitted safely.
    """
    wanted = set(job_ids)
    if not wanted:
        return {}
    out = _query([_tool("squeue"), "-h", "-r", "-t", "all", f"--user={getpass.getuser()}",
                  "-o", "%i|%T"], "the scheduler's queue")
    states = {}
    for line in out.splitlines():
        jid, _, state = line.strip().partition("|")
        if jid in wanted:
            states[jid] = state.strip()
    rest = sorted(wanted - set(states))
    sacct = shutil.which("sacct")
    if rest and sacct:
        try:
            p = subprocess.run([sacct, "-n", "-X", "-P", "-o", "JobID,State", "-j", ",".join(rest)],
                               capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
        except (OSError, subprocess.TimeoutExpired):
            p = None
        if p is not None and p.returncode == 0:
            for line in p.stdout.splitlines():
                jid, _, state = line.partition("|")
                if jid in wanted and jid not in states:
                    states[jid] = state.split()[0] if state.split() else ""
    return states


# -------------------------------------------------------------------- the sweep's slurm folder
def read_jobs(folder):
    """``{run_id: {"job": "A_I", "submitted": ...}}`` of a sweep folder ({} if none)."""
    jobs = read_json(layout.slurm_dir(folder) / layout.SLURM_JOBS, default={}, corrupt={})
    return jobs if isinstance(jobs, dict) else {}


def active_runs(folder):
    """``{run_id: STATE}`` of the runs whose last job is queued or running."""
    jobs = read_jobs(folder)
    if not jobs:
        return {}
    states = job_states([j["job"] for j in jobs.values()])
    return {rid: states[j["job"]] for rid, j in jobs.items() if states.get(j["job"]) in ACTIVE}


@contextmanager
def _flock(path, block=True):
    """Hold an exclusive ``flock`` on ``path`` (yields False if taken and ``block`` is False)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | (0 if block else fcntl.LOCK_NB))
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def _group_name(sweep, run):
    return hashlib.sha256(json.dumps(sweep.stage1_key(run)).encode()).hexdigest()[:16]


# -------------------------------------------------------------------- restarts and time limits
#: A task's time limit over the wall time between two restarts: at most a quarter of a job's
#: work is redone after it is stopped.
RESTARTS_PER_LIMIT = 4


def _timed(sweep):
    """``(wall seconds per time unit, dt)`` of the slowest run of the sweep that completed,
    or None.

    Its whole wall time (stage 1 and the analysis too) over its simulated time (``t_last``):
    more than stage 2 alone takes, so restarts chosen from it come early rather than late.
    """
    timed = []
    for r in sweep.runs:
        s = sweep.summary(r) or {}
        simulated = summary_value(s, "t_last") or 0
        if s.get("status") == "ok" and s.get("wall_time") and simulated > 0:
            timed.append((s["wall_time"] / simulated, _time_step(sweep.run_dir(r))))
    return max(timed) if timed else None


def _time_step(run_dir):
    """The stage-2 time step of a run that completed (0 if its parameters cannot be read)."""
    try:
        return RunParams.from_run_dir(run_dir).dt
    except LJBreakInputError:
        return 0.0


def restart_choice(sweep, run, limit):
    """``(restart_dt, note)`` for a task of ``run`` whose time limit is ``limit`` seconds.

    ``restart_dt``: a restart every ``limit / RESTARTS_PER_LIMIT`` of wall time at the speed
    of the sweep's slowest run that completed (two significant digits, at least dt), or None: the
    run's own (its ``restart_dt``, else the deck's t_end/4). ``note``: what was chosen, or a
    warning that a restart does not fit in the time limit; None when there is nothing to say.
    """
    given = run.vars.get("restart_dt")
    if given is not None and float(given) == 0:
        return None, (f"{run.label}: restart_dt = 0 writes no restarts: a task stopped by its time "
                      f"limit ({limit} s) starts this run again from t = 0")
    speed = _timed(sweep)
    if speed is None:
        return None, None if given is not None else (
            "no run of this sweep has completed yet to time: the deck's t_end/4 until one has")
    rate, dt = speed
    value = float(given) if given is not None else max(
        float(f"{limit / RESTARTS_PER_LIMIT / rate:.2g}"), float(run.vars.get("dt", dt)))
    if value * rate >= limit:
        return None if given is not None else value, (
            f"{run.label}: restart_dt = {value:g} takes about {value * rate:.0f} s here (the "
            f"slowest run that completed: {rate:.3g} s per time unit), not less than the time limit "
            f"({limit} s): a task stopped by it has no new restart to continue from; give a "
            f"smaller restart_dt or a longer --time")
    if given is not None:
        return None, None
    return value, (f"{value:g} (a restart every ~{value * rate:.0f} s at the slowest completed "
                   f"run's {rate:.3g} s per time unit, {RESTARTS_PER_LIMIT} per time limit)")


# -------------------------------------------------------------------- submission
def _task_script(sweep):
    path = layout.slurm_dir(sweep.folder) / layout.SLURM_SCRIPT
    text = ("#!/bin/bash\n"
            "# One task of an ljbreak sweep's job array: run number $SLURM_ARRAY_TASK_ID of\n"
            "# sweep.json (written by ljbreak sweep --scheduler slurm; arguments: its options).\n"
            f"exec {shlex.quote(sys.executable)} -m ljbreak.slurm task "
            f"{shlex.quote(str(sweep.folder))} \"$SLURM_ARRAY_TASK_ID\" \"$@\"\n")
    write_atomic(path, text)
    path.chmod(0o755)
    return path


def _max_array_size():
    out = _query([_tool("scontrol"), "show", "config"], "the scheduler's configuration")
    m = re.search(r"^MaxArraySize\s*=\s*(\d+)", out, re.M)
    return int(m.group(1)) if m else 1001


def _sbatch(sweep, opts, indices, task_args, dependency=None, label="runs"):
    """Submit one array over ``indices`` of the sweep's runs; its job ID."""
    spec = ",".join(map(str, indices)) + (f"%{opts.throttle}" if opts.throttle else "")
    logs = layout.slurm_dir(sweep.folder) / layout.SLURM_LOGS
    logs.mkdir(parents=True, exist_ok=True)
    cmd = [_tool("sbatch"), "--parsable", f"--array={spec}",
           f"--job-name=ljbreak-{label}-{sweep.folder.name}"[:60], f"--chdir={sweep.folder}",
           f"--output={logs}/%A_%a.out", *opts.sbatch_args()]
    if dependency:
        cmd.append(f"--dependency=afterany:{':'.join(dependency)}")
    cmd += [str(_task_script(sweep)), *task_args]
    out = _query(cmd, "sbatch")
    return out.strip().split(";")[0]


def submit(sweep, opts, retry_failed=False, log=print):
    """Submit every run of ``sweep`` that needs running and is neither queued nor running.

    Returns
    -------
    dict
        ``{"stage1": job or None, "runs": job or None, "submitted": [...run IDs],
        "active": [...run IDs already queued or running], "ended": n}`` (``ended``: the
        runs that need no running, :func:`ljbreak.sweep.needs_running`).
    """
    made = not sweep.folder.exists()
    new = made or not any(sweep.folder.iterdir())
    sweep.lock()
    try:
        sweep.write_manifest()
        (sweep.folder / layout.CACHE).mkdir(exist_ok=True)
        with _jobs_lock(sweep.folder):
            return _submit_locked(sweep, opts, retry_failed, log)
    except LJBreakInputError as err:
        # a refusal of the first submission (sbatch, the scheduler's limits): nothing is
        # queued, so nothing of this new sweep stays (status would list its runs unfinished).
        # Only what this call made goes: the folder if it made it, else what it put in the
        # empty folder it was given. (An interrupt leaves the folder: a job may be queued.)
        if not new or read_jobs(sweep.folder):
            raise
        for entry in [sweep.folder] if made else list(sweep.folder.iterdir()):
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry, ignore_errors=True)
            else:
                entry.unlink(missing_ok=True)
        gone = f"{sweep.folder} removed" if made else f"what it wrote in {sweep.folder} removed"
        raise LJBreakInputError(f"{err} (nothing was submitted; {gone})") from None


def _arrays(sweep, todo, jobs, active):
    """``(seeds, rest, waits)``: the runs of the first array, of the second, and the jobs the
    second waits for. A group's first run to do computes its packing, unless the group is
    seeded (:meth:`ljbreak.sweep.Sweep.seeded_groups`) or one of its runs is queued or running
    already (the others wait for it). One pass over the runs, whatever the number of groups."""
    seeded = sweep.seeded_groups()
    queued = {}
    for r in sweep.runs:
        if r.run_id in active:
            queued.setdefault(sweep.stage1_key(r), []).append(jobs[r.run_id]["job"])
    seeds, rest, waits = [], [], set()
    groups = {}
    for i in todo:
        groups.setdefault(sweep.stage1_key(sweep.runs[i]), []).append(i)
    for key, members in groups.items():
        if key in seeded:
            rest += members
        elif key in queued:
            waits.update(queued[key])
            rest += members
        else:
            seeds.append(members[0])
            rest += members[1:]
    return seeds, rest, waits


def _submit_locked(sweep, opts, retry_failed, log):
    jobs = read_jobs(sweep.folder)
    active = active_runs(sweep.folder)
    todo = [i for i, r in enumerate(sweep.runs)
            if sweep.needs_running(r, retry_failed) and r.run_id not in active]
    result = {"stage1": None, "runs": None, "submitted": [sweep.runs[i].run_id for i in todo],
              "active": sorted(active),
              "ended": sum(1 for r in sweep.runs if not sweep.needs_running(r))}
    if not todo:
        return result
    limit = _max_array_size()
    if max(todo) >= limit:
        raise LJBreakInputError(f"the sweep has {len(sweep.runs)} runs; the scheduler's "
                                f"MaxArraySize ({limit}) allows array indices below it only: "
                                f"split the sweep")
    seeds, rest, waits = _arrays(sweep, todo, jobs, active)
    task_args = opts.task_args(retry_failed)
    if opts.time is not None:
        for line in sorted({restart_choice(sweep, r, parse_time(opts.time))[1] or ""
                            for r in (sweep.runs[i] for i in todo)} - {""}):
            log(f"[slurm] restart_dt: {line}")
    stamp = time.strftime("%Y-%m-%d %H:%M:%S")
    record = {"submitted": stamp, "options": asdict(opts), "task_args": task_args}
    if seeds:
        result["stage1"] = _sbatch(sweep, opts, sorted(seeds), task_args, label="stage1")
        jobs.update({sweep.runs[i].run_id: {"job": f"{result['stage1']}_{i}", **record}
                     for i in seeds})
        waits.add(result["stage1"])
        _write_jobs(sweep.folder, jobs)
        log(f"[slurm] job {result['stage1']}: {plural(len(seeds), 'run')} that compute"
            f"{'s' if len(seeds) == 1 else ''} a stage-1 packing first")
    if rest:
        result["runs"] = _sbatch(sweep, opts, sorted(rest), task_args,
                                 dependency=sorted(waits) or None, label="runs")
        jobs.update({sweep.runs[i].run_id: {"job": f"{result['runs']}_{i}", **record}
                     for i in rest})
        _write_jobs(sweep.folder, jobs)
        log(f"[slurm] job {result['runs']}: {plural(len(rest), 'run')}"
            + (f", after {', '.join(sorted(waits))}" if waits else ""))
    return result


def _jobs_lock(folder):
    """The lock of ``jobs.json``: a submission and a task submitting its successor."""
    return _flock(layout.slurm_dir(folder) / layout.SLURM_LOCKS / "jobs.lock")


def _write_jobs(folder, jobs):
    write_atomic(layout.slurm_dir(folder) / layout.SLURM_JOBS, json.dumps(jobs, indent=2, sort_keys=True) + "\n")


def refuse_if_active(folder):
    """A local sweep must not run runs that SLURM tasks hold: refuse while any is queued or
    running (the folder has no SLURM jobs, or no ``squeue`` here: nothing to refuse)."""
    if not (layout.slurm_dir(folder) / layout.SLURM_JOBS).is_file() or not shutil.which("squeue"):
        return
    active = active_runs(folder)
    if active:
        raise LJBreakInputError(f"{folder}: {plural(len(active), 'run')} of this sweep "
                                f"{'is' if len(active) == 1 else 'are'} queued or "
                                f"running on SLURM; wait for them (ljbreak status {folder}) or "
                                f"scancel them before running it here")


# -------------------------------------------------------------------- one task
def run_task(folder, index, launcher="auto", retry_failed=False, limit=None, resubmit=False):
    """Run run ``index`` of the sweep in ``folder`` and record it; the exit status.

    An earlier attempt's whole stage-2 restart is resumed (:meth:`Sweep.prepare_run`).
    ``limit``: the task's time limit in seconds, which sets ``restart_dt``
    (:func:`restart_choice`). ``resubmit``: on SIGUSR1 (``--signal=B:USR1@S``) the task
    stops its run and, if the run wrote a new restart, submits its own successor.

    0: completed ok, nothing to do (the run needs no running, or another task runs it right
    now), or resumed by a successor; 1: the run failed (recorded); 128 + signal: stopped by
    the scheduler, left unfinished (no summary), so that the next submission resumes it.
    """
    from .sweep import Sweep

    sweep = Sweep.open(folder, check_deck=True)
    if not 0 <= index < len(sweep.runs):
        raise LJBreakInputError(f"task {index}: the sweep has runs 0..{len(sweep.runs) - 1}")
    run = sweep.runs[index]
    locks = layout.slurm_dir(sweep.folder) / layout.SLURM_LOCKS
    with _flock(locks / f"{run.run_id}.lock", block=False) as mine:
        if not mine:
            print(f"[slurm] {run.run_id}: another task is running it; nothing to do", flush=True)
            return 0
        if not sweep.needs_running(run, retry_failed):
            print(f"[slurm] {run.run_id}: ended already; nothing to do", flush=True)
            return 0
        task = (launcher, limit, index if resubmit else None)
        if sweep.stage1_key(run) in sweep.seeded_groups():
            return _run_and_record(sweep, run, *task)
        # no packing yet: compute it alone, or wait for the task of this group that does
        with _flock(locks / f"stage1-{_group_name(sweep, run)}.lock"):
            return _run_and_record(sweep, run, *task)


def _attempt(sweep, run, launcher, limit):
    """Prepare this task's attempt at ``run`` (resuming its last whole restart); the argv."""
    extra = {}
    if limit:
        value, note = restart_choice(sweep, run, limit)
        if value is not None:
            extra["restart_dt"] = f"{value:g}"
        if note:
            print(f"[slurm] {run.run_id}: restart_dt: {note}", flush=True)
    cmd = sweep.prepare_run(run, launcher=launcher_words(launcher, sweep.nprocs), resume=True,
                            extra=extra)
    kept = parts.earlier_parts(sweep.run_dir(run))
    if kept:
        print(f"[slurm] {run.run_id}: resuming {kept[-1]['folder']} from its "
              f"restart.{kept[-1]['restart']} (part {len(kept) + 1})", flush=True)
    return cmd


def _successor(sweep, run, index):
    """Submit the task that resumes ``run`` once this one has ended; its job ``A_I``.

    With the options of this run's last submission, recorded in ``jobs.json``.
    """
    with _jobs_lock(sweep.folder):
        jobs = read_jobs(sweep.folder)
        mine = jobs[run.run_id]
        job = _sbatch(sweep, Options(**mine["options"]), [index], mine["task_args"],
                      dependency=[os.environ["SLURM_JOB_ID"]], label="resume")
        jobs[run.run_id] = {**mine, "job": f"{job}_{index}",
                            "submitted": time.strftime("%Y-%m-%d %H:%M:%S")}
        _write_jobs(sweep.folder, jobs)
    return jobs[run.run_id]["job"]


def _stopped(sweep, run, sig, resubmit):
    """What a task stopped by signal ``sig`` does; its exit status."""
    if sig == signal.SIGUSR1 and resubmit is not None:
        if parts.whole_restart(sweep.run_dir(run) / layout.OUT) is None:
            print(f"[slurm] {run.run_id}: stopped before the time limit without a new restart "
                  f"(in stage 1, or restart_dt too long for --time): not resubmitted, left "
                  f"unfinished; the next submission resumes it", flush=True)
            return 128 + sig
        job = _successor(sweep, run, resubmit)
        print(f"[slurm] {run.run_id}: stopped before the time limit; job {job} resumes it",
              flush=True)
        return 0
    print(f"[slurm] {run.run_id}: stopped by signal {sig} (scancel or the time limit); "
          f"left unfinished, the next submission resumes it from its last whole restart",
          flush=True)
    return 128 + sig


def _run_and_record(sweep, run, launcher, limit=None, resubmit=None):
    """Run one attempt at ``run`` and record it (``resubmit``: the task's index, to submit its
    successor on SIGUSR1; None: no successor); the exit status."""
    stopped = []

    def stop(signum, frame):
        stopped.append(signum)
        if proc.poll() is None:  # SIGUSR1 is SLURM's warning only: the run ends as at scancel
            proc.send_signal(signal.SIGTERM if signum == signal.SIGUSR1 else signum)

    cmd = _attempt(sweep, run, launcher, limit)
    print(f"[slurm] {run.run_id}: {' '.join(cmd)}", flush=True)
    t0 = time.time()
    with open(sweep.run_dir(run) / layout.STDOUT, "w") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGUSR1):
        signal.signal(sig, stop)
    rc = proc.wait()
    # the scheduler signals every process of the step at once; give ours a moment
    if rc != 0 and not stopped:
        time.sleep(0.5)
    if stopped or rc in (-signal.SIGTERM, -signal.SIGKILL):
        return _stopped(sweep, run, stopped[0] if stopped else -rc, resubmit)
    s = sweep.record(run, rc, time.time() - t0)
    with _flock(layout.slurm_dir(sweep.folder) / layout.SLURM_LOCKS / "table.lock"):
        sweep.write_table()
    print(f"[slurm] {run.run_id}: {s['status']}"
          + (f" ({s.get('reason')})" if s["status"] != "ok" else ""), flush=True)
    return 0 if s["status"] == "ok" else 1


def main(argv=None):
    """``python -m ljbreak.slurm task SWEEP INDEX [--launcher auto|srun|mpirun] [--retry-failed]
    [--time-limit S] [--resubmit]``."""
    p = argparse.ArgumentParser(prog="python -m ljbreak.slurm", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    t = sub.add_parser("task", help="run one run of a sweep (a job array's task)")
    t.add_argument("folder")
    t.add_argument("index", type=int)
    t.add_argument("--launcher", default="auto", choices=LAUNCHERS)
    t.add_argument("--retry-failed", action="store_true")
    t.add_argument("--time-limit", type=int, metavar="S", help="the job's time limit, seconds")
    t.add_argument("--resubmit", action="store_true",
                   help="on SIGUSR1, stop the run and submit a task that resumes it")
    a = p.parse_args(argv)
    try:
        return run_task(a.folder, a.index, a.launcher, a.retry_failed, a.time_limit, a.resubmit)
    except LJBreakInputError as err:
        print(f"ljbreak.slurm: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
