"""Check a sweep's values with the deck's own checks, before anything is written.

A deck that accepts ``-var stage check`` (``inputs/soil_layer.in``) runs
all its input checks and stops with ``quit 0``, or with its own
``ERROR: soil_layer.in: NAME = VALUE: ...`` line, writing nothing. The
sweep runs it once for the first run's values and once for every other
value of each variable on top of them (at most :data:`PER_VARIABLE` values
of a variable), so each bad value is reported by name before the sweep folder
exists. The checks write nothing, not even a log (``-log none``). A combination of values that are
each fine but not together still fails at run time, with the same message
in ``results.csv``.
"""

import os
import signal
import subprocess
import sys
import tempfile
import threading
from concurrent.futures import ThreadPoolExecutor, wait
from pathlib import Path

from . import layout
from .errors import LJBreakInputError
from .text import plural
from .processes import check_stop

#: Values of one variable checked at most: a variable with more (a seed over 10^6 values)
#: has its smallest and largest numbers, numbers spread between them and its first words
#: checked; its other values are checked by their own runs.
PER_VARIABLE = 10


def supports_check(deck):
    """Does ``deck`` accept ``-var stage check``?"""
    try:
        return "x${stage} == xcheck" in Path(deck).read_text(errors="replace")
    except OSError:
        return False


def _number(text):
    try:
        return float(text)
    except ValueError:
        return None


def _spread(values, n=PER_VARIABLE):
    """At most ``n`` of ``values``: all if no more; else words first (half at most), then
    the smallest and the largest number and numbers evenly between them, in sorted order."""
    if len(values) <= n:
        return values
    numbers = sorted((v for v in values if _number(v) is not None), key=_number)
    words = [v for v in values if _number(v) is None][: n // 2 if numbers else n]
    k = n - len(words)
    if len(numbers) > k:
        numbers = [numbers[round(i * (len(numbers) - 1) / (k - 1))] for i in range(k)] \
            if k > 1 else numbers[:k]
    return words + list(dict.fromkeys(numbers))


def check_cases(runs, per_variable=PER_VARIABLE):
    """The variable sets to check, and ``{name: values not checked}``.

    The first run's set, then each other value of each variable on top of it (at most
    ``per_variable`` values of a variable: :func:`_spread`). One pass over the runs.
    """
    if not runs:
        return [], {}
    base = dict(runs[0].vars)
    values = {}
    for r in runs[1:]:
        for name, value in r.vars.items():
            if base.get(name) != value:
                values.setdefault(name, {})[value] = None
    cases, unchecked = [base], {}
    for name, found in values.items():
        chosen = _spread(list(found), per_variable)
        if len(chosen) < len(found):
            unchecked[name] = len(found) - len(chosen)
        cases += [{**base, name: v} for v in chosen]
    return cases, unchecked


class _Checks:
    """The check processes running (to be killed when the sweep is interrupted)."""

    def __init__(self):
        self.procs, self.lock, self.stopped = set(), threading.Lock(), False

    def run(self, cmd, timeout):
        """``(exit status, output)`` of ``cmd``; None for the status after ``timeout`` s."""
        with self.lock:
            if self.stopped:
                return -signal.SIGTERM, ""
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    stdin=subprocess.DEVNULL, text=True, start_new_session=True)
            self.procs.add(proc)
        try:
            out, _ = proc.communicate(timeout=timeout)
            return proc.returncode, out
        except subprocess.TimeoutExpired:
            self._kill(proc)
            return None, proc.communicate()[0]
        finally:
            with self.lock:
                self.procs.discard(proc)

    @staticmethod
    def _kill(proc):
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except OSError:
            pass

    def stop(self):
        with self.lock:
            self.stopped = True
            for proc in self.procs:
                self._kill(proc)


def _check_one(checks, deck, variables, timeout, paths=None):
    """None if the deck accepts ``variables``, else its error line.

    ``paths``: the ``outdir`` and ``cache`` the runs will get (the deck checks their
    characters and that they can be made and written; ``stage check`` makes neither), else
    names under the temporary folder that are never made. The deck runs through ``python -m
    ljbreak.runner --check``: ``-log none``, no run folder, nothing written anywhere.
    """
    never = Path(tempfile.gettempdir()) / "ljbreak-check-never-made"
    paths = paths or {"outdir": str(never / "out"), "cache": str(never / "cache")}
    cmd = [sys.executable, "-m", "ljbreak.runner", "--check", "--deck", str(deck)]
    for name, value in {**variables, "stage": "check", **paths}.items():
        cmd += ["--var", name, str(value)]
    rc, out = checks.run(cmd, timeout)
    if rc is None:
        return f"the deck's checks did not finish within {timeout:g} s"
    if rc == 0:
        return None
    lines = out.strip().splitlines()
    errors = [line for line in lines if line.startswith("ERROR")]
    return (errors or lines or [f"exit status {rc}"])[-1]


def check_values(deck, runs, jobs=None, timeout=120.0, folder=None, log=None):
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
        The sweep folder: every check gets the first run's ``outdir`` and the sweep's
        ``cache`` in it, so that a path the deck cannot take (a space, a quote, a
        folder it cannot make or write) is refused by name before the folder exists.
    log : callable, optional
        Told, in one line, which values are left to their runs (:data:`PER_VARIABLE`).

    Raises
    ------
    LJBreakInputError
        One line per refused value set, with the deck's message.
    KeyboardInterrupt
        After killing the checks still running.
    """
    if not supports_check(deck):
        return
    cases, unchecked = check_cases(runs)
    if unchecked and log:
        log("[ljbreak] pre-check: " + "; ".join(
            f"{name}: {plural(n, 'value')} left to their runs" for name, n in unchecked.items())
            + f" (at most {PER_VARIABLE} values of a variable are checked before the sweep)")
    base = cases[0] if cases else {}
    paths = None     # every case checks the sweep's own folders: what the runs will write
    if folder is not None and cases:
        paths = {"outdir": str(layout.run_dir(folder, runs[0].run_id) / layout.OUT),
                 "cache": str(Path(folder) / layout.CACHE)}
    checks = _Checks()
    pool = ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 1)
    try:
        futures = [pool.submit(_check_one, checks, deck, c, timeout, paths) for c in cases]
        while wait(futures, timeout=0.2).not_done:
            check_stop()        # (a stop whose KeyboardInterrupt was lost)
        errors = [f.result() for f in futures]
    except BaseException:
        checks.stop()
        raise
    finally:
        pool.shutdown(wait=False, cancel_futures=True)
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
