"""A run's calibration: its LJ units in SI, carried as deck variables, and its results in SI.

``ljbreak calibrate`` (:mod:`ljbreak.calibrate`) writes a sweep file whose ``[set]`` holds
the deck's values and five variables of its own, :data:`UNIT_VARS`, declared to the deck
through ``extra_vars`` (the deck lets them pass and never reads them). A sweep copies every
``-var`` into the run's ``params.json``, so each run folder carries its calibration:
:func:`run_units` reads it from there, ``postprocess.summarize_run`` adds ``summary["si"]``
(:func:`si_values`), and ``results.csv`` and the report show those values beside the LJ
ones (columns :data:`SI_COLUMNS`). A run without them has no SI values, and nothing changes.

2D: the model is a slab of unit depth, so masses and energies are per metre of depth (kg/m,
J/m) and a stress, energy per area, is N/m² = Pa.
"""

import math

from .errors import LJBreakInputError

#: The deck variables of a calibration: one LJ unit, in SI.
UNIT_VARS = {"unit_length": "m", "unit_time": "s", "unit_mass": "kg/m", "unit_energy": "J/m",
             "unit_stress": "Pa"}
#: The value of the deck's ``extra_vars`` that lets them pass.
EXTRA_VARS = " ".join(UNIT_VARS)

#: Results (summary.json keys, results.csv columns) by dimension, LJ -> SI.
DIMENSIONS = {
    "length": ("final_sag", "peak_sag", "longest_crack", "longest_crack_formed", "box_width",
               "layer_thickness"),
    "time": ("first_break_time", "first_crack_time", "t_last"),
    "energy": ("work_gravity", "elastic_change", "kinetic_end", "kinetic_peak",
               "released_after_removal", "fracture_work"),
}
_SUFFIX = {"length": ("m", "m"), "time": ("s", "s"), "energy": ("J_per_m", "J per metre of depth")}
#: The SI columns, ``NAME_m``, ``NAME_s``, ``NAME_J_per_m`` -> (the LJ column, its SI unit).
SI_COLUMNS = {f"{name}_{_SUFFIX[dim][0]}": (name, _SUFFIX[dim][1])
              for dim, names in DIMENSIONS.items() for name in names}


def run_units(variables):
    """The calibration a run's ``-var`` values carry: {dimension: SI value of one LJ unit}.

    Parameters
    ----------
    variables : dict of str to str
        The run's ``-var`` values (``params.json``'s ``vars``, a row of results.csv).

    Returns
    -------
    dict or None
        Keys ``length``, ``time``, ``mass``, ``energy``, ``stress``; None if the run carries
        none of :data:`UNIT_VARS`.

    Raises
    ------
    LJBreakInputError
        Some of them but not all, or one that is not a number > 0.
    """
    present = [k for k in UNIT_VARS if variables.get(k) not in (None, "")]
    if not present:
        return None
    missing = [k for k in UNIT_VARS if k not in present]
    if missing:
        raise LJBreakInputError(f"the run's calibration is incomplete: it has {', '.join(present)} "
                                f"but not {', '.join(missing)} (ljbreak calibrate writes all five)")
    units = {}
    for key in UNIT_VARS:
        try:
            value = float(variables[key])
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            raise LJBreakInputError(f"{key} = {variables[key]!r}: a unit of the run's calibration "
                                    f"must be a number > 0 ({UNIT_VARS[key]})")
        units[key.removeprefix("unit_")] = value
    return units


def si_values(values, units):
    """The SI value of each result of :data:`DIMENSIONS` in ``values`` (None stays None).

    Parameters
    ----------
    values : dict
        LJ results by name (a summary).
    units : dict
        :func:`run_units`.

    Returns
    -------
    dict
        Column of :data:`SI_COLUMNS` -> value (None where the LJ value is missing).
    """
    dimension = {name: dim for dim, names in DIMENSIONS.items() for name in names}
    return {column: None if values.get(name) in (None, "") else float(values[name]) * units[dimension[name]]
            for column, (name, _) in SI_COLUMNS.items()}


def describe(units):
    """One line: what one LJ unit of the calibration is in SI."""
    return ", ".join(f"{dim} {units[dim]:.4g} {UNIT_VARS['unit_' + dim]}" for dim in
                     ("length", "time", "mass", "energy", "stress"))
