"""Read the soil-layer decks' dump files as MDAnalysis universes.

The decks write ``dump custom`` text files with at least ``id``, ``x`` and
``y``, usually ``type``, ``vx``, ``vy`` and per-atom columns of
``compute lj/break/atom`` (damage, intact and broken bond counts).

MDAnalysis's ``LAMMPSDUMP`` reader is used whenever it can read the file
(it needs ``x y z``). Two of its habits are undone here, because the
analyses need the deck's own coordinates:

* it moves every frame so that the box's lower corner is the origin; with a
  shrink-wrapped box that shift changes from frame to frame, which would
  read as motion. A transformation adds the corner back.
* its ``time`` is ``step * dt`` with ``dt = 1``; the transformation sets
  ``ts.time`` to ``step * dt + time_offset`` with the deck's ``dt``.

Extra columns (damage, ...) go to ``ts.data[name]``: through the reader's
``additional_columns`` argument where the installed MDAnalysis has it
(2.4 and later), through the same transformation otherwise. A 2D deck that
dumps no ``z`` cannot be read by ``LAMMPSDUMP``; such a file is parsed here
and served through MDAnalysis's ``MemoryReader`` with ``z = 0``.

Every file is scanned first (:func:`scan_dump`): an empty file, a
truncated last frame, a changing atom count or a missing column is
reported as :class:`~ljbreak.errors.LJBreakInputError` naming the file.
"""

import inspect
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


@dataclass
class DumpIndex:
    """What :func:`scan_dump` found in a dump file.

    Attributes
    ----------
    path : pathlib.Path
    n_atoms : int
    columns : list of str
        Per-atom column names of the ``ITEM: ATOMS`` line.
    steps : numpy.ndarray
        Timestep of each frame.
    bounds : numpy.ndarray
        ``(n_frames, 3, 2)`` box bounds (lo, hi) of each frame.
    offsets : list of int
        Byte offset of each frame's ``ITEM: TIMESTEP`` line.
    counts : numpy.ndarray
        Number of atoms of each frame.
    """

    path: Path
    n_atoms: int
    columns: list
    steps: np.ndarray
    bounds: np.ndarray
    offsets: list = field(repr=False)
    counts: np.ndarray = field(repr=False)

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


def _bad(path, msg):
    return LJBreakInputError(f"{path}: {msg}")


def scan_dump(path, required=("id", "x", "y"), constant_count=True):
    """Index a LAMMPS text dump and check that it is whole.

    Parameters
    ----------
    path : str or os.PathLike
        ``dump custom`` file (text, not gzipped).
    required : sequence of str
        Column names (or meanings known to :meth:`DumpIndex.column`) that
        must be present.
    constant_count : bool
        Require the same atom count in every frame (MDAnalysis's own reader
        needs it). With False, ``DumpIndex.n_atoms`` is that of the first
        frame and :func:`read_frames` checks the selected atoms instead.

    Returns
    -------
    DumpIndex

    Raises
    ------
    LJBreakInputError
        Missing, empty or truncated file, changing atom count or columns,
        missing required columns.
    """
    path = Path(path)
    if not path.is_file():
        raise _bad(path, "no such dump file")
    if path.stat().st_size == 0:
        raise _bad(path, "the dump file is empty (did the run stop before its first dump?)")
    steps, bounds, offsets, counts = [], [], [], []
    n_atoms = columns = None
    with open(path, "rb") as f:
        while True:
            offset = f.tell()
            line = f.readline()
            if not line:
                break
            if not line.strip():
                continue
            frame = len(steps)
            where = f"frame {frame} (byte {offset})"
            if not line.startswith(b"ITEM: TIMESTEP"):
                raise _bad(path, f"{where}: expected 'ITEM: TIMESTEP', found {line[:40]!r}; "
                                 f"not a LAMMPS text dump, or a damaged one")
            head = [f.readline() for _ in range(8)]
            if not head[-1].startswith(b"ITEM: ATOMS"):
                raise _bad(path, f"{where}: truncated frame header")
            try:
                step = int(head[0])
                n = int(head[2])
                box = np.array([[float(v) for v in head[4 + k].split()[:2]] for k in range(3)])
            except (ValueError, IndexError):
                raise _bad(path, f"{where}: unreadable frame header") from None
            cols = head[7].decode().split()[2:]
            counts.append(n)
            if n_atoms is None:
                n_atoms, columns = n, cols
            elif n != n_atoms and constant_count:
                raise _bad(path, f"the atom count changes from {n_atoms} to {n} at step {step}; "
                                 f"MDAnalysis needs a constant count (dump a group whose "
                                 f"atoms are never deleted)")
            elif cols != columns:
                raise _bad(path, f"the columns change at step {step}")
            last = b""
            for i in range(n):
                last = f.readline()
                if not last.endswith(b"\n") and i < n - 1 or not last:
                    raise _bad(path, f"truncated at step {step}: {i} of {n} atom lines")
            if n and len(last.split()) != len(cols):
                raise _bad(path, f"truncated at step {step}: the last atom line is incomplete")
            steps.append(step)
            bounds.append(box)
            offsets.append(offset)
    if not steps:
        raise _bad(path, "the dump file holds no frame")
    index = DumpIndex(path, n_atoms, columns, np.array(steps), np.array(bounds), offsets,
                      np.array(counts))
    for name in required:
        index.column(name)
    return index


