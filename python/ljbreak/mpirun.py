"""``mpirun -np N`` that works on both MPIs, whatever N is against the cores.

``python -m ljbreak.mpirun -np N CMD ...`` (and ``scripts/bin/mpirun``, which
``scripts/with-lammps`` puts first on ``PATH``) finds the real ``mpirun``
behind it and adds what that MPI needs:

* Open MPI (Debian's LAMMPS) refuses more ranks than cores without
  ``--oversubscribe``, and refuses root without ``OMPI_ALLOW_RUN_AS_ROOT``;
* MPICH (the PyPI wheel) has no ``--oversubscribe`` (it is dropped) and
  busy-polls while it waits: with more ranks than cores a small run is
  ~100x slower. Then, and only then, it is told to yield
  (:data:`MPICH_YIELD`): with a core per rank yielding slows it 5-10x
  (docs/scaling.md).

``LJBREAK_MPIRUN`` (e.g. ``"srun"`` or ``"mpirun -hostfile h"``) replaces the
launcher in :func:`mpirun_prefix`, unchanged.
"""

import os
import shutil
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

#: Make MPICH yield instead of busy-polling while it waits.
MPICH_YIELD = {
    "MPIR_CVAR_POLLS_BEFORE_YIELD": "1",
    "MPIR_CVAR_CH4_PROGRESS_THROTTLE": "true",
    "MPIR_CVAR_CH4_PROGRESS_THROTTLE_NO_PROGRESS_COUNT": "1",
    "MPIR_CVAR_ENABLE_HEAVY_YIELD": "1",
}

_ROOT_OK = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}
_NP_FLAGS = ("-np", "-n", "--np", "-c")


def cores():
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def real_mpirun(path=None):
    """The first ``mpirun`` on ``PATH`` that is not this wrapper's shim.

    Raises
    ------
    FileNotFoundError
    """
    shim_dir = Path(__file__).resolve().parents[2] / "scripts" / "bin"
    for d in (path if path is not None else os.environ.get("PATH", "")).split(os.pathsep):
        if d and Path(d).resolve() != shim_dir.resolve():
            found = shutil.which("mpirun", path=d)
            if found:
                return found
    raise FileNotFoundError("no mpirun on PATH (install Open MPI or MPICH, or run inside "
                            "scripts/with-lammps)")


@lru_cache(maxsize=None)
def flavor_of(mpirun):
    """``"openmpi"``, ``"mpich"`` or ``"unknown"``, from ``mpirun --version``."""
    try:
        text = subprocess.run([mpirun, "--version"], capture_output=True, text=True,
                              timeout=30, stdin=subprocess.DEVNULL).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    if "Open MPI" in text or "OpenRTE" in text:
        return "openmpi"
    if "HYDRA" in text or "MPICH" in text:
        return "mpich"
    return "unknown"


def ranks(args):
    """The rank count of an ``mpirun`` argument list (1 when not given)."""
    for k, word in enumerate(args):
        if word in _NP_FLAGS and k + 1 < len(args) and args[k + 1].isdigit():
            return int(args[k + 1])
        for flag in _NP_FLAGS:
            if word.startswith(flag + "=") and word[len(flag) + 1:].isdigit():
                return int(word[len(flag) + 1:])
    return 1


def launch_plan(args, mpirun, env=None, ncores=None):
    """The command and environment that run ``mpirun ARGS`` correctly here.

    Parameters
    ----------
    args : list of str
        The arguments after ``mpirun``.
    mpirun : str
        The real launcher.
    env : dict, optional
        The environment (default ``os.environ``); a user's own settings win.
    ncores : int, optional
        Cores available (default :func:`cores`).

    Returns
    -------
    (list of str, dict)
    """
    env = dict(os.environ if env is None else env)
    n, ncores = ranks(args), ncores or cores()
    flavor = flavor_of(mpirun)
    args = list(args)
    if flavor == "openmpi":
        if os.geteuid() == 0:
            env = {**_ROOT_OK, **env}
        if n > ncores and "--oversubscribe" not in args:
            args.insert(0, "--oversubscribe")
    elif flavor == "mpich":
        args = [a for a in args if a != "--oversubscribe"]
        if n > ncores:
            env = {**MPICH_YIELD, **env}
    return [mpirun, *args], env


def mpirun_prefix(nprocs):
    """Launcher words for ``nprocs`` ranks (none for 1): this module, or ``LJBREAK_MPIRUN``."""
    if nprocs <= 1:
        return []
    launcher = os.environ.get("LJBREAK_MPIRUN")
    if launcher:
        return [*launcher.split(), "-np", str(nprocs)]
    return [sys.executable, "-m", "ljbreak.mpirun", "-np", str(nprocs)]


def main(argv=None):
    """``python -m ljbreak.mpirun ARGS``: exec the real mpirun with what it needs."""
    args = sys.argv[1:] if argv is None else argv
    try:
        mpirun = real_mpirun()
    except FileNotFoundError as err:
        print(f"ljbreak.mpirun: error: {err}", file=sys.stderr)
        return 127
    cmd, env = launch_plan(args, mpirun)
    os.execve(cmd[0], cmd, env)


if __name__ == "__main__":
    sys.exit(main())
