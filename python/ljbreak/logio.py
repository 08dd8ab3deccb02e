"""Read a LAMMPS log: thermo data, timing breakdowns, the version and errors.

The one parser of the log format for the package, the tests and bench/: code that
reads a log as text goes through :func:`log_text`.
Both supported builds write the same layout: after ``Per MPI rank memory``
comes a header line of thermo column names, then one row per thermo step,
then ``Loop time of ...`` and the run's timing breakdown (sections, the
atom and neighbour histograms). Warnings may interleave with the rows; they
are skipped. A log whose last block has no ``Loop time`` line and whose run
did not print ``Total wall time`` is truncated: the run died or is still going.
"""

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import LJBreakInputError

_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^[-+]?(nan|inf)$", re.I)
_LOOP = re.compile(r"^Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", re.M)
_SECTION = re.compile(r"^(Pair|Bond|Kspace|Neigh|Comm|Output|Modify|Other)\s*\|(.*)$", re.M)
_HISTOGRAM = re.compile(r"^(Nlocal|Nghost|Neighs):\s+(\S+) ave\s+(\S+) max\s+(\S+) min\s*\n"
                        r"Histogram:([\d ]+)", re.M)
_MEMORY = re.compile(r"Per MPI rank memory allocation \(min/avg/max\) = (\S+) \| (\S+) \| (\S+) Mbytes")


@dataclass
class RunTiming:
    """The timing breakdown that LAMMPS prints after one ``run``.

    Attributes
    ----------
    loop : float
        Seconds (``Loop time``).
    procs, steps, atoms : int
    steps_per_s : float or None
        From the ``Performance:`` line.
    cpu : float or None
        ``% CPU use``.
    sections : dict
        ``Pair``, ``Neigh``, ... to ``dict(min, avg, max, pct)`` (seconds,
        percent of the loop; ``min``/``max`` None for ``Other``).
    histograms : dict
        ``Nlocal``, ``Nghost``, ``Neighs`` to ``dict(ave, max, min, hist)``.
    neighs : float or None
        ``Ave neighs/atom``.
    neigh_builds : int or None
    dangerous_builds : int or None
        ``Dangerous builds``: neighbor lists rebuilt too late (an atom moved more than half
        the skin between checks).
    memory_mb : float or None
        Largest per-rank memory of the run (the line before its thermo header).
    """

    loop: float
    procs: int
    steps: int
    atoms: int
    steps_per_s: float = None
    cpu: float = None
    sections: dict = field(default_factory=dict)
    histograms: dict = field(default_factory=dict)
    neighs: float = None
    neigh_builds: int = None
    dangerous_builds: int = None
    memory_mb: float = None


def _float_or_none(text):
    try:
        return float(text)
    except ValueError:
        return None


def timings(text):
    """Every run's :class:`RunTiming` in a log text, in order."""
    out = []
    matches = list(_LOOP.finditer(text))
    for k, m in enumerate(matches):
        seg = text[m.end():matches[k + 1].start() if k + 1 < len(matches) else len(text)]
        seg = seg[:seg.find("Per MPI rank memory")] if "Per MPI rank memory" in seg else seg
        t = RunTiming(float(m[1]), int(m[2]), int(m[3]), int(m[4]))
        mem = _MEMORY.findall(text[matches[k - 1].end() if k else 0:m.start()])
        t.memory_mb = float(mem[-1][2]) if mem else None
        c = re.search(r"Performance: .*?([0-9.]+) timesteps/s", seg)
        t.steps_per_s = float(c[1]) if c else None
        c = re.search(r"([0-9.]+)% CPU use", seg)
        t.cpu = float(c[1]) if c else None
        for c in _SECTION.finditer(seg):
            f = [_float_or_none(v.strip()) for v in c[2].split("|")]
            if len(f) == 5 and f[1] is not None:
                t.sections[c[1]] = dict(min=f[0], avg=f[1], max=f[2], pct=f[4])
        for c in _HISTOGRAM.finditer(seg):
            t.histograms[c[1]] = dict(ave=float(c[2]), max=float(c[3]), min=float(c[4]),
                                      hist=[int(x) for x in c[5].split()])
        c = re.search(r"Ave neighs/atom = (\S+)", seg)
        t.neighs = float(c[1]) if c else None
        c = re.search(r"Neighbor list builds = (\d+)", seg)
        t.neigh_builds = int(c[1]) if c else None
        c = re.search(r"Dangerous builds = (\d+)", seg)
        t.dangerous_builds = int(c[1]) if c else None
        out.append(t)
    return out


@dataclass
class ThermoBlock:
    """The thermo output of one ``run`` command.

    Attributes
    ----------
    columns : list of str
        Header names as LAMMPS prints them (``Step``, ``Time``, ``KinEng``,
        ``c_net[1]``, ``v_sag``, ...).
    data : numpy.ndarray
        ``(n_rows, n_columns)``.
    complete : bool
        The block ended with ``Loop time``.
    """

    columns: list
    data: np.ndarray
    complete: bool

    def __getitem__(self, name):
        return self.data[:, self.columns.index(name)]