def read_block(f, index, k):
    """The atom lines of frame ``k`` as a float array, one row per atom, in file order.

    Parameters
    ----------
    f : binary file
        ``index.path``, open for reading.
    index : DumpIndex
    k : int

    Raises
    ------
    LJBreakInputError
        If an atom line cannot be read as numbers.
    """
    f.seek(index.offsets[k])
    for _ in range(9):
        f.readline()
    try:
        return np.loadtxt(f, max_rows=int(index.counts[k]), ndmin=2, dtype=float)
    except ValueError as err:
        raise _bad(index.path, f"step {index.steps[k]}: unreadable atom line ({err})") from None


def read_frames(index, names, types=None):
    """Read whole columns of every frame with numpy, sorted by atom id.

    Parameters
    ----------
    index : DumpIndex
    names : sequence of str
        Column names.
    types : sequence of int, optional
        Keep only atoms of these types (needs a ``type`` column). The kept
        atoms must be the same in every frame.

    Returns
    -------
    dict of str to numpy.ndarray
        ``(n_frames, n_kept)`` float arrays, plus ``"id"`` (int, first frame).

    Raises
    ------
    LJBreakInputError
        If the kept atoms differ between frames (e.g. lost atoms).
    """
    want = [index.columns.index(n) for n in names]
    id_col = index.columns.index("id")
    if types is not None:
        if "type" not in index.columns:
            raise _bad(index.path, "selecting atom types needs a 'type' column")
        type_col = index.columns.index("type")
        types = np.asarray([float(t) for t in types])
    out = {n: [] for n in names}
    ids = None
    with open(index.path, "rb") as f:
        for k in range(index.n_frames):
            block = read_block(f, index, k)
            if types is not None:
                block = block[np.isin(block[:, type_col], types)]
            block = block[np.argsort(block[:, id_col], kind="stable")]
            these = block[:, id_col].astype(int)
            if ids is None:
                ids = these
            elif len(these) != len(ids) or np.any(these != ids):
                raise _bad(index.path, f"step {index.steps[k]}: the selected atoms change "
                                       f"({len(ids)} before, {len(these)} now; lost atoms?)")
            for n, c in zip(names, want):
                out[n].append(block[:, c])
    result = {n: np.array(v) for n, v in out.items()}
    result["id"] = ids
    return result


def _has_additional_columns():
    from MDAnalysis.coordinates.LAMMPS import DumpReader
    return "additional_columns" in inspect.signature(DumpReader.__init__).parameters


class _DeckFrame:
    """MDAnalysis transformation: deck coordinates, deck time, extra columns."""

    def __init__(self, index, dt, time_offset, origin_shift, extras):
        self.origin = index.bounds[:, :, 0].copy()
        self.steps = index.steps
        self.dt = dt
        self.time_offset = time_offset
        self.origin_shift = origin_shift
        self.extras = extras

    def __call__(self, ts):
        k = ts.frame
        if self.origin_shift:
            ts.positions = ts.positions + self.origin[k].astype(np.float32)
        ts.data["step"] = int(self.steps[k])
        ts.data["time"] = float(self.steps[k]) * self.dt + self.time_offset
        for name, values in self.extras.items():
            ts.data[name] = values[k]
        return ts


