"""Shared fixtures: LAMMPS instances with lj/break loaded, and deck runs.

The suite runs once per LAMMPS build, inside ``scripts/with-lammps FLAVOR``,
which puts that build's ``lmp``, ``mpirun`` and Python module first.
"""

import os
import subprocess

import pytest

from ljbreak.deck import LOAD_LINE
from ljbreak.logio import parse_log
from ljbreak.mpirun import MPICH_YIELD, mpirun_prefix  # noqa: F401  (re-exported for the tests)
import ljbreak

FLAVOR = os.environ.get("LJBREAK_FLAVOR", "unknown")
QUIET = ["-log", "none", "-screen", "none", "-nocite"]


def pytest_configure(config):
    config.addinivalue_line("markers", "python_only: needs no LAMMPS; runs once, on the current "
                                       "build (skipped on the others)")


def pytest_collection_modifyitems(config, items):
    """Tests marked ``python_only`` test no LAMMPS build: run them once, not once per build."""
    if FLAVOR == "current":
        return
    skip = pytest.mark.skip(reason="pure Python, no LAMMPS: runs once, on the current build")
    for item in items:
        if item.get_closest_marker("python_only"):
            item.add_marker(skip)


def new_lammps(*cmdargs):
    """A LAMMPS instance of the running build with lj/break registered."""
    from lammps import lammps
    lmp = lammps(cmdargs=[*QUIET, *cmdargs])
    ljbreak.load(lmp)
    return lmp


@pytest.fixture
def make_lmp():
    """Factory of LAMMPS instances, closed at teardown."""
    made = []

    def factory(*cmdargs):
        lmp = new_lammps(*cmdargs)
        made.append(lmp)
        return lmp

    yield factory
    for lmp in made:
        lmp.close()


def child_env():
    """Environment for child processes: ``os.environ``, not the C environment.

    ``os.environ`` is the environment this process started with: an in-process
    LAMMPS (MPI singleton) adds OMPI_*/PMIX_* variables to the C environment,
    which would make a child ``mpirun`` believe it runs inside a job and fail.
    Adds :data:`ljbreak.mpirun.MPICH_YIELD` even where ranks do not outnumber
    cores: the suite runs several processes side by side on 2 cores.
    """
    return {**MPICH_YIELD, **os.environ}


class LammpsRun:
    """Result of one ``lmp`` process: return code, output and log."""

    def __init__(self, proc, log_path):
        self.returncode = proc.returncode
        self.output = proc.stdout + proc.stderr
        self.log = log_path.read_text() if log_path.exists() else ""

    def thermo(self):
        """Thermo rows of the log as a list of dicts (last run only)."""
        blocks = thermo_blocks(self.log)
        return blocks[-1] if blocks else []


def thermo_blocks(log):
    """Thermo rows of every run in a log text (:func:`ljbreak.logio.parse_log`), as a list
    (per run) of lists of dicts."""
    return [[dict(zip(b.columns, row)) for row in b.data.tolist()] for b in parse_log(log).blocks]


@pytest.fixture(scope="session")
def tiny_weak_run(tmp_path_factory):
    """One finished run folder of the tiny weak-preset problem, for the tests that only read it."""
    from ljbreak_sweeplib import tiny_run       # it imports this module
    return tiny_run(tmp_path_factory.mktemp("tiny") / "weak", preset="weak")


def run_deck(tmp_path, body, nprocs=1, name="in.test", variables=(), timeout=600):
    """Run ``body`` (with the load line prepended) as ``lmp -in`` in ``tmp_path``."""
    deck = tmp_path / name
    deck.write_text(LOAD_LINE + "\n" + body)
    log = tmp_path / (name + ".log")
    cmd = [*mpirun_prefix(nprocs), "lmp", "-in", deck.name, "-log", log.name, "-nocite"]
    for key, value in variables:
        cmd += ["-var", key, str(value)]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL, env=child_env())
    return LammpsRun(proc, log)
