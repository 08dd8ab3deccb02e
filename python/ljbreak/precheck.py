"""Check a sweep's values with the deck's own checks, before anything is written.

A deck that accepts ``-var stage check`` (``inputs/soil_layer.in``) runs
all its input checks and stops with ``quit 0``, or with its own
``ERROR: soil_layer.in: NAME = VALUE: ...`` line, writing nothing. The
sweep runs it once for the first run's values and once for every other
value of each variable on top of them, so each bad value is reported
by name before the sweep folder exists. A combination of values that are
each fine but not together still fails at run time, with the same message
in ``results.csv``.
"""

import os
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from . import layout
from .errors import LJBreakInputError
from .logio import last_error


def supports_check(deck):
    """Does ``deck`` accept ``-var stage check``?"""
    try:
        return "x${stage} == xcheck" in Path(deck).read_text(errors="replace")
    except OSError:
        return False


def check_cases(runs):
    """The variable sets to check: the first run's, then each other value of each variable on it."""
    if not runs:
        return []
    base = dict(runs[0].vars)
    cases = [base]
    for r in runs[1:]:
        for name, value in r.vars.items():
            case = {**base, name: value}
            if case not in cases:
                cases.append(case)
    return cases


def _check_one(deck, variables, timeout, paths=None):
    """None if the deck accepts ``variables``, else its error line.

    ``paths``: the ``outdir`` and ``cache`` the runs will get (the deck checks their
    characters; ``stage check`` writes into neither), else folders in a scratch folder.
    """
    with tempfile.TemporaryDirectory(prefix="ljbreak-check-") as tmp:
        cmd = [sys.executable, "-m", "ljbreak.runner", "--deck", str(deck), "--run-dir", tmp,
               "--no-analyse"]
        paths = paths or {"outdir": f"{tmp}/out", "cache": f"{tmp}/cache"}
        for name, value in {**variables, "stage": "check", **paths}.items():
            cmd += ["--var", name, str(value)]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                                  stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            return f"the deck's checks did not finish within {timeout:g} s"
        if proc.returncode == 0:
            return None
        lines = (proc.stdout + proc.stderr).strip().splitlines()
        return (last_error(Path(tmp) / layout.STARTUP)
                or (lines[-1] if lines else f"exit status {proc.returncode}"))


def check_values(deck, runs, jobs=None, timeout=120.0, folder=None):
    """Raise with every value that the deck refuses.

    Parameters
    ----------
    deck : str or os.PathLike
    runs : list of ljbreak.sweep.Run
    jobs : int, optional
        Checks at the same time (default: the cores).
    timeout : float
        Seconds for one check.
    folder : str or os.PathLike, optional
        The sweep folder: the first check gets the first run's ``outdir`` and the
        sweep's ``cache`` in it, so that a path the deck cannot take (a space, a
        quote) is refused by name before the folder exists.

    Raises
    ------
    LJBreakInputError
        One line per refused value set, with the deck's message.
    """
    if not supports_check(deck):
        return
    cases = check_cases(runs)
    base = cases[0] if cases else {}
    paths = [None] * len(cases)
    if folder is not None and cases:
        paths[0] = {"outdir": str(layout.run_dir(folder, runs[0].run_id) / layout.OUT),
                    "cache": str(Path(folder) / layout.CACHE)}
    with ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 1) as pool:
        errors = list(pool.map(lambda c, p: _check_one(deck, c, timeout, p), cases, paths))
    if errors and errors[0]:  # the values every run shares: one message, not one per case
        cases, errors = cases[:1], errors[:1]
    bad = []
    for case, error in zip(cases, errors):
        if error:
            changed = {k: v for k, v in case.items() if base.get(k) != v} or case
            label = " ".join(f"{k}={v}" for k, v in changed.items()) or "the deck's defaults"
            bad.append(f"  {label}: {error}")
    if bad:
        raise LJBreakInputError("the deck refuses these values (nothing was written):\n"
                                + "\n".join(bad))
