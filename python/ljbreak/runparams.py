"""The parameters of one soil-layer run, read once from its folder.

The deck's variables as LAMMPS held them come from ``runner.json`` (a sweep
run, :mod:`ljbreak.runner`) or, for a deck run by hand, from its record
(:mod:`ljbreak.record`). :class:`RunParams` maps the deck's names (``Wb``,
``Heff``, ``xmid``, ...) to fields once; the post-processing,
the figures and the report take it (or its fields) as arguments and never
read a parameter from those files or guess a default themselves.
(:func:`ljbreak.postprocess.summarize_run` does read ``runner.json`` for what
is not a parameter: wall time, versions, the build's flavour.) Not to be
confused with a run folder's ``params.json``, which the sweep writes: the
``-var`` values it was given, its label, deck and ranks.
"""

from dataclasses import asdict, dataclass
from pathlib import Path

from . import layout, scenario
from .errors import LJBreakInputError
from .fileio import read_json
from .record import read_record


@dataclass(frozen=True)
class RunParams:
    """One run's parameters, in the deck's units (LJ).

    Attributes
    ----------
    dt : float
        Time step of stage 2.
    a, D, m, b : float
        Equilibrium distance, bond energy, particle mass, critical distance.
    box_width : float
        The periodic window (the deck's ``Wb``: W rounded to whole particles).
    layer_thickness : float
        The layer's thickness in whole rows (``Heff``).
    N : int
        Soil particles.
    gap, xmid : float
        Width of the removed part of the obstacle and its centre (midspan).
    t_remove, dump_dt, g : float
    t_end : float or None
        The end of stage 2 as given; None for ``-var t_end auto`` (the run's record says
        when and why it ended: :attr:`ljbreak.record.Record.ended`).
    t_max : float or None
        With ``t_end auto``, the latest end (None: a run made before the deck had it).
    bond_form : float
        The t = 0 network bonds the pairs closer than ``bond_form * b`` (1 for a run made
        before the deck had the variable).
    dt_stack : float or None
        Time step of stage 1 (None: a run made before the deck had the variable).
    W, H : float or None
        Window width and layer thickness as given (``-var W``, ``-var H``, or their
        defaults); None where only the derived values are known.
    dimension : int
        2, or 3: a W x W layer (periodic in x and z) over a disc of diameter ``gap``
        centred at ``x = z = xmid`` (2 for a run whose record does not name it).
    """

    dt: float
    a: float
    D: float
    m: float
    b: float
    box_width: float
    layer_thickness: float
    N: int
    gap: float
    xmid: float
    t_remove: float
    t_end: float
    dump_dt: float
    g: float
    bond_form: float = 1.0
    dt_stack: float = None
    W: float = None
    H: float = None
    t_max: float = None
    dimension: int = 2

    #: field to the deck's variable that holds it
    DECK_NAMES = {"box_width": "Wb", "layer_thickness": "Heff"}
    #: fields that a run made before the deck had their variable lacks (their default holds)
    OPTIONAL = ("bond_form", "dt_stack", "W", "H", "t_max", "dimension")
    #: the word a field may hold instead of a number (read as None)
    WORDS = {"t_end": "auto"}

    @classmethod
    def from_variables(cls, variables, source="the run's variables"):
        """From the deck's variables (name to value, as text or numbers).

        Raises
        ------
        LJBreakInputError
            Naming the variable that is missing or not a number.
        """
        values = {}
        for name in cls.__dataclass_fields__:
            deck_name = cls.DECK_NAMES.get(name, name)
            if deck_name not in variables and name in cls.OPTIONAL:
                continue
            if name in cls.WORDS and str(variables.get(deck_name)) == cls.WORDS[name]:
                values[name] = None
                continue
            try:
                values[name] = float(variables[deck_name])
            except (KeyError, TypeError, ValueError):
                raise LJBreakInputError(f"{source} lack a numeric {deck_name!r}") from None
        values["N"] = int(values["N"])
        if "dimension" in values:
            values["dimension"] = int(values["dimension"])
        return cls(**values)

    @classmethod
    def from_run_dir(cls, run_dir):
        """From a run folder: ``runner.json``, else the deck's record in its outdir.

        Raises
        ------
        LJBreakInputError
            A missing or damaged file, or a missing parameter (named).
        """
        run_dir = Path(run_dir)
        runner = read_json(run_dir / layout.RUNNER)
        if runner.get("variables"):
            return cls.from_variables(runner["variables"], f"{run_dir / layout.RUNNER}: the variables")
        out = layout.outdir(run_dir)
        return cls.from_variables(read_record(out).variables(),
                                  f"{out / scenario.RECORD}: the parameters (no {layout.RUNNER})")

    def as_dict(self):
        return asdict(self)
