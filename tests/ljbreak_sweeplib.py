"""Helpers of the Python-side tests: a tiny soil-layer run and the ljbreak command.

TINY is the smallest soil-layer problem that still shows the physics in a
few seconds: 150 particles, 5 rows, a gap of 12 opening at t = 2, 30 time
units of stage 2. Its values are deck variables (``-var``), so these tests
also check that the deck keeps them.
"""

import shutil
import subprocess
import sys
from pathlib import Path

from ljbreak_testlib import HANG, child_env
from ljbreak import scenario

REPO = Path(__file__).resolve().parents[1]
DECK = scenario.DECK

TINY = {"size": "small", "W": "30", "H": "4", "gap": "12", "t_remove": "2", "t_end": "30",
        "dump_dt": "1"}


def ljbreak(*args, timeout=HANG, **kw):
    """Run the ``ljbreak`` command (as ``python -m ljbreak``) and return the CompletedProcess."""
    return subprocess.run([sys.executable, "-m", "ljbreak", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, stdin=subprocess.DEVNULL, cwd=REPO,
                          env=child_env(), **kw)


def soil_deck(variables, nprocs=1, cwd=None, env=None, args=(), deck=DECK, timeout=HANG,
              popen=False):
    """The one way tests run the soil-layer deck: ``[mpirun -np N] lmp -in DECK``.

    Parameters
    ----------
    variables : dict
        ``-var NAME VALUE`` pairs (values made str; a None value leaves its name out).
    nprocs : int
        MPI ranks (1: no mpirun).
    cwd, env : optional
        Working folder; extra environment over :func:`conftest.child_env`.
    args : sequence of str
        More ``lmp`` arguments (``-screen none``, ``-sf gpu ...``).
    deck : str or os.PathLike
        The deck as given to ``-in`` (default :data:`DECK`, ``scenario.DECK``).
    timeout : float
        A guard against a hang (:data:`HANG`), not a time limit of the test.
    popen : bool
        Return the running :class:`subprocess.Popen` (output discarded, own session).

    Returns
    -------
    subprocess.CompletedProcess or subprocess.Popen
        Text output, stdout and stderr apart.
    """
    from ljbreak.mpirun import mpirun_prefix
    cmd = [*mpirun_prefix(nprocs), "lmp", "-in", str(deck), "-log", "none", "-nocite", *args]
    for key, value in variables.items():
        if value is not None:
            cmd += ["-var", key, str(value)]
    kw = dict(cwd=cwd, stdin=subprocess.DEVNULL, env={**child_env(), **(env or {})}, text=True)
    if popen:
        return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True, **kw)
    return subprocess.run(cmd, capture_output=True, timeout=timeout, **kw)


def tiny_run(folder, preset="weak", nprocs=1, **extra):
    """One completed, post-processed run of the TINY problem: a sweep of that one run in
    ``folder``, prepared by :meth:`ljbreak.sweep.Sweep.prepare_run` and recorded by
    :meth:`~ljbreak.sweep.Sweep.record` as a sweep does; the run's folder."""
    import time

    from ljbreak.sweep import Run, Sweep
    run = Run({**TINY, "preset": preset, **{k: str(v) for k, v in extra.items()}}, preset)
    sweep = Sweep(folder, [run], deck=DECK, nprocs=nprocs)
    sweep.write_manifest()
    t0 = time.time()
    proc = subprocess.run(sweep.prepare_run(run), capture_output=True, text=True, timeout=HANG,
                          stdin=subprocess.DEVNULL, env=child_env())
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    assert sweep.record(run, proc.returncode, time.time() - t0)["status"] == "ok"
    return sweep.run_dir(run)


def table_without_timing(path):
    """results.csv rows without the wall-time column (the only one that may differ)."""
    import csv
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r.pop("wall_time", None)
    return rows


def assert_same_run_table(continued, whole, rel=1e-4):
    """A table of runs continued from restarts against the same runs in one piece.

    A continued part rebuilds its neighbor lists at the restart's step, where the run in
    one piece did not, so its forces are summed in another order: the trajectories agree to
    rounding, and a printed 6-digit number can differ in its last digit. Text and integer
    columns (outcomes, broken bonds, fragments) must be equal; the others agree within
    ``rel``.
    """
    assert len(continued) == len(whole)
    for c, w in zip(continued, whole):
        assert c.keys() == w.keys()
        for key in c:
            try:
                x, y = float(c[key]), float(w[key])
            except ValueError:
                x = y = None
            if x is None or (x.is_integer() and y.is_integer()):
                assert c[key] == w[key], (c["run_id"], key, c[key], w[key])
            else:
                assert abs(x - y) <= rel * max(abs(x), abs(y)), (c["run_id"], key, c[key], w[key])


def runner_processes(folder, parent=None):
    """``{pid: run folder}`` of the live ``ljbreak.runner`` processes working under ``folder``.

    ``parent``: only the children of that process (a runner's forks, e.g. for
    the deck's ``shell`` commands, have its command line until they exec).
    """
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            words = (entry / "cmdline").read_bytes().decode(errors="replace").split("\0")
            state, ppid = (entry / "stat").read_text().rsplit(")", 1)[1].split()[:2]
        except (OSError, ValueError):
            continue
        if parent is not None and int(ppid) != parent:
            continue
        if state != "Z" and "ljbreak.runner" in words and "--run-dir" in words:
            run_dir = Path(words[words.index("--run-dir") + 1])
            if Path(folder) in run_dir.parents:
                found[int(entry.name)] = run_dir
    return found


def wait_for(pred, timeout=HANG):
    """Poll ``pred`` every 50 ms until it is true (True) or ``timeout`` seconds pass (False).

    ``timeout`` is a guard against a hang (:data:`HANG`); a test waits for a state, not a time.
    """
    import time
    end = time.time() + timeout
    while time.time() < end:
        if pred():
            return True
        time.sleep(0.05)
    return False


def killed_copy(full, cut, step):
    """A copy of the finished run ``full`` as a kill while writing restart.<step> leaves it,
    but for the restart itself and the log, which the caller cuts: no COMPLETED, no
    final.restart, no later restarts."""
    shutil.copytree(full, cut)
    for name in ("COMPLETED", "final.restart"):
        (cut / name).unlink()
    for p in cut.glob("restart.*"):
        if int(p.suffix[1:]) > step:
            p.unlink()
    return cut
