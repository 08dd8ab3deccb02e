"""Run one input deck through the ``lammps`` Python module, in its own process.

``python -m ljbreak.runner --deck DECK --run-dir DIR [--var NAME VALUE]...``
creates ``lammps.lammps(cmdargs=[-log DIR/log.lammps, -var ...])``, registers
``lj/break`` with :func:`ljbreak.load`, runs ``lmp.file(DECK)`` from the deck's
folder (as ``cd inputs && lmp -in deck`` would) and writes ``DIR/runner.json``
(versions, wall time, the deck's variables as LAMMPS saw them). It only runs:
its last step, unless ``--no-analyse``, is the one entry point of the
post-processing, :func:`ljbreak.postprocess.finish_run` (``DIR/summary.json``).

One process per run, because Debian's LAMMPS 2021 Python module has no C++
exceptions: a LAMMPS error ends the process. The sweep
(:mod:`ljbreak.sweep`) reads the exit status and the log's last ``ERROR``
line. Under ``mpirun -np N python -m ljbreak.runner ...`` every rank runs
LAMMPS and rank 0 alone writes files and post-processes, while the other
ranks wait for it (MPICH's launcher kills them all once one exits).

Exit status: 0 done; 1 LAMMPS failed (an exception, current LAMMPS only);
3 post-processing failed; anything else: the process died (Debian: a LAMMPS
error exits 1 from inside the library).
"""

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from . import layout
from .fileio import write_atomic


def plugin_version(path=None):
    """Version and git revision of the ``lj/break`` plugin library.

    Read from the module's info string in the library file, so it works for
    both builds without loading anything.

    Parameters
    ----------
    path : str or os.PathLike, optional
        The library (default: :func:`ljbreak.plugin_path` for this
        environment's LAMMPS, or ``$LJBREAK_PLUGIN``).

    Returns
    -------
    str
        E.g. ``"0.1.0 (git afa70b3b42f4)"``, or ``"unknown"``.
    """
    try:
        if path is None:
            from .loader import DEBIAN_VERSION, plugin_path
            flavor = os.environ.get("LJBREAK_FLAVOR")
            # the Debian build is the one for exactly that version, the current one for any later
            path = plugin_path(DEBIAN_VERSION if flavor == "debian" else DEBIAN_VERSION + 1)
        data = Path(path).read_bytes()
    except (OSError, ImportError):
        return "unknown"
    m = re.search(rb"lj/break v(\S+) \(git ([0-9A-Za-z_.-]+)\)", data)
    return f"{m.group(1).decode()} (git {m.group(2).decode()})" if m else "unknown"


def read_info_variables(path):
    """Variables listed by LAMMPS's ``info variables`` in a file.

    Returns
    -------
    dict of str to str
        Name to value: index and string variables as set, equal-style ones
        as last evaluated (else their formula).
    """
    out = {}
    try:
        text = Path(path).read_text()
    except OSError:
        return out
    for m in re.finditer(r"Variable\[\s*\d+\]:\s*(\S+?),\s*style\s*=\s*(\S+?),\s*def\s*=\s*(.*)", text):
        value = m.group(3).strip()
        if m.group(2) == "equal":
            # "FORMULA VALUE", or "FORMULA (undefined)" before its first evaluation;
            # the decks define their numbers as $(...), so the formula is the number.
            formula, _, current = value.rpartition(" ")
            value = formula if current == "(undefined)" or not formula else current
        out[m.group(1)] = value
    return out


def gpu_args(gpus):
    """The GPU package's switches for ``gpus`` devices (none for 0).

    Host-built neighbor lists (``neigh no``): lj/break/gpu needs them, and
    PoCL's device-built lists are wrong even for LAMMPS's own lj/cut/gpu
    (docs/gpu.md).
    """
    return ["-sf", "gpu", "-pk", "gpu", str(gpus), "neigh", "no"] if gpus else []


def lammps_problem(gpu=False):
    """None if this environment's LAMMPS Python module starts (with ``gpu``: and has the
    GPU package), else what is wrong, in words.

    Asked in a child process: a LAMMPS instance in the sweep's own process
    would leave MPI settings in its environment that confuse later mpiruns.
    """
    code = ("import ljbreak\n"        # (it loads the wheel's MPICH: ljbreak.loader.preload_mpich)
            "from lammps import lammps\n"
            "lmp = lammps(cmdargs=['-log', 'none', '-screen', 'none', '-nocite'])\n"
            "print('GPU' in lmp.installed_packages, lmp.version())")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       stdin=subprocess.DEVNULL)
    words = p.stdout.split()
    if p.returncode != 0 or not words:
        return (f"cannot start LAMMPS's Python module ({sys.executable}): "
                f"{(p.stderr.strip().splitlines() or ['?'])[-1]}")
    if gpu and words[0] != "True":
        return (f"this LAMMPS ({words[1]}) has no GPU package: build the gpu flavour "
                f"(bash scripts/setup.sh gpu) and run inside scripts/with-lammps gpu")
    return None


def lammps_cmdargs(run_dir, variables, gpus=0):
    """``cmdargs`` for ``lammps.lammps``: the log in the run folder, quiet screen, ``-var``s.

    ``run_dir`` None (``--check``): no log file at all (``-log none``, nor ``log.cite``),
    the screen on stdout, where the checks' messages go.
    """
    # The deck opens its own log in its outdir at once; what LAMMPS prints before
    # that (errors in the parameters) lands in startup.log.
    where = (["-log", "none"] if run_dir is None
             else ["-log", str(Path(run_dir) / layout.STARTUP), "-screen", "none"])
    args = [*where, "-nocite", *gpu_args(gpus)]
    for name, value in variables.items():
        args += ["-var", str(name), str(value)]
    return args


