"""The results table of a sweep (``results.csv``): its columns, written and read here.

:data:`GLOSSARY` says what every column holds (the report prints it under its table,
docs/python.md lists it). Older tables (the committed docs/data/regime_*.csv among them)
named ``any_bond_broken`` ``outcome`` (intact / cracked / broke-through, "cracked" as soon as
one bond broke);
:func:`upgrade_row` reads them with today's names (:data:`RENAMED`), so every reader of a
run table (``read_table``, ``read_rows``, bench/ensemble.py, bench/regime.py) takes both.
"""

import csv
import io
from pathlib import Path

from .errors import LJBreakInputError
from .fileio import write_atomic

#: Columns of results.csv after the parameters.
METRICS = ("final_sag", "peak_sag", "broken_fraction", "broken_bonds", "fragments",
           "first_break_time", "crack_outcome", "any_bond_broken", "broken_soil",
           "broken_support", "cracks", "longest_crack", "longest_crack_formed", "born_near_b",
           "first_crack_time", "work_gravity", "elastic_change", "kinetic_end", "kinetic_peak",
           "released_after_removal", "fracture_work", "a", "m", "W", "H", "N", "g", "dt_stack",
           "t_end",
           "wall_time", "lammps_version", "plugin_version")

#: What each column of results.csv holds (LJ units: lengths in the bond length scale, energies
#: in D, time dimensionless with t = 0 at the start of stage 2). The parameter columns between
#: ``status`` and the metrics are the run's ``-var`` values.
GLOSSARY = {
    "run_id": "the run's folder under runs/",
    "name": "the run's label (name= of --run, else its variables)",
    "status": "ok, failed, or pending (not finished yet)",
    "final_sag": "drop of the midspan at t_end (length, positive down)",
    "peak_sag": "largest drop of the midspan after the removal",
    "broken_fraction": "broken bonds / bonds formed at t = 0",
    "broken_bonds": "bonds broken by t_end (the plugin's exact count)",
    "fragments": "clusters of at least 3 soil particles joined by intact bonds, at t_end",
    "first_break_time": "time of the first broken bond (empty: none broke)",
    "crack_outcome": "THE outcome: broke-through (several fragments and a final sag larger "
                     "than H), cracked (a crack of broken soil-soil bonds at least H/4 long), "
                     "else intact; empty without the bonds dump (dump_bonds no) unless it "
                     "broke through",
    "any_bond_broken": "yes if at least one bond broke (a bond born near b breaks under any "
                       "load, so yes is not a crack; see crack_outcome), else no",
    "broken_soil": "broken soil-soil bonds at t_end",
    "broken_support": "broken soil-obstacle bonds at t_end (the layer peeling off its supports)",
    "cracks": "cracks (connected sets of broken soil-soil bonds) at t_end",
    "longest_crack": "length of the longest crack at t_end (length; one broken bond is a)",
    "longest_crack_formed": "longest_crack without the bonds born longer than 0.98 b",
    "born_near_b": "soil-soil bonds born longer than 0.98 b (left out of longest_crack_formed)",
    "first_crack_time": "time a crack first reached H/4 (empty: never)",
    "work_gravity": "work of gravity on the soil from t_remove to t_end (D)",
    "elastic_change": "change of the pair (elastic) energy from t_remove to t_end (D)",
    "kinetic_end": "kinetic energy at t_end (D)",
    "kinetic_peak": "largest kinetic energy after the removal (D)",
    "released_after_removal": "energy released by the bonds broken after the removal (D)",
    "fracture_work": "bonds broken after the removal times the work to break one from rest (D)",
    "a": "equilibrium distance (bond length)", "m": "particle mass",
    "W": "width of the periodic window", "H": "thickness of the layer (whole rows)",
    "N": "soil particles", "g": "gravity of stage 2", "dt_stack": "stage-1 time step",
    "t_end": "end time of stage 2",
    "wall_time": "seconds the run took (both stages)",
    "lammps_version": "LAMMPS version of the run", "plugin_version": "lj/break plugin version",
    "reason": "why a run failed (empty when ok)",
}

#: Old column name -> (today's name, the old value -> today's).
RENAMED = {"outcome": ("any_bond_broken", lambda v: "" if v == "" else
                       ("no" if v == "intact" else "yes"))}


def upgrade_row(row):
    """A row of a run table with today's column names (:data:`RENAMED`); a new dict.

    Parameters
    ----------
    row : dict of str to str
        As ``csv.DictReader`` gives it, from a table of any age.

    Returns
    -------
    dict of str to str
        The old columns renamed and their values converted; a row that has today's
        column already keeps it.
    """
    out = {}
    for key, value in row.items():
        new, convert = RENAMED.get(key, (key, None))
        if convert is None:
            out[key] = value
        elif new not in row:
            out[new] = convert(value)
    return out


def read_rows(path):
    """Every row of a run table (results.csv, docs/data/regime_*.csv), :func:`upgrade_row`-ed."""
    with open(path, newline="") as f:
        return [upgrade_row(r) for r in csv.DictReader(f)]


def read_typed_rows(path, upgrade=True):
    """Every row of a table with its numbers as numbers: a cell that reads as an integer is
    an int, as a decimal number a float, an empty one None, any other text stays text.

    Parameters
    ----------
    path : str or os.PathLike
    upgrade : bool
        A run table: its rows :func:`upgrade_row`-ed (:func:`read_rows`). False for any
        other table (docs/data/packings.csv), read as it is.
    """
    def typed(text):
        if text in ("", None):
            return None
        for kind in (int, float):
            try:
                return kind(text)
            except ValueError:
                pass
        return text

    if upgrade:
        table = read_rows(path)
    else:
        with open(path, newline="") as f:
            table = list(csv.DictReader(f))
    return [{k: typed(v) for k, v in r.items()} for r in table]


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
    return [row(r.run_id, r.name, {k: r.vars.get(k, "") for k in params}, s)
            for r, s in zip(runs, summaries)]


def row(run_id, name, params, summary):
    """One row of the table: the run, its parameter columns, its metrics.

    Parameters
    ----------
    run_id, name : str
    params : dict of str to str
        The parameter columns, in their order.
    summary : dict or None
        The run's summary (None: not finished).
    """
    summary = summary or {"status": "pending"}
    out = {"run_id": run_id, "name": name, "status": summary.get("status"), **params}
    out.update({k: _cell(summary.get(k)) for k in METRICS})
    out["reason"] = summary.get("reason", "") if summary.get("status") != "ok" else ""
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
        rows = read_rows(path)
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise LJBreakInputError(f"{path}: unreadable results table ({err}); rerun the sweep's "
                                f"command, which rewrites it") from None
    if rows and not {"run_id", "status"} <= set(rows[0]):
        raise LJBreakInputError(f"{path}: not a results table of a sweep (no run_id and "
                                f"status columns)")
    return rows