def _memory_reader_class():
    """A ``MemoryReader`` that sets the deck's time and extra columns per frame.

    ``MemoryReader.add_transformations`` applies transformations once to the
    stored coordinates and keeps no ``ts.data``, so time and damage are set
    here on every frame read instead.
    """
    from MDAnalysis.coordinates.memory import MemoryReader

    class DeckMemoryReader(MemoryReader):
        format = "LJBREAK_MEMORY"  # own name: do not replace MEMORY in the registry
        deck_frame = None

        def _read_next_timestep(self, ts=None):
            ts = super()._read_next_timestep(ts)
            return self.deck_frame(ts) if self.deck_frame is not None else ts

    return DeckMemoryReader


_MEMORY_READER = None


def open_dump(path, dt=1.0, time_offset=0.0, extra=("damage",), required=("id", "x", "y"),
              mass=1.0, types=None):
    """Open a deck dump as an MDAnalysis universe in the deck's coordinates and time.

    Parameters
    ----------
    path : str or os.PathLike
        The dump file.
    dt : float
        The deck's timestep: ``ts.time = step * dt + time_offset``.
    time_offset : float
        Time of step 0.
    extra : sequence of str
        Extra columns to expose in ``ts.data``, by meaning (``"damage"``,
        ``"intact"``, ``"broken"``) or literal name; those that are absent are
        skipped, unless also in ``required``.
    required : sequence of str
        Columns that must be present.
    mass : float
        Particle mass (dumps carry none).
    types : sequence of int, optional
        Keep only atoms of these types, e.g. the soil of a deck that also
        dumps a fixed obstacle and deletes part of it: the kept atoms must
        stay the same, the others may come and go.

    Returns
    -------
    MDAnalysis.Universe
        With ``u.ljb_index`` (the :class:`DumpIndex`) and ``u.ljb_columns``
        (meaning to ``ts.data`` key for the extras found).

    Raises
    ------
    LJBreakInputError
        See :func:`scan_dump`.
    """
    import MDAnalysis as mda
    index = scan_dump(path, required=required, constant_count=types is None)
    found = {}
    for meaning in extra:
        name = index.column(meaning, required=meaning in required)
        if name is not None:
            found[meaning] = name
    names = list(found.values())
    with warnings.catch_warnings():
        # "Guessed all Masses to 1.0" and friends: masses are set below.
        warnings.simplefilter("ignore")
        if "z" in index.columns and types is None:
            kwargs = {"format": "LAMMPSDUMP", "lammps_coordinate_convention": "unscaled"}
            if _has_additional_columns():
                kwargs["additional_columns"] = names
                extras = {}
            else:
                extras = read_frames(index, names)
                extras.pop("id")
            u = mda.Universe(str(index.path), dt=dt, **kwargs)
            u.trajectory.add_transformations(
                _DeckFrame(index, dt, time_offset, True, extras))
        else:
            cols = ["x", "y"] + [c for c in ("vx", "vy") if c in index.columns] + names
            if "type" in index.columns:
                cols.append("type")
            data = read_frames(index, cols, types=types)
            n_atoms = len(data["id"])
            pos = np.zeros((index.n_frames, n_atoms, 3), dtype=np.float32)
            pos[:, :, 0], pos[:, :, 1] = data["x"], data["y"]
            vel = None
            if "vx" in data and "vy" in data:
                vel = np.zeros_like(pos)
                vel[:, :, 0], vel[:, :, 1] = data["vx"], data["vy"]
            lengths = index.bounds[:, :, 1] - index.bounds[:, :, 0]
            dims = np.hstack([lengths, np.full((index.n_frames, 3), 90.0)])
            u = mda.Universe.empty(n_atoms, trajectory=False)
            u.add_TopologyAttr("ids", data["id"])
            if "type" in data:
                u.add_TopologyAttr("types", data["type"][0].astype(int).astype(str))
            global _MEMORY_READER
            _MEMORY_READER = _MEMORY_READER or _memory_reader_class()
            u.load_new(pos, format=_MEMORY_READER, velocities=vel, dimensions=dims, dt=dt)
            u.trajectory.deck_frame = _DeckFrame(
                index, dt, time_offset, False, {n: data[n] for n in names})
            u.trajectory.rewind()
    if not hasattr(u.atoms, "masses"):
        u.add_TopologyAttr("masses")
    u.atoms.masses = mass
    u.ljb_index = index
    u.ljb_times = index.steps * float(dt) + float(time_offset)
    u.ljb_columns = found
    return u