def _write_json(path, data):
    write_atomic(path, json.dumps(data, indent=2, sort_keys=True, default=str) + "\n")


def _meet():
    """Wait for every rank: an MPI reduction in a throwaway, silent LAMMPS instance.

    Under MPICH's launcher, once one rank's process exits the others are
    killed: ranks other than 0 must outlive rank 0's files and analysis.
    """
    from lammps import lammps

    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    for line in ("region meet block 0 1 0 1 -0.5 0.5 units box", "create_box 1 meet",
                 "variable meet equal $(count(all))"):
        lmp.command(line)
    lmp.close()


def check(deck, variables):
    """Run ``deck`` with ``variables`` (``-var stage check``) writing no file: the exit status.

    For :mod:`ljbreak.precheck`: the deck's messages on stdout (a refused value: its
    ``ERROR`` line, exit status 1), no log, no run folder.
    """
    from lammps import lammps

    import ljbreak
    deck = Path(deck).resolve()
    os.chdir(deck.parent)
    lmp = lammps(cmdargs=lammps_cmdargs(None, variables))
    try:
        ljbreak.load(lmp)
        lmp.file(str(deck))     # quit 0 once every check passed
    except Exception as err:  # current LAMMPS raises on ERROR; Debian's never returns
        text = str(err).strip()
        print(text if text.startswith("ERROR") else f"ERROR: {type(err).__name__}: {text}",
              flush=True)
        return 1
    finally:
        lmp.close()
    return 0


def run(deck, run_dir, variables, analyse=True, gpus=0):
    """Run ``deck`` once, write ``runner.json``, then (``analyse``) post-process it.

    Parameters
    ----------
    deck : str or os.PathLike
    run_dir : str or os.PathLike
        Existing run folder: gets ``startup.log``, ``runner.json``,
        ``summary.json``.
    variables : dict of str to str
        ``-var`` overrides, ``outdir`` included.
    analyse : bool
        Post-process after a successful run.
    gpus : int
        Devices for the GPU package (0: CPU styles).

    Returns
    -------
    int
        Exit status (see the module notes).
    """
    from lammps import lammps

    import ljbreak
    deck = Path(deck).resolve()
    run_dir = Path(run_dir).resolve()
    os.chdir(deck.parent)
    start = time.time()
    lmp = lammps(cmdargs=lammps_cmdargs(run_dir, variables, gpus))
    rank, nranks = lmp.extract_setting("world_rank"), lmp.extract_setting("world_size")
    # MPI may catch SIGTERM for itself; the sweep's parent-death signal must end the run
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    info = {"deck": str(deck), "variables_set": variables, "rank0_pid": os.getpid(),
            "lammps_version": lmp.version(), "plugin_version": plugin_version(),
            "flavor": os.environ.get("LJBREAK_FLAVOR", "unknown"), "ranks": nranks,
            "gpus": gpus}
    try:
        ljbreak.load(lmp)
        lmp.file(str(deck))
    except Exception as err:  # current LAMMPS raises on ERROR; Debian's never returns
        info.update(status="failed", reason=f"{type(err).__name__}: {err}".strip(),
                    wall_time=time.time() - start)
        if rank == 0:
            _write_json(run_dir / layout.RUNNER, info)
        rc = 1
    else:
        # The deck's variables as LAMMPS holds them at the end (index, string and
        # equal formulas): "info variables" works on both builds, where
        # extract_variable() of Debian's 2021 module returns garbage for index ones.
        info_file = run_dir / layout.VARIABLES
        lmp.command(f"info variables out overwrite {info_file}")
        info.update(status="ok", wall_time=time.time() - start)
        rc = 0
    lmp.close()  # LAMMPS ends the deck's log ("Total wall time") before anyone reads it
    if rank == 0 and rc == 0:
        info["variables"] = read_info_variables(info_file)
        info_file.unlink(missing_ok=True)
        _write_json(run_dir / layout.RUNNER, info)
        if analyse:
            from .postprocess import finish_run
            rc = finish_run(run_dir, variables.get("outdir", run_dir / layout.OUT), info)
    if nranks > 1:
        _meet()
    return rc


def main(argv=None):
    """Command line of ``python -m ljbreak.runner``."""
    p = argparse.ArgumentParser(prog="python -m ljbreak.runner", description=__doc__.split("\n\n")[0])
    p.add_argument("--deck", required=True)
    p.add_argument("--run-dir")
    p.add_argument("--var", nargs=2, action="append", default=[], metavar=("NAME", "VALUE"))
    p.add_argument("--no-analyse", action="store_true")
    p.add_argument("--check", action="store_true",
                   help="only the deck's checks (give -var stage check): no log, no run folder")
    p.add_argument("--gpu", type=int, default=0, metavar="G",
                   help="run on G devices of the GPU package (-sf gpu -pk gpu G neigh no)")
    a = p.parse_args(argv)
    if a.check:
        return check(a.deck, dict(a.var))
    if a.run_dir is None:
        p.error("--run-dir is required (but with --check)")
    return run(a.deck, a.run_dir, dict(a.var), analyse=not a.no_analyse, gpus=a.gpu)


def deck_var_args(variables):
    """``-var NAME VALUE`` command-line words for a deck's parameters (values through ``str``)."""
    return [word for name, value in variables.items() for word in ("-var", str(name), str(value))]


if __name__ == "__main__":
    sys.exit(main())
