"""Read LAMMPS text dumps: per-atom frames as MDAnalysis universes, any dump as frames.

The soil-layer deck writes its soil frames (``frames.lammpstrj``) with a
constant atom set and ``x y z``, the form MDAnalysis's ``LAMMPSDUMP`` reader
reads as it is (OVITO too)::

    MDAnalysis.Universe("frames.lammpstrj", format="LAMMPSDUMP",
                        additional_columns=["c_dmg[3]"])

:func:`open_dump` opens it that way and undoes two habits of that reader,
because the analyses need the deck's own coordinates and time:

* it moves every frame so that the box's lower corner is the origin; with a
  shrink-wrapped box that shift changes from frame to frame, which would
  read as motion. A transformation adds the corner back.
* its ``time`` is ``step * dt`` with ``dt`` 1 (and a warning, "set to 1.0 ps") unless told:
  a LAMMPS text dump carries the step, not the time (``dump_modify time yes`` adds an
  ``ITEM: TIME`` that this MDAnalysis reader cannot read). :func:`open_dump` passes the
  run's timestep, by default the stage-2 ``dt`` of the deck's parameter line in the
  ``log.lammps`` beside the dump (:func:`log_timestep`; stage 2's step 0 is t = 0), and the
  transformation adds ``time_offset``.

Units: ``ts.time`` (and every analysis's ``results.time``) is then the simulation time in
LJ units, t = 0 at step 0 (the start of stage 2 in the deck's dumps); ``ts.data["step"]``
is the step; ``u.trajectory.dt`` is the timestep (MDAnalysis's "dt" of this reader), not
the time between frames; ``u.trajectory.units["time"]`` is None: nothing is converted, and
no time is in ps. Lengths are in the bond length scale, as the deck writes them.

Extra columns (damage, ...) are in ``ts.data[name]``, by their header name.

:func:`frames` is the one reader of the dump format itself, for what
MDAnalysis does not cover: checking that a file is whole before it is
trusted (:func:`scan_dump`), ``dump local`` files such as the deck's bond
dump (:func:`read_bond_dump`), and dumps whose atom count changes. An empty
file, a truncated frame, a changing atom count or a missing column is an
:class:`~ljbreak.errors.LJBreakInputError` naming the file.
"""

import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import LJBreakInputError
from .potential import bond_energy

#: Names that ``compute lj/break/atom`` columns may carry in a dump header,
#: by meaning. ``c_ID[k]`` is the header LAMMPS writes for ``c_ID[k]``
#: (``dump_modify colname`` exists only from LAMMPS 2022 on).
COLUMN_PATTERNS = {
    "damage": [r"damage", r"c_\w*dmg\w*\[3\]", r"c_\w*dam\w*\[3\]", r"c_\w*\[3\]"],
    "intact": [r"intact", r"c_\w*dmg\w*\[1\]", r"c_\w*dam\w*\[1\]"],
    "broken": [r"broken", r"c_\w*dmg\w*\[2\]", r"c_\w*dam\w*\[2\]"],
}


def _bad(path, msg):
    return LJBreakInputError(f"{path}: {msg}")


@dataclass
class Frame:
    """One frame of a LAMMPS text dump.

    Attributes
    ----------
    step : int
    box : numpy.ndarray
        ``(3, 2)`` bounds (lo, hi).
    columns : list of str
        Names of the ``ITEM: ATOMS`` (or ``ITEM: ENTRIES``) line.
    offset : int
        Byte offset of its ``ITEM: TIMESTEP`` line.
    data : numpy.ndarray or None
        ``(n, n_columns)`` rows in file order, when read.
    """

    step: int
    box: np.ndarray
    columns: list
    offset: int
    n: int
    data: np.ndarray = field(default=None, repr=False)

    def __getitem__(self, name):
        return self.data[:, self.columns.index(name)]

    def by_id(self):
        """The rows sorted by the ``id`` column, as a dict of columns."""
        rows = self.data[np.argsort(self["id"], kind="stable")]
        return {name: rows[:, k] for k, name in enumerate(self.columns)}


def frames(path, read=True, item=None):
    """Every frame of a LAMMPS text dump (``dump custom`` or ``dump local``), checked whole.

    Parameters
    ----------
    path : str or os.PathLike
    read : bool
        Parse the rows into :attr:`Frame.data` (else only the headers).
    item : {"ATOMS", "ENTRIES"}, optional
        Require this kind of dump (per-atom or local).

    Yields
    ------
    Frame

    Raises
    ------
    LJBreakInputError
        Missing, empty or truncated file, changing columns, unreadable rows.
    """
    path = Path(path)
    if not path.is_file():
        raise _bad(path, "no such dump file")
    if path.stat().st_size == 0:
        raise _bad(path, "the dump file is empty (did the run stop before its first dump?)")
    columns = None
    count = 0
    with open(path, "rb") as f:
        while True:
            offset = f.tell()
            line = f.readline()
            if not line:
                break
            if not line.strip():
                continue
            step, n, box, cols = _frame_header(f, path, line, f"frame {count} (byte {offset})", item)
            if columns is None:
                columns = cols
            elif cols != columns:
                raise _bad(path, f"the columns change at step {step}")
            data = _frame_rows(f, path, step, n, len(cols), read)
            yield Frame(step, box, cols, offset, n, data)
            count += 1
    if not count:
        raise _bad(path, "the dump file holds no frame")


