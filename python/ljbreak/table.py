"""The results table of a sweep (``results.csv``): its columns, written and read here.

:data:`GLOSSARY` says what every column holds (the report prints it under its table,
docs/python.md lists it). The parameter columns hold the ``-var`` values as the user gave
them (``W``, ``H``, ``t_end`` among them); what the deck derived from them has columns of its
own: ``box_width`` (the periodic window), ``layer_thickness`` (whole rows), ``t_last`` (the
last thermo time).

Older tables (the committed docs/data/regime_*.csv among them) named ``any_bond_broken``
``outcome`` (intact / cracked / broke-through, "cracked" as soon as one bond broke), and wrote
the derived values over the ``W``, ``H`` and ``t_end`` columns; :func:`upgrade_row` reads them
with today's names (:data:`RENAMED`, :data:`DERIVED_RENAMED`), so every reader of a run table
(``read_table``, ``read_rows``, the studies) takes both.
"""

import csv
import io
from pathlib import Path

from .errors import LJBreakInputError
from .fileio import write_atomic
from .units import SI_COLUMNS, SI_COLUMNS_3D, run_dimension, run_units, si_columns

#: Columns of results.csv after the parameters.
METRICS = ("final_sag", "peak_sag", "broken_fraction", "broken_bonds", "fragments",
           "first_break_time", "crack_outcome", "any_bond_broken", "broken_soil",
           "broken_support", "cracks", "longest_crack", "longest_crack_formed", "born_near_b",
           "first_crack_time", "work_gravity", "elastic_change", "kinetic_end", "kinetic_peak",
           "released_after_removal", "fracture_work", "a", "m", "box_width", "layer_thickness",
           "N", "g", "dt_stack", "t_last", "ended_by",
           "wall_time", "lammps_version", "plugin_version")
#: Columns after them in the rows of 3D runs (``-var dimension 3``, :mod:`ljbreak.sinkhole`);
#: a 2D row has none, so a 2D table keeps its columns.
METRICS_3D = ("dimension", "bowl_depth", "bowl_width", "crater_diameter", "crater_aspect")

#: What each column of results.csv holds (LJ units: lengths in the bond length scale, energies
#: in D, time dimensionless with t = 0 at the start of stage 2). The parameter columns between
#: ``status`` and the metrics are the run's ``-var`` values as given; those of W, H and t_end
#: are here because a reader of an older table met them as derived values.
GLOSSARY = {
    "run_id": "the run's folder under runs/",
    "name": "the run's label (name= of --run, else its variables)",
    "status": "ok, failed, or pending (not finished yet)",
    "final_sag": "drop of the midspan at t_last (length, positive down)",
    "peak_sag": "largest drop of the midspan after the removal",
    "broken_fraction": "broken bonds / bonds formed at t = 0",
    "broken_bonds": "bonds broken by t_last (the plugin's exact count)",
    "fragments": "clusters of at least 3 soil particles joined by intact bonds, at t_last",
    "first_break_time": "time of the first broken bond (empty: none broke)",
    "crack_outcome": "THE outcome: broke-through (several fragments and a final sag larger "
                     "than layer_thickness), cracked (a crack of broken soil-soil bonds at "
                     "least layer_thickness/4 long), "
                     "else intact; empty without the bonds dump (dump_bonds no) unless it "
                     "broke through",
    "any_bond_broken": "yes if at least one bond broke (a bond born near b breaks under any "
                       "load, so yes is not a crack; see crack_outcome), else no",
    "broken_soil": "broken soil-soil bonds at t_last",
    "broken_support": "broken soil-obstacle bonds at t_last (the layer peeling off its supports)",
    "cracks": "cracks (connected sets of broken soil-soil bonds) at t_last",
    "longest_crack": "length of the longest crack at t_last (length; one broken bond is a)",
    "longest_crack_formed": "longest_crack without the bonds born longer than 0.98 b",
    "born_near_b": "soil-soil bonds born longer than 0.98 b (left out of longest_crack_formed)",
    "first_crack_time": "time a crack first reached layer_thickness/4 (empty: never)",
    "work_gravity": "work of gravity on the soil from t_remove to t_last (D)",
    "elastic_change": "change of the pair (elastic) energy from t_remove to t_last (D)",
    "kinetic_end": "kinetic energy at t_last (D)",
    "kinetic_peak": "largest kinetic energy after the removal (D)",
    "released_after_removal": "energy released by the bonds broken after the removal (D)",
    "fracture_work": "bonds broken after the removal times the work to break one from rest (D)",
    "a": "equilibrium distance (bond length)", "m": "particle mass",
    "box_width": "width of the periodic window (W rounded to whole particles)",
    "layer_thickness": "thickness of the layer (H rounded to whole rows)",
    "N": "soil particles", "g": "gravity of stage 2", "dt_stack": "stage-1 time step",
    "t_last": "time of the last thermo row (t_end, unless the run stopped early; with "
              "t_end auto, when it ended)",
    "ended_by": "why stage 2 ended: rest (settled: no new broken bond and little kinetic "
                "energy over the settle window) or fallen (the midspan past the floor) with "
                "t_end auto, t_max (auto's cap), t_end (a number t_end); empty: a run made "
                "before the deck recorded it",
    "t_max": "with t_end auto, the latest end of stage 2 (-var t_max)",
    "W": "width of the periodic window asked for (-var W; the box's is box_width)",
    "H": "thickness of the layer asked for (-var H; the whole rows' is layer_thickness)",
    "t_end": "end time of stage 2 asked for (-var t_end, or auto; the last thermo row's is "
             "t_last)",
    "wall_time": "seconds the run took (both stages)",
    "lammps_version": "LAMMPS version of the run", "plugin_version": "lj/break plugin version",
    "reason": "why a run failed (empty when ok)",
    "dimension": "3: a 3D run (a W x W layer over a disc of diameter gap); 2D rows have no "
                 "3D columns",
    "bowl_depth": "3D: the largest surface settlement at t_last (length, down), the "
                  "subsidence bowl's depth",
    "bowl_width": "3D: the bowl's diameter at half its depth (length)",
    "crater_diameter": "3D: the bowl's diameter at a tenth of its depth, its rim (length)",
    "crater_aspect": "3D: bowl_depth / crater_diameter",
}

