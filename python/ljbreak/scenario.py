"""What the post-processing knows about ``inputs/soil_layer.in``: its files,
thermo columns, atom types, parameter sets and stage-1 variables.

Everything the Python side takes from the deck is here, so a change of the
deck's outputs is a change of this one module. The names are those the
deck's header documents (see ``inputs/soil_layer.in`` and
``docs/soil_layer.md``).
"""

import re
from pathlib import Path

from .loader import REPO

#: The soil-layer deck of this repository.
DECK = REPO / "inputs" / "soil_layer.in"

#: Files under the deck's ``outdir``.
LOG = "log.lammps"
FRAMES = "frames.lammpstrj"     # dump custom: id type x y vx vy c_dmg[3]
BONDS = "bonds.lammpstrj"       # dump local: index patom1 patom2 dist eng (pairs within b)
MARKER = "COMPLETED"            # written last by a finished run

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

#: Stage-1 variables when the deck's header cannot be read. ``size`` scales
#: W, H and g, all of them stage-1 parameters.
_STAGE1_FALLBACK = ("size", "a", "m", "D_stack", "W", "H", "obstacle_rows", "loose", "jitter",
                    "seed", "g", "stack_factor", "drag", "dt", "ke_rest", "rest_window")


def logged_parameters(log_path):
    """The deck's variables from its ``soil_layer: parameters:`` log line.

    For a run without ``runner.json`` (the deck run by hand). The line gives
    the box width ``W`` and the effective thickness ``H`` (whole rows): they
    are returned as ``Wb`` and ``Heff`` too, the deck's names for them.

    Returns
    -------
    dict of str to str
        Empty if the log has no such line.
    """
    try:
        text = Path(log_path).read_text(errors="replace")
    except OSError:
        return {}
    m = re.search(r"^soil_layer: parameters: (.*)$", text, re.M)
    if not m:
        return {}
    found = dict(re.findall(r"(\w+)=(\S+)", m.group(1)))
    if "W" in found:
        found["Wb"] = found["W"]
    if "H" in found:
        found["Heff"] = found["H"]
    return found


def stage1_variables(deck=DECK):
    """Variables whose values decide a run's stage-1 restart.

    Read from the deck's header line ``Stage 1 depends on: a, m, ...``;
    ``size`` is added because it scales W, H and g. Runs that agree on all of
    them share one cached stage-1 restart.

    Parameters
    ----------
    deck : str or os.PathLike

    Returns
    -------
    tuple of str
    """
    try:
        text = Path(deck).read_text(errors="replace")
    except OSError:
        return _STAGE1_FALLBACK
    m = re.search(r"Stage 1 depends on:(.*?)(?:and the LAMMPS version|\.\s*$)", text,
                  re.S | re.M)
    if not m:
        return _STAGE1_FALLBACK
    words = re.findall(r"[A-Za-z_][A-Za-z_0-9]*", m.group(1).replace("#", " "))
    names = [w for w in words if w not in ("and", "the")]
    return tuple(dict.fromkeys(["size", *names]))
