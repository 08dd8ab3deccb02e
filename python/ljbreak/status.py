"""``ljbreak status DIR``: where each run of a sweep stands, local or on SLURM.

From the folder, the runs that ended: ``ok`` (``summary.json`` ok: it completed) and
``failed`` (failed, with its reason: ``run: ...`` for a failure of the run itself, which
stays failed until ``--retry-failed``; ``environment: ...`` for one of its environment, a
full disk or a kill from outside, which the next sweep of the folder runs again). For the
others, from the scheduler (``squeue``/``sacct``) for a sweep submitted with
``--scheduler slurm``: ``queued`` (with SLURM's reason, e.g. waiting for the stage-1 runs)
or ``running``; else ``running`` when a local sweep process holds the folder and has started
the run; else ``unfinished`` (never started, or stopped: cancelled, killed, its time limit;
what continuing the sweep runs again), with the scheduler's last word on it where it has
one. An unfinished run that a SLURM task can resume says from which restart (``resumes
from restart.STEP``).
"""

import fcntl
import shutil

from . import layout, parts, slurm
from .errors import LJBreakInputError
from .text import plural
from .sweep import ENVIRONMENT, Sweep

STATES = ("ok", "failed", "running", "queued", "unfinished")


def _local_sweep_running(folder):
    """Does a local sweep process hold the folder's lock?"""
    path = folder / layout.LOCK
    if not path.is_file():
        return False
    with open(path, "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(f, fcntl.LOCK_UN)
    return False


def _progress(run_dir):
    """The restart an unfinished run would be resumed from (its parts so far), or ""."""
    kept = parts.earlier_parts(run_dir)
    step = parts.whole_restart(run_dir / layout.OUT) if (run_dir / layout.OUT).is_dir() else None
    if step is None and not kept:
        return ""
    n = len(kept) + (step is not None)
    return (f"resumes from restart.{step if step is not None else kept[-1]['restart']} "
            f"({plural(n, 'part')} so far)")


def failure_detail(summary):
    """A failed run's reason, saying whose failure it is and what happens to it."""
    reason = summary.get("reason", "")
    if summary.get("failure") == ENVIRONMENT:
        return (f"environment: {summary.get('environment') or reason} (retried on the next run "
                f"of the sweep)" + (f"; {reason}" if summary.get("environment") else ""))
    return f"run: {reason}"


def sweep_status(folder):
    """One dict per run: ``run_id``, ``label``, ``state`` (one of :data:`STATES`), ``detail``."""
    sweep = Sweep.open(folder)
    jobs = slurm.read_jobs(sweep.folder)
    states = {}
    if jobs and shutil.which("squeue"):
        try:
            states = slurm.job_states([j["job"] for j in jobs.values()])
        except LJBreakInputError:
            states = {}  # scheduler unreachable: the folders still tell ok and failed
    local = _local_sweep_running(sweep.folder)
    rows = []
    for r in sweep.runs:
        s = sweep.summary(r)
        job = jobs.get(r.run_id, {}).get("job")
        queue = states.get(job, "")
        if s is not None:
            state = "ok" if s.get("status") == "ok" else "failed"
            detail = failure_detail(s) if state == "failed" else ""
        elif queue in slurm.ACTIVE:
            state, detail = slurm.ACTIVE[queue], f"job {job} {queue}"
        elif local and (sweep.run_dir(r) / layout.PARAMS).is_file():
            state, detail = "running", "local sweep"
        else:
            state = "unfinished"
            detail = f"job {job} {queue or 'not known to the scheduler'}" if job else ""
        if state in ("queued", "unfinished"):
            detail = "; ".join(filter(None, (detail, _progress(sweep.run_dir(r)))))
        rows.append({"run_id": r.run_id, "label": r.label, "state": state, "detail": detail,
                     "job": job or ""})
    return rows


def cmd_status(args):
    """Print the table and a count per state; exit status 0."""
    rows = sweep_status(args.folder)
    width = max(len(r["run_id"]) for r in rows)
    for r in rows:
        print(f"{r['run_id']:{width}s}  {r['state']:10s}  {r['label']}"
              + (f"  ({r['detail']})" if r["detail"] else ""))
    counts = {s: sum(1 for r in rows if r["state"] == s) for s in STATES}
    print(", ".join(f"{n:,} {s}" for s, n in counts.items() if n) + f" of {plural(len(rows), 'run')}")
    return 0