def _frame_header(f, path, line, where, item):
    """A frame's header, ``line`` its first: (step, atom or entry count, box, columns)."""
    if not line.startswith(b"ITEM: TIMESTEP"):
        raise _bad(path, f"{where}: expected 'ITEM: TIMESTEP', found {line[:40]!r}; "
                         f"not a LAMMPS text dump, or a damaged one")
    head = [f.readline() for _ in range(8)]
    kind = head[-1].split()[1:2]
    if not head[-1].startswith(b"ITEM:") or kind not in ([b"ATOMS"], [b"ENTRIES"]):
        raise _bad(path, f"{where}: truncated frame header")
    if item is not None and kind != [item.encode()]:
        raise _bad(path, f"not a {'per-atom' if item == 'ATOMS' else 'local'} dump "
                         f"(ITEM: {kind[0].decode()})")
    try:
        step, n = int(head[0]), int(head[2])
        box = np.array([[float(v) for v in head[4 + k].split()[:2]] for k in range(3)])
    except (ValueError, IndexError):
        raise _bad(path, f"{where}: unreadable frame header") from None
    return step, n, box, head[7].decode().split()[2:]


def _frame_rows(f, path, step, n, n_columns, read):
    """The ``n`` rows of a frame from ``f``, checked whole; parsed when ``read`` (else None)."""
    rows = [f.readline() for _ in range(n)]
    done = sum(1 for r in rows if r.endswith(b"\n"))
    if done < n - 1 or (n and not rows[-1]):
        raise _bad(path, f"truncated at step {step}: {done} of {n} line{'' if n == 1 else 's'}")
    if n and len(rows[-1].split()) != n_columns:
        raise _bad(path, f"truncated at step {step}: the last line is incomplete")
    if not read:
        return None
    try:
        return np.loadtxt(rows, ndmin=2, dtype=float) if n else np.zeros((0, n_columns))
    except ValueError as err:
        raise _bad(path, f"step {step}: unreadable line ({err})") from None


def read_frames(path, item=None):
    """:func:`frames` as a list, rows read."""
    return list(frames(path, read=True, item=item))


@dataclass
class DumpIndex:
    """What :func:`scan_dump` found in a per-atom dump.

    Attributes
    ----------
    path : pathlib.Path
    n_atoms : int
        Atoms of the first frame.
    columns : list of str
    steps : numpy.ndarray
    bounds : numpy.ndarray
        ``(n_frames, 3, 2)`` box bounds (lo, hi) of each frame.
    """

    path: Path
    n_atoms: int
    columns: list
    steps: np.ndarray
    bounds: np.ndarray

    @property
    def n_frames(self):
        return len(self.steps)

    def column(self, meaning, required=True):
        """Header name of the column that holds ``meaning`` (see :data:`COLUMN_PATTERNS`).

        Parameters
        ----------
        meaning : str
            ``"damage"``, ``"intact"``, ``"broken"``, or a literal column name.
        required : bool
            Raise when absent (else return None).

        Returns
        -------
        str or None
        """
        if meaning in self.columns:
            return meaning
        for pattern in COLUMN_PATTERNS.get(meaning, []):
            hits = [c for c in self.columns if re.fullmatch(pattern, c)]
            if len(hits) == 1:
                return hits[0]
        if required:
            raise LJBreakInputError(
                f"{self.path}: no '{meaning}' column; the dump has columns "
                f"{' '.join(self.columns)} (dump the per-atom output of "
                f"compute lj/break/atom, e.g. c_dmg[3] for damage)")
        return None


def scan_dump(path, required=("id", "x", "y"), constant_count=True):
    """Index a per-atom LAMMPS text dump and check that it is whole.

    Parameters
    ----------
    path : str or os.PathLike
        ``dump custom`` file (text, not gzipped).
    required : sequence of str
        Column names (or meanings known to :meth:`DumpIndex.column`) that
        must be present.
    constant_count : bool
        Require the same atom count in every frame (MDAnalysis needs it).

    Returns
    -------
    DumpIndex

    Raises
    ------
    LJBreakInputError
        See :func:`frames`; also a changing atom count, missing required columns.
    """
    path = Path(path)
    steps, bounds = [], []
    n_atoms = columns = None
    for fr in frames(path, read=False, item="ATOMS"):
        if n_atoms is None:
            n_atoms, columns = fr.n, fr.columns
        elif fr.n != n_atoms and constant_count:
            raise _bad(path, f"the atom count changes from {n_atoms} to {fr.n} at step "
                             f"{fr.step}; MDAnalysis needs a constant count (dump a group "
                             f"whose atoms are never deleted)")
        steps.append(fr.step)
        bounds.append(fr.box)
    index = DumpIndex(path, n_atoms, columns, np.array(steps), np.array(bounds))
    for name in required:
        index.column(name)
    return index