@dataclass
class LogData:
    """What :func:`read_log` found.

    Attributes
    ----------
    path : pathlib.Path
    version : str or None
        E.g. ``"29 Sep 2021"`` or ``"22 Jul 2025 - Update 4"``.
    plugin_version : str or None
        What ``pair_style lj/break`` printed of itself, e.g. ``"0.1.0 (git afa70b3b42f4)"``.
    blocks : list of ThermoBlock
    errors : list of str
        ``ERROR`` lines, in order.
    warnings : list of str
    finished : bool
        LAMMPS printed ``Total wall time`` (it reached the end of the input).
    wall_time : float or None
        Seconds, from ``Total wall time``.
    timings : list of RunTiming
        One per ``Loop time`` line.
    """

    path: Path
    version: str = None
    plugin_version: str = None
    blocks: list = field(default_factory=list)
    errors: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    finished: bool = False
    wall_time: float = None
    timings: list = field(default_factory=list)

    @property
    def truncated(self):
        """The log ends inside a run, or before any run ended, without an error."""
        return not self.finished and (not self.blocks or not self.blocks[-1].complete)

    def thermo(self, blocks=None):
        """Thermo rows of several blocks joined, on the union of their columns.

        Parameters
        ----------
        blocks : sequence of int, optional
            Indices into :attr:`blocks` (default: all). A row repeated at
            the boundary of two runs (the last step of one is the first of
            the next) is kept once.

        Returns
        -------
        dict of str to numpy.ndarray
            Column name to values; NaN where a block lacks the column.
        """
        chosen = [self.blocks[i] for i in (range(len(self.blocks)) if blocks is None else blocks)]
        names = []
        for b in chosen:
            names += [c for c in b.columns if c not in names]
        out = {n: [] for n in names}
        last_step = None
        for b in chosen:
            rows = b.data
            if last_step is not None and "Step" in b.columns and len(rows):
                if rows[0, b.columns.index("Step")] == last_step:
                    rows = rows[1:]
            for n in names:
                out[n].append(rows[:, b.columns.index(n)] if n in b.columns
                              else np.full(len(rows), np.nan))
            if "Step" in b.columns and len(b.data):
                last_step = b.data[-1, b.columns.index("Step")]
        return {n: np.concatenate(v) if v else np.array([]) for n, v in out.items()}


def read_log(path, require_thermo=True, allow_truncated=False):
    """Parse a LAMMPS log file.

    Parameters
    ----------
    path : str or os.PathLike
    require_thermo : bool
        Raise if the log holds no thermo row.
    allow_truncated : bool
        Return a truncated log instead of raising (to report on a failed run).

    Returns
    -------
    LogData

    Raises
    ------
    LJBreakInputError
        Missing or empty file; no thermo output; truncated log (unless
        ``allow_truncated``).
    """
    path = Path(path)
    if not path.is_file():
        raise LJBreakInputError(f"{path}: no such log file")
    text = path.read_text(errors="replace")
    if not text.strip():
        raise LJBreakInputError(f"{path}: the log file is empty")
    log = parse_log(text, path)
    if require_thermo and not any(len(b.data) for b in log.blocks):
        why = f" (last error: {log.errors[-1]})" if log.errors else ""
        raise LJBreakInputError(f"{path}: the log holds no thermo output{why}")
    if log.truncated and not allow_truncated and not log.errors:
        raise LJBreakInputError(
            f"{path}: the log is truncated: its last run has no 'Loop time' line and "
            f"LAMMPS never printed 'Total wall time' (the run was killed or is still going)")
    return log


def parse_log(text, path=None):
    """A log's text as :class:`LogData`, as far as it goes (no check that it is whole).

    For a log held as text (a test's or a benchmark's); :func:`read_log`
    reads a file and checks it.
    """
    log = LogData(Path(path) if path is not None else None)
    lines = text.splitlines() or [""]
    m = re.match(r"LAMMPS \((.+)\)", lines[0].strip())
    if m:
        log.version = m.group(1)
    else:  # a log opened by the deck's "log" command: the deck prints the version itself
        m = re.search(r"^\w+: LAMMPS (\d{8})\b", text, re.M)
        log.version = m.group(1) if m else None
    m = re.search(r"^lj/break v(\S+ \(git \S+\)), built for LAMMPS", text, re.M)
    log.plugin_version = m.group(1) if m else None
    header = rows = None

    def close(complete):
        if header is not None:
            data = np.array(rows, dtype=float).reshape(len(rows), len(header))
            log.blocks.append(ThermoBlock(header, data, complete))

    expect_header = False
    for line in lines:
        s = line.strip()
        if s.startswith("ERROR"):
            log.errors.append(s)
        elif s.startswith("WARNING"):
            log.warnings.append(s)
        if s.startswith("Per MPI rank memory"):
            close(False)
            header, rows, expect_header = None, [], True
            continue
        if expect_header:
            if s:
                header, expect_header = s.split(), False
            continue
        if header is not None:
            if s.startswith("Loop time"):
                close(True)
                header = None
                continue
            words = s.split()
            if len(words) == len(header) and all(_NUMBER.match(w) for w in words):
                rows.append([float(w) for w in words])
        m = re.match(r"Total wall time:\s*(\d+):(\d+):(\d+)", s)
        if m:
            h, mi, se = map(int, m.groups())
            log.wall_time = 3600.0 * h + 60.0 * mi + se
            log.finished = True
    close(False)
    log.timings = timings(text)
    return log


def log_text(path):
    """The text of log file ``path``, "" without one: for a log read with
    :func:`parse_log`, :func:`timings` or :func:`error_lines` (the one place a log is
    read as text)."""
    try:
        return Path(path).read_text(errors="replace")
    except OSError:
        return ""


def error_lines(text):
    """The ``ERROR`` lines of a log's (or a screen's) text, stripped, in order."""
    return [s.strip() for s in text.splitlines() if s.strip().startswith("ERROR")]


def last_error(path):
    """The last ``ERROR`` line of a log, or None (no log, or no error)."""
    errors = error_lines(log_text(path))
    return errors[-1] if errors else None
