"""A run's calibration: its LJ units in SI, carried as deck variables, and its results in SI.

``ljbreak calibrate`` (:mod:`ljbreak.calibrate`) writes a sweep file whose ``[set]`` holds
the deck's values and five variables of its own, :data:`UNIT_VARS`, declared to the deck
through ``extra_vars`` (the deck lets them pass and never reads them). A sweep copies every
``-var`` into the run's ``params.json``, so each run folder carries its calibration:
:func:`run_units` reads it from there, ``postprocess.summarize_run`` adds ``summary["si"]``
(:func:`si_values`), and ``results.csv`` and the report show those values beside the LJ
ones (columns :data:`SI_COLUMNS`). A run without them has no SI values, and nothing changes.

2D: the model is a slab of unit depth, so masses and energies are per metre of depth (kg/m,
J/m) and a stress, energy per area, is N/m² = Pa. 3D (a run with ``dimension`` 3): kg, J and
Pa, and the subsidence bowl's lengths in m too (:data:`SI_COLUMNS_3D`).
"""

import math

from .errors import LJBreakInputError

#: One LJ unit's SI unit, by the run's dimension (2D: per metre of depth).
UNIT_LABELS = {2: {"length": "m", "time": "s", "mass": "kg/m", "energy": "J/m", "stress": "Pa"},
               3: {"length": "m", "time": "s", "mass": "kg", "energy": "J", "stress": "Pa"}}
#: The deck variables of a calibration: one LJ unit, in SI (the 2D units; 3D: UNIT_LABELS).
UNIT_VARS = {f"unit_{k}": v for k, v in UNIT_LABELS[2].items()}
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
#: The 3D results beyond them: the subsidence bowl (ljbreak.sinkhole), lengths.
DIMENSIONS_3D = dict(DIMENSIONS, length=DIMENSIONS["length"] + ("bowl_depth", "bowl_width", "crater_diameter"))
_SUFFIX = {2: {"length": ("m", "m"), "time": ("s", "s"), "energy": ("J_per_m", "J per metre of depth")},
           3: {"length": ("m", "m"), "time": ("s", "s"), "energy": ("J", "J")}}


_BY_DIMENSION = {2: DIMENSIONS, 3: DIMENSIONS_3D}


def _si_columns(dimension):
    return {f"{name}_{_SUFFIX[dimension][dim][0]}": (name, _SUFFIX[dimension][dim][1])
            for dim, of in _BY_DIMENSION[dimension].items() for name in of}


#: The SI columns of a 2D run, ``NAME_m``, ``NAME_s``, ``NAME_J_per_m`` -> (the LJ column, its
#: SI unit), and of a 3D one (``NAME_J``; the bowl's lengths).
SI_COLUMNS, SI_COLUMNS_3D = _si_columns(2), _si_columns(3)


def run_dimension(variables):
    """3 for a run whose ``-var`` values (or results.csv row) say ``dimension`` 3, else 2."""
    return 3 if str(variables.get("dimension", "")).strip() in ("3", "3.0") else 2


def si_columns(dimension):
    """:data:`SI_COLUMNS` or :data:`SI_COLUMNS_3D`."""
    return SI_COLUMNS_3D if dimension == 3 else SI_COLUMNS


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


def si_values(values, units, dimension=2):
    """The SI value of each result of :data:`DIMENSIONS` (3D: :data:`DIMENSIONS_3D`) in
    ``values`` (None stays None).

    Parameters
    ----------
    values : dict
        LJ results by name (a summary).
    units : dict
        :func:`run_units`.
    dimension : int
        The run's (:func:`run_dimension`).

    Returns
    -------
    dict
        Column of :func:`si_columns` -> value (None where the LJ value is missing).
    """
    kind = {name: dim for dim, names in _BY_DIMENSION[dimension].items() for name in names}
    return {column: None if values.get(name) in (None, "") else float(values[name]) * units[kind[name]]
            for column, (name, _) in si_columns(dimension).items()}


def describe(units, dimension=2):
    """One line: what one LJ unit of the calibration is in SI."""
    return ", ".join(f"{dim} {units[dim]:.4g} {UNIT_LABELS[dimension][dim]}" for dim in
                     ("length", "time", "mass", "energy", "stress"))