def log_timestep(dump_path):
    """The stage-2 timestep ``dt`` of the deck's run whose dump this is, from the
    parameter line of the ``log.lammps`` beside it (:func:`ljbreak.scenario.logged_parameters`,
    the one reader of that line), or None without one.

    Parameters
    ----------
    dump_path : str or os.PathLike

    Returns
    -------
    float or None
    """
    from .scenario import LOG, logged_parameters

    try:
        return float(logged_parameters(Path(dump_path).parent / LOG)["dt"])
    except (KeyError, ValueError):
        return None


class _DeckFrame:
    """MDAnalysis transformation: the deck's coordinates (box corner back) and time."""

    def __init__(self, index, time_offset):
        self.origin = index.bounds[:, :, 0].astype(np.float32)
        self.time_offset = time_offset

    def __call__(self, ts):
        ts.positions = ts.positions + self.origin[ts.frame]
        ts.data["time"] = ts.data["time"] + self.time_offset
        return ts


def open_dump(path, dt=None, time_offset=0.0, extra=("damage",), required=("id", "x", "y", "z"),
              mass=1.0):
    """Open a per-atom dump as an MDAnalysis universe in the deck's coordinates and time.

    Parameters
    ----------
    path : str or os.PathLike
        The dump file: ``id x y z`` and a constant atom set.
    dt : float, optional
        The deck's timestep: ``ts.time = step * dt + time_offset``, in LJ time units.
        Default: :func:`log_timestep` (the log beside the dump); without a log, an error.
    time_offset : float
        Time of step 0.
    extra : sequence of str
        Extra columns to read into ``ts.data``, by meaning (``"damage"``,
        ``"intact"``, ``"broken"``) or literal name; those that are absent are
        skipped, unless also in ``required``.
    required : sequence of str
        Columns that must be present.
    mass : float
        Particle mass (dumps carry none).

    Returns
    -------
    (MDAnalysis.Universe, dict)
        The universe, and the extra columns found: meaning to ``ts.data`` key.

    Raises
    ------
    LJBreakInputError
        See :func:`scan_dump`; or no ``dt`` and no log beside the dump to take it from.
    """
    import MDAnalysis as mda
    if dt is None:
        dt = log_timestep(path)
        if dt is None:
            raise _bad(path, "no timestep: the dump holds steps, not times, and there is no "
                             "log.lammps with the deck's parameter line beside it; pass dt= (the "
                             "run's timestep, ljbreak.runparams.RunParams.dt)")
    index = scan_dump(path, required=tuple(dict.fromkeys([*required, "id", "x", "y", "z"])))
    found = {}
    for meaning in extra:
        name = index.column(meaning, required=meaning in required)
        if name is not None:
            found[meaning] = name
    with warnings.catch_warnings():
        # "Guessed all Masses to 1.0" and friends: masses are set below.
        warnings.simplefilter("ignore")
        u = mda.Universe(str(index.path), format="LAMMPSDUMP", dt=dt,
                         lammps_coordinate_convention="unscaled",
                         additional_columns=list(found.values()))
    u.trajectory.units["time"] = None    # LJ time: nothing to convert (not ps)
    u.trajectory.add_transformations(_DeckFrame(index, float(time_offset)))
    if not hasattr(u.atoms, "masses"):
        u.add_TopologyAttr("masses")
    u.atoms.masses = mass
    return u, found


def read_bond_dump(path, D=1.0, a=1.0, shift=0.0):
    """Intact ``lj/break`` bonds per frame from a ``dump local`` of pair data.

    The soil-layer deck dumps, for every pair within ``b``, the atom IDs, the
    distance and the pair energy (``compute property/local patom1 patom2``,
    ``compute pair/local dist eng``). The energy tells the bond state
    exactly: an intact bond has ``Pi(r) - shift``, any other pair
    ``Pi(r) + D`` for ``r < a`` and 0 beyond; each pair is given the state
    whose energy is nearer.

    Parameters
    ----------
    path : str or os.PathLike
    D, a : float
        The run's ``pair_coeff`` (one pair type).
    shift : float
        ``Pi(b)`` with ``pair_modify shift yes``, else 0.

    Returns
    -------
    dict of int to numpy.ndarray
        Step to ``(n_bonds, 2)`` int array of atom ID pairs of intact bonds.

    Raises
    ------
    LJBreakInputError
        Empty, truncated or unrecognised file.
    """
    out = {}
    for fr in frames(path, item="ENTRIES"):
        if len(fr.columns) < 5:
            raise _bad(path, f"needs the columns index patom1 patom2 dist eng, has {fr.columns}")
        i, j, r, e = (fr.data[:, 1], fr.data[:, 2], fr.data[:, 3], fr.data[:, 4])
        pi = bond_energy(np.maximum(r, 1e-12), D, a)
        other = np.where(r < a, pi + D, 0.0)
        intact = np.abs(e - (pi - shift)) < np.abs(e - other)
        out[fr.step] = np.column_stack([i[intact], j[intact]]).astype(np.int64)
    return out
