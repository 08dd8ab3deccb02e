"""What every bench/ and studies/ script builds on: paths, LAMMPS instances and processes,
the one way to run the soil-layer deck, log timings, and a script's verdict on its own run.

Scripts run as ``scripts/with-lammps FLAVOR python bench/SCRIPT.py`` (or studies/SCRIPT.py)
import this and the other modules of :mod:`ljbreak.lab`, never another script.
"""

import json
import math
import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from ljbreak.loader import CHECKOUT
from ljbreak.logio import parse_log, timings
from ljbreak.mpirun import mpirun_prefix
from ljbreak.runner import deck_var_args
from ljbreak.scenario import DECK

#: The source checkout (scripts write under its build/ and docs/); the working folder when
#: the package runs installed.
REPO = CHECKOUT if CHECKOUT is not None else Path.cwd()

SECTIONS = ["Pair", "Neigh", "Comm", "Output", "Modify", "Other"]


def new_lmp(logfile="none"):
    """A quiet LAMMPS instance in this process, with the plugin loaded."""
    from lammps import lammps
    import ljbreak
    lmp = lammps(cmdargs=["-log", logfile, "-screen", "none", "-nocite"])
    ljbreak.load(lmp)
    return lmp


def run_lmp(args, log, timeout, cwd=None, nprocs=1):
    """One ``lmp`` process (under mpirun for nprocs > 1, one OpenMP thread per rank).

    Returns (return code, stdout + stderr, wall seconds); a timeout gives rc 124.
    """
    cmd = mpirun_prefix(nprocs) + ["lmp", "-screen", "none", "-log", str(log)] + list(args)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    t = time.time()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=cwd, env=env)
        rc, out = p.returncode, p.stdout + p.stderr
    except subprocess.TimeoutExpired:
        rc, out = 124, "timeout"
    return rc, out, time.time() - t


@dataclass
class DeckRun:
    """One run of the soil-layer deck (:func:`run_deck`): exit status, stdout + stderr, wall
    seconds and the outdir; ``record`` is what the deck wrote there (:mod:`ljbreak.record`)."""

    rc: int
    out: str
    wall: float
    outdir: Path

    @property
    def record(self):
        from ljbreak.record import read_record
        return read_record(self.outdir)


def run_deck(variables, log, timeout, nprocs=1, cwd=None, deck=DECK):
    """Run ``inputs/soil_layer.in`` (or ``deck``) once in an ``lmp`` process (:func:`run_lmp`).

    Parameters
    ----------
    variables : dict
        The deck's ``-var`` parameters, ``outdir`` included; values are written with ``str``.
    log : str or os.PathLike
        LAMMPS's ``-log`` (the deck opens its own in its outdir as soon as it starts).
    timeout : float
        Seconds; a run past it gives rc 124.
    nprocs : int
        MPI ranks (``mpirun`` for more than 1).
    cwd : str or os.PathLike, optional
    deck : str or os.PathLike

    Returns
    -------
    DeckRun
    """
    rc, out, wall = run_lmp(["-nocite", "-in", str(deck), *deck_var_args(variables)], log, timeout,
                            cwd=cwd, nprocs=nprocs)
    return DeckRun(rc, out, wall, Path(variables["outdir"]))


def run_error(text, out):
    """The first ``ERROR`` line of a run's log text, else of its output ``out``, else the
    output's last 300 characters."""
    errors = parse_log(text).errors + parse_log(out).errors
    return errors[0] if errors else out[-300:]


def parse_runs(text):
    """Every run of a LAMMPS log (:func:`ljbreak.logio.timings`): loop time, procs, steps,
    atoms, % CPU, neighbors per atom, ghost atoms per rank (the average), and each section of
    SECTIONS that has a min and max (not Other, of which LAMMPS prints the average only) as
    dict(min, avg, max, pct)."""
    return [dict(loop=t.loop, procs=t.procs, steps=t.steps, atoms=t.atoms, cpu=t.cpu,
                 neighs=t.neighs, ghosts=t.histograms.get("Nghost", {}).get("ave"),
                 **{s: v for s, v in t.sections.items()
                                     if s in SECTIONS and v["min"] is not None})
            for t in timings(text)]


def med(values):
    """Median, min, max and count of the values that are not None (None if there are none)."""
    v = [x for x in values if x is not None]
    return dict(median=statistics.median(v), min=min(v), max=max(v), n=len(v)) if v else None


def fmt_spread(ms, f="{:.3g}"):
    """``median (min–max)`` of a :func:`med` result, or a dash."""
    return f"{f.format(ms['median'])} ({f.format(ms['min'])}–{f.format(ms['max'])})" if ms else "—"


def study_args(doc, positional, choices, out, docs_help):
    """The command line of a study script (regime.py, ensemble.py): a positional choice,
    -j, --out (created; default ``out``) and --docs. Returns (args, out as a Path)."""
    import argparse
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(positional, choices=choices)
    ap.add_argument("-j", type=int, default=2)
    ap.add_argument("--out", default=str(out))
    ap.add_argument("--docs", action="store_true", help=docs_help)
    args = ap.parse_args()
    folder = Path(args.out)
    folder.mkdir(parents=True, exist_ok=True)
    return args, folder


def report_check(out, script, values, failed=(), name="check.json", smoke=None):
    """Write ``OUT/NAME``, a script's verdict on its own run, and return an exit status.

    ``values`` maps a name to ``(number, lo, hi)``: a result and the range it must lie in,
    derived from something other than the run (a theory, a count, an instruction count)
    and never a timing bound a busy machine could miss. ``smoke`` maps a name to a number
    that has no such bound (a speed, a ratio of speeds): it is reported, not checked, and
    does not count among the checks. ``failed`` lists the runs that failed, as text. A
    number that is missing, not finite or out of range fails the check, and so does any
    failed run; tests/test_bench.py runs each script's ``--quick`` and reads this file.
    The status is 0 when everything passed, 1 otherwise, for ``sys.exit``.
    """
    checks = []
    for quantity, (value, lo, hi) in values.items():
        value = None if value is None else float(value)     # numpy scalars too
        ok = value is not None and math.isfinite(value) and lo <= value <= hi
        checks.append(dict(name=quantity, value=value, lo=lo, hi=hi, ok=ok))
    reported = {k: None if v is None else float(v) for k, v in (smoke or {}).items()}
    verdict = dict(script=script, failed=list(failed), checks=checks, smoke=reported,
                   ok=not failed and all(c["ok"] for c in checks))
    Path(out).mkdir(parents=True, exist_ok=True)
    (Path(out) / name).write_text(json.dumps(verdict, indent=1))
    for c in checks:
        if not c["ok"]:
            print(f"[{script}] check failed: {c['name']} = {c['value']} outside [{c['lo']}, {c['hi']}]",
                  file=sys.stderr)
    for f in failed:
        print(f"[{script}] failed run: {f}", file=sys.stderr)
    print(f"[{script}] check: {sum(c['ok'] for c in checks)} of {len(checks)} numbers in range, "
          f"{len(failed)} failed runs -> {'ok' if verdict['ok'] else 'FAILED'} ({Path(out) / name})"
          + (f"; {len(reported)} smoke-run numbers reported, not checked" if reported else ""))
    return 0 if verdict["ok"] else 1
