"""Where things are in a sweep folder and in a run folder: the one owner of those paths.

::

    SWEEP/sweep.json        what the sweep is (deck and its hash, runs): continuing the sweep checks it
    SWEEP/sweep.lock        held by the sweep process running in the folder
    SWEEP/stage1-cache/     the deck's stage-1 restarts, shared by all runs (-var cache)
    SWEEP/runs/ID/          one run folder (below)
    SWEEP/results.csv       one row per run, rewritten after every run
    SWEEP/figures/, SWEEP/report.md, SWEEP/report.html
    SWEEP/slurm/            a SLURM sweep's own files (ljbreak.slurm):
        jobs.json           run ID -> array job and task, when submitted
        task.sh, logs/      the batch script and the scheduler's output
        locks/              file locks shared by the array's tasks

    RUN/params.json         the run's -var values, label, deck, ranks
    RUN/command.txt         the command that runs it
    RUN/pgid                process group of its runner while it runs (stops leftovers)
    RUN/runner.json         versions, wall time, the deck's variables as LAMMPS held them
    RUN/.variables.txt      LAMMPS's "info variables" output, read into runner.json, then deleted
    RUN/startup.log         what LAMMPS printed before the deck opened its own log
    RUN/stdout.txt          the runner's output
    RUN/out/                the deck's outdir (scenario: record.jsonl, log.lammps, dumps, COMPLETED)
    RUN/part-1/, part-2/    earlier parts of a run a SLURM task resumed (ljbreak.parts);
                            out/ is then the last part, resumed with -var resume
    RUN/parts.json          those parts: folder, wall time, the restart step each ended at
    RUN/summary.json        status and the table's numbers (ljbreak.postprocess)
    RUN/series.npz          the analysis results (ljbreak.series)

A deck run by hand (``lmp -in soil_layer.in -var outdir DIR``) makes DIR,
which is its own outdir: :func:`outdir` accepts both.
"""

from pathlib import Path

from . import scenario
from .errors import LJBreakInputError

MANIFEST = "sweep.json"
LOCK = "sweep.lock"
CACHE = "stage1-cache"
RUNS = "runs"
TABLE = "results.csv"
FIGURES = "figures"
REPORT_MD = "report.md"
REPORT_HTML = "report.html"
SLURM = "slurm"
SLURM_JOBS = "jobs.json"
SLURM_SCRIPT = "task.sh"
SLURM_LOGS = "logs"
SLURM_LOCKS = "locks"

PARAMS = "params.json"
COMMAND = "command.txt"
PGID = "pgid"
RUNNER = "runner.json"
VARIABLES = ".variables.txt"
STARTUP = "startup.log"
STDOUT = "stdout.txt"
OUT = "out"
PART = "part-"
PARTS = "parts.json"
SUMMARY = "summary.json"
SERIES = "series.npz"


def run_dir(folder, run_id):
    """The folder of run ``run_id`` in sweep folder ``folder``."""
    return Path(folder) / RUNS / run_id


def slurm_dir(folder):
    """The SLURM files of sweep folder ``folder``."""
    return Path(folder) / SLURM


def outdir(run_dir):
    """The deck's output folder of a run folder, after checking what the folder is.

    A sweep's run folder holds the deck's outdir as ``out/``; a folder that a
    deck run wrote by hand is its own outdir.

    Raises
    ------
    LJBreakInputError
        Naming what the folder is and what ``ljbreak analyse`` wants.
    """
    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise LJBreakInputError(f"{run_dir}: no such folder")
    if not run_dir.is_dir():
        raise LJBreakInputError(f"{run_dir} is a file, not a run folder")
    if (run_dir / MANIFEST).is_file():
        raise LJBreakInputError(
            f"{run_dir} is a sweep folder, not one run: analyse one of its runs "
            f"({run_dir / RUNS / 'ID'}), or draw the sweep's report with 'ljbreak report {run_dir}'")
    if (run_dir / OUT).is_dir():
        return run_dir / OUT
    if (run_dir / scenario.LOG).is_file() or (run_dir / scenario.MARKER).is_file():
        return run_dir
    raise LJBreakInputError(
        f"{run_dir} is not a run folder: expected a sweep's run folder (with {OUT}/{scenario.LOG} "
        f"and {OUT}/{scenario.MARKER}) or a soil-layer deck's outdir (with {scenario.LOG} and "
        f"{scenario.MARKER})")
