"""``python -m ljbreak`` and the ``ljbreak`` command: what it needs first, then :mod:`ljbreak.cli`.

A plain shell's ``python3`` finds the package (``PYTHONPATH=python`` in a checkout, or after
``cmake --install``, which puts it on Debian's ``sys.path``) but none of the command's
third-party modules (tqdm, MDAnalysis, ...): before :mod:`ljbreak.cli` imports them,
:func:`main` names the missing ones and the commands that give them, instead of a
``ModuleNotFoundError`` traceback. The commands that start LAMMPS (``sweep``, ``presets``)
also stop, with the command that fixes it, where the PyPI lammps wheel has no MPICH
(:func:`ljbreak.loader.mpi_problem`). Exit status 2 for both, as for bad input.
"""

import importlib.util
import shlex
import sys

from . import loader

#: The command's third-party modules: import name -> the requirement in pyproject.toml's
#: ``dependencies`` (tests/test_newcomer.py checks that the two lists agree).
REQUIRED = {"numpy": "numpy", "scipy": "scipy", "MDAnalysis": "MDAnalysis>=2.4",
            "matplotlib": "matplotlib>=3.5", "tqdm": "tqdm", "yaml": "PyYAML"}

#: The commands that start LAMMPS.
LAMMPS_COMMANDS = ("sweep", "presets")


def missing_modules():
    """The import names of :data:`REQUIRED` that this Python cannot import (not imported here)."""
    return [name for name in REQUIRED if importlib.util.find_spec(name) is None]


def modules_problem(missing=None):
    """None, or what this Python lacks for the command and how to get it, in words."""
    missing = missing_modules() if missing is None else missing
    if not missing:
        return None
    reqs = " ".join(shlex.quote(REQUIRED[m]) for m in missing)
    names = ", ".join(m if REQUIRED[m].startswith(m) else f"{m} ({REQUIRED[m]})" for m in missing)
    venv = (f"or a venv of your own: python3 -m venv --system-site-packages VENV && "
            f"VENV/bin/pip install {reqs}, then VENV/bin/python -m ljbreak ...")
    if loader.CHECKOUT is not None:
        how = (f"in this checkout, after bash scripts/setup.sh: "
               f"{shlex.quote(str(loader.CHECKOUT / 'scripts' / 'with-lammps'))} current ljbreak ... "
               f"(as root the setup also installs the command /usr/local/bin/ljbreak, which does "
               f"this), {venv}")
    else:
        how = venv
    return (f"this Python ({sys.executable}) lacks the ljbreak command's modules {names}; "
            f"run it {how} (README, \"The ljbreak command in any shell\")")


def main(argv=None):
    """Entry point of the ``ljbreak`` console script and of ``python -m ljbreak``."""
    args = sys.argv[1:] if argv is None else list(argv)
    problem = modules_problem()
    if problem is None and any(a in LAMMPS_COMMANDS for a in args[:1]):
        problem = loader.mpi_problem()
    if problem:
        print(f"ljbreak: error: {problem}", file=sys.stderr)
        return 2
    from .cli import main as cli_main
    return cli_main(args)


if __name__ == "__main__":
    sys.exit(main())
