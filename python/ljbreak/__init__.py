"""Python helpers for the ``lj/break`` LAMMPS pair style plugin.

The plugin library (``ljbreakplugin.so``) is built by ``scripts/setup.sh``
for two LAMMPS builds: Debian 12's LAMMPS (29 Sep 2021) and the PyPI
``lammps`` wheel (22 Jul 2025). :func:`load` registers it in a running
LAMMPS instance of either. Importing the package first loads MPICH for the
PyPI wheel (:func:`ljbreak.loader.preload_mpich`), so that ``lammps.lammps()``
starts in a venv without ``LD_LIBRARY_PATH`` set.
"""

from ._version import __version__
from .loader import load, plugin_path, preload_mpich

preload_mpich()

__all__ = ["load", "plugin_path", "__version__"]
