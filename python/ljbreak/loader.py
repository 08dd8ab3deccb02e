"""Register the ``lj/break`` styles in a running LAMMPS instance."""

import ctypes
import importlib.util
import mmap
import os
import warnings
from pathlib import Path

PLUGIN_NAME = "ljbreakplugin.so"

# The only LAMMPS without the PLUGIN package that we build for: Debian 12's.
DEBIAN_VERSION = 20210929

#: An installed package (pip install ., cmake --install) holds its plugin here.
INSTALLED_PLUGIN_DIR = Path(__file__).resolve().parent / "plugin"

#: The source checkout this package sits in (python/ljbreak/), where build/<flavor>/
#: lives; None for an installed package.
CHECKOUT = Path(__file__).resolve().parents[2]
if not (CHECKOUT / "CMakeLists.txt").is_file() or not (CHECKOUT / "plugin").is_dir():
    CHECKOUT = None

#: What fixes a missing plugin, for an installed package and for a checkout.
FIX = ("pip install <path to the ljbreak source> (PyPI LAMMPS: docs/install.md, \"Installing "
       "with pip\"), or cmake --install <build folder> (Debian's LAMMPS, docs/install.md)")
FIX_CHECKOUT = "bash scripts/setup.sh"

#: The MPI of the PyPI lammps wheel, as pyproject.toml's dependencies pin it (the wheel
#: itself does not depend on it; tests/test_newcomer.py checks the two agree).
MPICH_REQUIREMENT = "mpich==5.0.2"
MPI_LIBRARY = "libmpi.so.12"

_preloaded = None


def preload_mpich():
    """Load the PyPI ``mpich`` package's ``libmpi.so.12``, as the wheel's ``lmp`` finds it.

    The wheel's ``liblammps.so`` needs MPICH's ``libmpi.so.12``, which pip puts in the
    venv's ``lib/``; the wheel's ``lmp`` launcher adds that folder to ``LD_LIBRARY_PATH``
    before it starts LAMMPS, but a Python process started without it cannot (the loader
    reads ``LD_LIBRARY_PATH`` once, at start). Loading the library first (``RTLD_GLOBAL``)
    satisfies ``liblammps.so``'s dependency by its name, and the folder goes on
    ``LD_LIBRARY_PATH`` for child processes, as the launcher does. Without the ``mpich``
    package (Debian's LAMMPS, Open MPI, a LAMMPS built from source) nothing happens, unless
    the wheel is there without MPICH: then a warning names the missing library and the
    command that installs it (:func:`mpi_problem`).

    Returns
    -------
    pathlib.Path or None
        The library loaded.
    """
    path = _preload_mpich()
    if path is None:
        warn_mpi_problem()
    return path


def _preload_mpich():
    from importlib import metadata
    try:
        files = metadata.files("mpich") or []
    except metadata.PackageNotFoundError:
        return None
    found = [f for f in files if f.name == "libmpi.so.12"]  # (libmpi.so: a linker script)
    if not found:
        return None
    path = Path(found[0].locate()).resolve()
    ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
    paths = [p for p in os.environ.get("LD_LIBRARY_PATH", "").split(":") if p]
    if str(path.parent) not in paths:
        os.environ["LD_LIBRARY_PATH"] = ":".join([*paths, str(path.parent)])
    global _preloaded
    _preloaded = path
    return path


def _wheel_liblammps():
    """The PyPI wheel's ``liblammps.so`` (inside its ``lammps`` package), or None.

    Found without importing ``lammps``. Debian's module and a LAMMPS built from source keep
    their library elsewhere, with their own MPI: None.
    """
    try:
        spec = importlib.util.find_spec("lammps")
    except (ImportError, ValueError):
        return None
    for folder in (spec.submodule_search_locations or []) if spec else []:
        lib = Path(folder) / "liblammps.so"
        if lib.is_file():
            return lib
    return None


