"""The results table of a sweep (``results.csv``): its columns, written and read here."""

import csv
import io
from pathlib import Path

from .errors import LJBreakInputError
from .fileio import write_atomic

#: Columns of results.csv after the parameters.
METRICS = ("final_sag", "peak_sag", "broken_fraction", "broken_bonds", "fragments",
           "first_break_time", "outcome", "crack_outcome", "broken_soil", "broken_support",
           "cracks", "longest_crack", "longest_crack_formed", "born_near_b", "first_crack_time",
           "work_gravity", "elastic_change", "kinetic_end", "kinetic_peak",
           "released_after_removal", "fracture_work", "a", "m", "W", "H", "N", "g", "dt_stack",
           "t_end",
           "wall_time", "lammps_version", "plugin_version")


def rows(runs, summaries):
    """Rows of the table (dicts), one per run in sweep order.

    Parameters
    ----------
    runs : list of ljbreak.plan.Run
    summaries : list of dict or None
        Each run's summary (None: not finished).
    """
    params = []
    for r in runs:
        params += [k for k in r.vars if k not in params]
    out = []
    for r, s in zip(runs, summaries):
        s = s or {"status": "pending"}
        row = {"run_id": r.run_id, "name": r.name, "status": s.get("status")}
        row.update({k: r.vars.get(k, "") for k in params})
        row.update({k: _cell(s.get(k)) for k in METRICS})
        row["reason"] = s.get("reason", "") if s.get("status") != "ok" else ""
        out.append(row)
    return out


def write_table(path, table):
    """Write the rows atomically to ``path``; return it."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(table[0]), lineterminator="\n")
    w.writeheader()
    w.writerows(table)
    write_atomic(path, buf.getvalue())
    return Path(path)


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return v


def read_table(path):
    """``results.csv`` as a list of dicts.

    Raises
    ------
    LJBreakInputError
        No such file, or one that cannot be read as the table.
    """
    path = Path(path)
    if not path.is_file():
        raise LJBreakInputError(f"{path}: no results table (has the sweep run?)")
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise LJBreakInputError(f"{path}: unreadable results table ({err}); rerun the sweep's "
                                f"command, which rewrites it") from None
    if rows and not {"run_id", "status"} <= set(rows[0]):
        raise LJBreakInputError(f"{path}: not a results table of a sweep (no run_id and "
                                f"status columns)")
    return rows
