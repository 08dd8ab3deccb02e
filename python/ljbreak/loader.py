"""Register the ``lj/break`` styles in a running LAMMPS instance."""

import ctypes
import os
from pathlib import Path

PLUGIN_NAME = "ljbreakplugin.so"

# The only LAMMPS without the PLUGIN package that we build for: Debian 12's.
DEBIAN_VERSION = 20210929

# python/ljbreak/loader.py -> the repository root, where build/<flavor>/ lives.
REPO = Path(__file__).resolve().parents[2]


def plugin_path(version):
    """Locate the plugin library built for a LAMMPS version.

    The environment variable ``LJBREAK_PLUGIN`` wins. Otherwise the build of
    this repository for that version is used: ``build/debian`` for LAMMPS
    29 Sep 2021 and ``build/current`` for any newer one. When that file does
    not exist (or the version is older), the directories in
    ``LAMMPS_PLUGIN_PATH`` are searched.

    Parameters
    ----------
    version : int
        LAMMPS version as ``lammps.version()`` returns it, e.g. ``20210929``.

    Returns
    -------
    pathlib.Path
        Path of an existing ``ljbreakplugin.so``.

    Raises
    ------
    FileNotFoundError
        If no plugin library is found.
    """
    override = os.environ.get("LJBREAK_PLUGIN")
    if override:
        path = Path(override)
        if not path.is_file():
            raise FileNotFoundError(f"LJBREAK_PLUGIN={override} does not exist")
        return path

    tried = []
    version = int(version)
    if version >= DEBIAN_VERSION:
        flavor = "debian" if version == DEBIAN_VERSION else "current"
        tried.append(REPO / "build" / flavor / PLUGIN_NAME)
    tried += [Path(d) / PLUGIN_NAME
              for d in os.environ.get("LAMMPS_PLUGIN_PATH", "").split(os.pathsep) if d]
    tried = list(dict.fromkeys(tried))
    for path in tried:
        if path.is_file():
            return path
    where = ", ".join(map(str, tried)) or "nothing (LAMMPS_PLUGIN_PATH is empty)"
    raise FileNotFoundError(
        f"no {PLUGIN_NAME} for LAMMPS {version}; looked at {where}. "
        f"Run scripts/setup.sh to build it, or set LJBREAK_PLUGIN.")


def _as_lammps(lmp):
    """Return a ``lammps.lammps`` object for ``lmp``.

    LAMMPS's ``python ... input 1 SELF format p`` passes its instance as a
    PyCapsule, which the ``lammps`` module wraps without creating a new one.
    """
    if type(lmp).__name__ == "PyCapsule":
        from lammps import lammps
        return lammps(ptr=lmp)
    return lmp


def load(lmp, plugin=None):
    """Register the ``lj/break`` pair style and its companion styles.

    Works with LAMMPS builds that have the PLUGIN package (``plugin load``)
    and with Debian's 29 Sep 2021 build, which lacks it: there the library's
    ``ljbreak_register`` function inserts the styles into LAMMPS directly.
    Does nothing if ``lj/break`` is already known, e.g. because LAMMPS
    loaded the plugin from ``LAMMPS_PLUGIN_PATH`` at start-up.

    Parameters
    ----------
    lmp : lammps.lammps or PyCapsule
        The LAMMPS instance, or the capsule that an input script's
        ``python`` command passes for ``SELF``.
    plugin : str or os.PathLike, optional
        Plugin library to load; default: :func:`plugin_path` for the
        version of ``lmp``.

    Returns
    -------
    lammps.lammps
        The instance (useful when ``lmp`` was a capsule).

    Raises
    ------
    FileNotFoundError
        If the plugin library does not exist.
    RuntimeError
        If loading it did not make ``lj/break`` available.
    """
    lmp = _as_lammps(lmp)
    if lmp.has_style("pair", "lj/break"):
        return lmp

    version = lmp.version()
    path = Path(plugin) if plugin is not None else plugin_path(version)
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} does not exist; run scripts/setup.sh to build the plugin")
    path = path.resolve()

    if lmp.has_style("command", "plugin"):
        lmp.command(f"plugin load {path}")
    else:
        # Opened as LAMMPS's own "plugin load" does (RTLD_GLOBAL), so that
        # C++ type information is shared with the running liblammps.
        try:
            register = ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL).ljbreak_register
        except (OSError, AttributeError) as err:
            raise RuntimeError(
                f"cannot register {path} in LAMMPS {version}, which has no "
                f"PLUGIN package: {err}") from err
        register.argtypes = [ctypes.c_void_p]
        register.restype = ctypes.c_int
        handle = lmp.lmp.value if isinstance(lmp.lmp, ctypes.c_void_p) else lmp.lmp
        status = register(ctypes.c_void_p(handle))
        if status != 0:
            raise RuntimeError(
                f"ljbreak_register() in {path} returned {status} "
                f"(LAMMPS {version})")

    if not lmp.has_style("pair", "lj/break"):
        raise RuntimeError(
            f"loaded {path}, but LAMMPS {version} still has no pair style "
            f"lj/break; was the plugin built for this LAMMPS?")
    return lmp