def write_dump(path, steps, positions, bounds, columns=None, ids=None, types=None,
               velocities=None, with_z=True):
    """Write a LAMMPS ``dump custom`` text file (for tests and converted data).

    Parameters
    ----------
    path : str or os.PathLike
    steps : sequence of int
    positions : array_like
        ``(n_frames, n_atoms, 2 or 3)``.
    bounds : array_like
        ``(3, 2)`` box bounds used for every frame, or ``(n_frames, 3, 2)``.
    columns : dict of str to array_like, optional
        Extra per-atom columns, ``(n_frames, n_atoms)`` each, by header name.
    ids, types : array_like, optional
        Default ``1..n`` and all 1.
    velocities : array_like, optional
        Same shape as ``positions``.
    with_z : bool
        Write ``z`` (and ``vz``) columns, as 3D dumps do.
    """
    positions = np.asarray(positions, dtype=float)
    n_frames, n_atoms = positions.shape[:2]
    bounds = np.broadcast_to(np.asarray(bounds, dtype=float), (n_frames, 3, 2))
    ids = np.arange(1, n_atoms + 1) if ids is None else np.asarray(ids)
    types = np.ones(n_atoms, dtype=int) if types is None else np.asarray(types)
    columns = columns or {}
    names = ["id", "type", "x", "y"] + (["z"] if with_z else [])
    if velocities is not None:
        names += ["vx", "vy"] + (["vz"] if with_z else [])
    names += list(columns)
    with open(path, "w") as f:
        for k in range(n_frames):
            f.write(f"ITEM: TIMESTEP\n{int(steps[k])}\nITEM: NUMBER OF ATOMS\n{n_atoms}\n")
            f.write("ITEM: BOX BOUNDS pp ff pp\n")
            for lo, hi in bounds[k]:
                f.write(f"{lo:.16g} {hi:.16g}\n")
            f.write("ITEM: ATOMS " + " ".join(names) + "\n")
            table = [ids, types, positions[k, :, 0], positions[k, :, 1]]
            if with_z:
                table.append(positions[k, :, 2] if positions.shape[2] > 2 else np.zeros(n_atoms))
            if velocities is not None:
                v = np.asarray(velocities, dtype=float)[k]
                table += [v[:, 0], v[:, 1]]
                if with_z:
                    table.append(v[:, 2] if v.shape[1] > 2 else np.zeros(n_atoms))
            table += [np.asarray(c, dtype=float)[k] for c in columns.values()]
            for row in zip(*table):
                f.write(" ".join(f"{int(v)}" if j < 2 else f"{v:.10g}"
                                 for j, v in enumerate(row)) + "\n")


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
    path = Path(path)
    if not path.is_file() or path.stat().st_size == 0:
        raise _bad(path, "no bond dump, or an empty one")
    out = {}
    with open(path, "rb") as f:
        while True:
            line = f.readline()
            if not line:
                break
            if not line.strip():
                continue
            if not line.startswith(b"ITEM: TIMESTEP"):
                raise _bad(path, f"expected 'ITEM: TIMESTEP', found {line[:40]!r}")
            head = [f.readline() for _ in range(8)]
            if not head[-1].startswith(b"ITEM: ENTRIES"):
                raise _bad(path, "truncated frame header, or not a dump local file")
            step, n = int(head[0]), int(head[2])
            cols = head[7].decode().split()[2:]
            if len(cols) < 5:
                raise _bad(path, f"needs the columns index patom1 patom2 dist eng, has {cols}")
            rows = [f.readline() for _ in range(n)]
            if n and (not rows[-1].endswith(b"\n") or len(rows[-1].split()) != len(cols)):
                raise _bad(path, f"truncated at step {step}")
            table = np.loadtxt(rows, ndmin=2, dtype=float) if n else np.zeros((0, len(cols)))
            i, j, r, e = (table[:, 1], table[:, 2], table[:, 3], table[:, 4])
            pi = bond_energy(np.maximum(r, 1e-12), D, a)
            other = np.where(r < a, pi + D, 0.0)
            intact = np.abs(e - (pi - shift)) < np.abs(e - other)
            out[step] = np.column_stack([i[intact], j[intact]]).astype(np.int64)
    if not out:
        raise _bad(path, "the bond dump holds no frame")
    return out
