"""What the post-processing knows about ``inputs/soil_layer.in``: its files,
thermo columns, atom types, parameter sets and stage-1 variables.

Everything the Python side takes from the deck is here, so a change of the
deck's outputs is a change of this one module. The names are those the
deck's header documents (see ``inputs/soil_layer.in`` and
``docs/soil_layer.md``).
"""

from pathlib import Path

from .deckvars import string_variable
from .loader import CHECKOUT

#: The soil-layer deck: the source checkout's, else the copy installed with the package.
DECK = (CHECKOUT / "inputs" if CHECKOUT is not None
        else Path(__file__).resolve().parent / "data") / "soil_layer.in"

#: Files under the deck's ``outdir``.
LOG = "log.lammps"
FRAMES = "frames.lammpstrj"     # dump custom of the soil: id type x y z vx vy vz c_dmg[3]
OBSTACLE = "obstacle.lammpstrj" # write_dump of the obstacle at t = 0: id type x y z
BONDS = "bonds.lammpstrj"       # dump local: index patom1 patom2 dist eng (pairs within b)
MARKER = "COMPLETED"            # written last by a finished run
RECORD = "record.jsonl"         # the deck's record of the run (ljbreak.record reads it)

#: Atom types: the soil layer and the fixed obstacle (partly deleted at t_remove).
SOIL_TYPE = 1
OBSTACLE_TYPE = 2

#: Stage-2 thermo columns, by meaning (the header names LAMMPS prints).
THERMO = {
    "step": "Step",
    "time": "Time",
    "kinetic": "KinEng",
    "potential": "PotEng",
    "intact": "c_net[1]",
    "broken": "c_net[2]",
    "sag": "v_sag",
    "released": "c_net[3]",
    "budget": "v_ebud",
    "reaction": "c_fobs",
}

#: A thermo block belongs to stage 2 (after t = 0) when it has this column.
STAGE2_COLUMN = THERMO["sag"]

#: The shipped parameter sets: ``-var preset NAME`` (bond energy D; see
#: docs/soil_layer.md), weak breaks through, strong bends and cracks partly.
PRESETS = ("weak", "medium", "strong")

#: Variables the sweep sets itself, one value per run.
RESERVED = ("outdir", "cache")

#: The deck's string variable that lists its stage-1 variables (-var names).
STAGE1_VARIABLE = "stage1_vars"


def logged_parameters(log_path):
    """The deck's variables as the run in the folder of ``log_path`` recorded them.

    For a run without ``runner.json`` (the deck run by hand): the ``-var`` values as the
    deck resolved them, and its derived values under its variable names (``Wb``, ``Heff``,
    ``b``, ``xmid``, ...), from the folder's record (:func:`ljbreak.record.read_record`).

    Returns
    -------
    dict of str to str or float
        Empty if the folder has no record.
    """
    from .record import read_record

    return read_record(Path(log_path).parent).variables()


def stage1_variables(deck=DECK):
    """Variables whose values decide a run's stage-1 restart: the deck's ``stage1_vars``.

    Runs that agree on all of them share one cached stage-1 restart. A deck
    without that variable has none (every run is its own group).

    Parameters
    ----------
    deck : str or os.PathLike

    Returns
    -------
    tuple of str
    """
    return tuple(string_variable(deck, STAGE1_VARIABLE).split())