def mpi_problem():
    """None, or why the PyPI lammps wheel cannot start here, with the command that fixes it.

    The wheel's ``liblammps.so`` needs MPICH's ``libmpi.so.12``, which only the PyPI ``mpich``
    package brings (``pip install lammps`` alone does not: ``lammps.lammps()`` then stops
    with ``OSError: libmpi.so.12: cannot open shared object file``). Asked after
    :func:`preload_mpich`; the library looked for as the loader would
    (``LD_LIBRARY_PATH``, the system's).
    """
    if _preloaded is not None:
        return None
    lib = _wheel_liblammps()
    if lib is None:
        return None
    try:
        ctypes.CDLL(MPI_LIBRARY)
        return None
    except OSError:
        pass
    try:
        with open(lib, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
            if m.find(MPI_LIBRARY.encode() + b"\0") < 0:
                return None             # a wheel built with another MPI
    except (OSError, ValueError):
        return None
    return (f"the PyPI lammps wheel ({lib}) needs MPICH's {MPI_LIBRARY}, which this "
            f"environment lacks (the mpich package). Fix: pip install {MPICH_REQUIREMENT} "
            f"(pip install <path to the ljbreak source> installs it with the wheel; "
            f"docs/install.md, \"Installing with pip\")")


def warn_mpi_problem():
    """At ``import ljbreak``: warn (once) when :func:`mpi_problem` finds one.

    A warning, not an error: the package's commands that need no LAMMPS still work, and the
    ``ljbreak`` command's LAMMPS commands stop with the same words (``ljbreak.__main__``).
    Returns the problem (or None).
    """
    problem = mpi_problem()
    if problem:
        warnings.warn(f"lj/break: {problem}", RuntimeWarning, stacklevel=3)
    return problem


def installed_plugin_dir():
    """The ``lammps.plugins`` entry point: the folder of the installed plugin.

    The PyPI wheel's ``lmp`` puts what its entry points return on
    ``LAMMPS_PLUGIN_PATH``, so it auto-loads ``lj/break`` with nothing set by hand.
    """
    return str(INSTALLED_PLUGIN_DIR)


def _installed_for(version):
    """The installed plugin, if it was built for LAMMPS ``version``."""
    try:
        from . import _build_info
    except ImportError:
        return None
    path = INSTALLED_PLUGIN_DIR / PLUGIN_NAME
    return path if path.is_file() and int(_build_info.LAMMPS_VERSION) == int(version) else None


def plugin_path(version):
    """Locate the plugin library built for a LAMMPS version.

    The environment variable ``LJBREAK_PLUGIN`` wins. Then the plugin that
    was installed with this package, if it was built for that version. In a
    source checkout, its build for that version: ``build/debian`` for LAMMPS
    29 Sep 2021 and ``build/current`` for any newer one. Last, the
    directories in ``LAMMPS_PLUGIN_PATH``.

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

    version = int(version)
    installed = _installed_for(version)
    if installed:
        return installed
    tried = [INSTALLED_PLUGIN_DIR / PLUGIN_NAME]
    if CHECKOUT is not None and version >= DEBIAN_VERSION:
        flavor = "debian" if version == DEBIAN_VERSION else "current"
        tried.append(CHECKOUT / "build" / flavor / PLUGIN_NAME)
    tried += [Path(d) / PLUGIN_NAME
              for d in os.environ.get("LAMMPS_PLUGIN_PATH", "").split(os.pathsep) if d]
    tried = list(dict.fromkeys(tried))
    for path in tried[1:]:
        if path.is_file():
            return path
    raise FileNotFoundError(
        f"lj/break: no {PLUGIN_NAME} built for LAMMPS {version} (looked at "
        f"{', '.join(map(str, tried))}; an installed plugin must match the LAMMPS version). "
        f"Fix: {FIX_CHECKOUT if CHECKOUT is not None else FIX}")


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
    from_deck = type(lmp).__name__ == "PyCapsule"
    lmp = _as_lammps(lmp)
    if lmp.has_style("pair", "lj/break"):
        return lmp

    version = lmp.version()
    try:
        path = Path(plugin) if plugin is not None else plugin_path(version)
    except FileNotFoundError as err:
        if not from_deck:
            raise
        # an input deck's load line: LAMMPS's own error line, not a Python traceback
        message = str(err).replace('"', "'")
        lmp.command(f'print "ERROR: {message}"')
        lmp.command("quit 1")
        raise
    if not path.is_file():
        raise FileNotFoundError(f"lj/break: {path} does not exist. Fix: "
                                f"{FIX_CHECKOUT if CHECKOUT is not None else FIX}")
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