# a calibrated sweep's SI columns (ljbreak.units): the LJ column's value in m, s, J/m (3D: J)
GLOSSARY.update({column: f"{name} in SI ({unit}), from the run's calibration (ljbreak calibrate)"
                 for column, (name, unit) in {**SI_COLUMNS, **SI_COLUMNS_3D}.items()})

#: Old column name -> (today's name, the old value -> today's).
RENAMED = {"outcome": ("any_bond_broken", lambda v: "" if v == "" else
                       ("no" if v == "intact" else "yes"))}

#: Columns of an older run table (keys of an older summary.json) that held derived values
#: under the ``-var`` names -> today's names. Such a table is a run table (a ``status``
#: column) without ``layer_thickness``: today's always have it, and their ``W``, ``H`` and
#: ``t_end`` (where the sweep set them) are the values given. Other tables (packings.csv's
#: ``H``) are no run tables and keep their columns.
DERIVED_RENAMED = {"W": "box_width", "H": "layer_thickness", "t_end": "t_last"}
_DERIVED_OLD_NAME = {new: old for old, new in DERIVED_RENAMED.items()}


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
    old = "status" in row and "layer_thickness" not in row
    out = {}
    for key, value in row.items():
        new, convert = RENAMED.get(key, (key, None))
        if old and key in DERIVED_RENAMED:
            out[DERIVED_RENAMED[key]] = value
        elif convert is None:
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
    si = any(run_units(r.vars) for r in runs)   # the SI columns, when a run carries units
    return [row(r.run_id, r.name, {k: r.vars.get(k, "") for k in params}, s, si and run_dimension(r.vars))
            for r, s in zip(runs, summaries)]


def row(run_id, name, params, summary, si=False):
    """One row of the table: the run, its parameter columns, its metrics.

    Parameters
    ----------
    run_id, name : str
    params : dict of str to str
        The parameter columns, in their order.
    summary : dict or None
        The run's summary (None: not finished).
    si : int
        The run's dimension, to add its SI columns (:func:`ljbreak.units.si_columns`, empty
        where the summary has no ``si``); 0 (or False): none.
    """
    summary = summary or {"status": "pending"}
    out = {"run_id": run_id, "name": name, "status": summary.get("status"), **params}
    out.update({k: _cell(summary_value(summary, k)) for k in METRICS})
    if summary.get("dimension") == 3:
        out.update({k: _cell(summary.get(k)) for k in METRICS_3D})
    if si:
        out.update({k: _cell((summary.get("si") or {}).get(k)) for k in si_columns(si)})
    out["reason"] = summary.get("reason", "") if summary.get("status") != "ok" else ""
    return out


def summary_value(summary, key):
    """``summary[key]``, also from a summary.json written before its key was renamed
    (:data:`DERIVED_RENAMED`: there ``W``, ``H`` and ``t_end`` held the derived values); None
    if it has neither."""
    if key in summary or "layer_thickness" in summary:
        return summary.get(key)
    return summary.get(_DERIVED_OLD_NAME.get(key))


def write_table(path, table):
    """Write the rows atomically to ``path``; return it."""
    buf = io.StringIO()
    # every row's columns, in their order (a 3D row has columns a 2D one lacks)
    names = list(dict.fromkeys(k for r in table for k in r))
    w = csv.DictWriter(buf, fieldnames=names, restval="", lineterminator="\n")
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
