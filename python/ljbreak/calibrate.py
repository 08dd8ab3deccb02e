"""``ljbreak calibrate``: from a real soil and scene, in SI, to the deck's ``-var`` set and the
table of units (docs/calibration.md).

The model has two material parameters, D and a, and every stress it makes is a constant of
the packing times D/a² (2D: force per length, studies/lab.py checks the scaling). So a given
grain size a fixes the length unit, one stress target fixes D, the density fixes the mass
unit, and these three fix the time unit and the gravity in LJ units. What the model cannot
do is match two stresses whose ratio is not its own (E/sigma_t, UCS/sigma_t are constants of
the potential and the packing) or Poisson's ratio (a constant of the packing): those are
reported as mismatches with their factor, and two stress targets whose ratio the model
cannot reach are refused unless one of them is named with ``--match``.

The dimensionless constants are those of the virtual laboratory (``docs/data/lab_summary.csv``,
in 3D ``lab3d_summary.csv``; studies/lab.py), at its reference case D = a = 1. 2D is plane
strain: the model's E is the plane-strain modulus E/(1 - nu²) of the soil (nu the soil's, if
given, else the one the model's 2D ratio implies, nu_2D/(1 + nu_2D)). 3D (``dimension=3``):
stresses scale as D/a³, E is the soil's own, and the mass unit follows from the packing's
measured density (the lab's stacked height: the 3D packing is looser than close-packed).

The run ends when its outcome is settled (``t_end auto``, docs/soil_layer.md), at the latest
ten times the default run after the removal (a free fall of 2.5 H); ``duration`` fixes t_end
instead.
"""

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from .errors import LJBreakInputError
from .lab.specimen import SPECIMEN, SPECIMEN_3D
from .units import EXTRA_VARS, UNIT_LABELS

#: Accepted units by quantity: unit -> factor to SI.
UNITS = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "km": 1e3},
    "stress": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9},
    "density": {"kg/m3": 1.0, "kg/m^3": 1.0, "g/cm3": 1e3, "g/cm^3": 1e3, "t/m3": 1e3},
    "acceleration": {"m/s2": 1.0, "m/s^2": 1.0},
    "time": {"s": 1.0, "ms": 1e-3, "min": 60.0},
}
#: The stress targets: name -> (the lab's quantity, what it is).
TARGETS = {"E": ("E", "Young's modulus"), "sigma_t": ("sigma_t", "tensile strength"),
           "ucs": ("ucs", "unconfined compressive strength")}
#: The order in which a target is matched when the model reaches both (strength first: the
#: deck's question is whether the layer breaks).
MATCH_ORDER = ("sigma_t", "ucs", "E")
#: The stacking load of the lab's specimens, m g a / D (stage 1b) and times stack_factor 10 (1a).
LAB_LOAD, LAB_STACK_LOAD = 0.02, 0.2
#: The largest stage-1b load at which the lab measured the constants too, by dimension
#: (stack_factor 1; docs/data/lab_load0.208.md: E and sigma_t within the intervals of
#: LAB_LOAD's; lab3d_load0.208.md: E 3 % and sigma_t 2 % higher, the intervals overlapping).
CHECKED_LOAD = {2: 0.208, 3: 0.208}
#: The lab's tables by dimension (docs/data/, studies/lab.py --docs).
LAB_TABLES = {2: "lab_summary.csv", 3: "lab3d_summary.csv"}
#: The deck's rows by dimension: their spacing h in a in the perfect lattice whose count it
#: stacks (the triangular a sqrt(3)/2; close-packed layers, a sqrt(2/3)), and the particles of
#: a row per a^(d-1) (1 per a; 2/sqrt(3) per a^2).
ROW_SPACING = {2: math.sqrt(3) / 2, 3: math.sqrt(2 / 3)}
ROW_COUNT = {2: 1.0, 3: 2 / math.sqrt(3)}
#: The rows of the lab's specimens, the deck's round(H/h): 12 in 2D and 12 in 3D.
LAB_ROWS = {d: round(spec["H"] / ROW_SPACING[d]) for d, spec in ((2, SPECIMEN), (3, SPECIMEN_3D))}
#: The deck's thermo interval at D = a = m = 1 (params.in), in units of a sqrt(m/D).
THERMO_DT = 0.5
#: The deck's default time step and removal time, in units of a sqrt(m/D).
DT, T_REMOVE = 0.005, 20.0
#: The fewest rows of a layer (below, the packing is a few chains, not a layer).
MIN_ROWS = 4
#: The deck's max_particles default.
MAX_PARTICLES = 1_000_000


def quantity(text, kind, name):
    """``"30 kPa"`` -> 30000.0: a value with its unit, in SI; errors name the value.

    Raises
    ------
    LJBreakInputError
        No unit, an unknown unit, not a number, or not finite and > 0.
    """
    m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*([A-Za-z/^0-9]*)\s*", str(text))
    units = UNITS[kind]
    if not m:
        raise LJBreakInputError(f"{name} = {text!r}: not a number with a unit (e.g. 1 {next(iter(units))})")
    number, unit = m.groups()
    if not unit:
        raise LJBreakInputError(f"{name} = {text!r}: units missing; give one of {', '.join(units)} "
                                f"(e.g. {number} {next(iter(units))})")
    if unit not in units:
        raise LJBreakInputError(f"{name} = {text!r}: unknown unit {unit!r} for a {kind}; "
                                f"give one of {', '.join(units)}")
    try:
        value = float(number) * units[unit]
    except ValueError:
        raise LJBreakInputError(f"{name} = {text!r}: {number!r} is not a number") from None
    if not (math.isfinite(value) and value > 0):
        raise LJBreakInputError(f"{name} = {text!r}: must be > 0")
    return value


@dataclass
class Lab:
    """The virtual laboratory's constants at one case: quantity -> (mean, low, high)."""

    values: dict
    source: str
    packings: int = 0
    dimension: int = 2

    @classmethod
    def read(cls, path, D=1.0, a=1.0):
        """The case (D, a) of a ``lab_summary.csv`` or ``lab3d_summary.csv`` (studies/lab.py;
        its stress unit, D/a^2 or D/a^3, says the dimension)."""
        path = Path(path)
        if not path.is_file():
            raise LJBreakInputError(f"{path}: no virtual-laboratory table (studies/lab.py --docs writes "
                                    f"docs/data/{LAB_TABLES[2]}, with --dimension 3 {LAB_TABLES[3]}); "
                                    f"give --lab FILE")
        with open(path, newline="") as f:
            rows = [r for r in csv.DictReader(f) if float(r["D"]) == D and float(r["a"]) == a]
        if not rows:
            raise LJBreakInputError(f"{path}: no rows for the case D = {D:g}, a = {a:g}")
        values = {r["quantity"]: (float(r["mean"]), float(r["low"]), float(r["high"])) for r in rows}
        missing = [k for k in ("E", "sigma_t", "ucs", "nu", "height") if k not in values]
        if missing:
            raise LJBreakInputError(f"{path}: the case D = {D:g}, a = {a:g} lacks {', '.join(missing)}")
        dimension = 3 if any(r["unit"] == "D/a^3" for r in rows) else 2
        return cls(values, str(path), int(rows[0]["packings"]), dimension)

    def row_height(self):
        """The stacked height of one of the deck's rows, in a: the lab's measured height over
        its rows (2D about 1.02 a, not the triangular a sqrt(3)/2; 3D about 1.07 a, not the
        close-packed a sqrt(2/3): stage 1 stacks a perfect layer's count looser)."""
        return self.values["height"][0] / LAB_ROWS[self.dimension]

    def number_density(self):
        """Particles per a^d of the stacked packing: a row's count (:data:`ROW_COUNT`) over the
        measured row height."""
        return ROW_COUNT[self.dimension] / self.row_height()


@dataclass
class Calibration:
    """What ``ljbreak calibrate`` found: the deck's values, the units, the mismatches."""

    deck: dict
    units: dict
    matched: str
    mismatches: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    rows: int = 0
    particles: int = 0


def plane_strain(E, nu):
    """The 2D model's modulus for a soil of Young's modulus E and Poisson's ratio nu."""
    return E / (1 - nu * nu)


def choose_match(targets, lab, match):
    """The target that fixes D: ``match``, or the first of MATCH_ORDER given when the model
    reaches every ratio of the given targets within the lab's interval; else a named error."""
    given = [k for k in MATCH_ORDER if k in targets]
    if not given:
        raise LJBreakInputError("no stress target: give one or two of --E, --sigma-t, --ucs")
    if match is not None:
        if match not in targets:
            raise LJBreakInputError(f"--match {match}: that target was not given "
                                    f"(given: {', '.join(given)})")
        return match
    first = given[0]
    for other in given[1:]:
        asked = targets[other] / targets[first]
        mean, lo, hi = ratio_interval(lab, other, first)
        if not lo <= asked <= hi:
            raise LJBreakInputError(
                f"{other}/{first} = {asked:.4g} asked{' (E in plane strain)' if 'E' in (first, other) else ''}: "
                f"unreachable, the model's is {mean:.4g} "
                f"[{lo:.4g}, {hi:.4g}] whatever D and a (both stresses scale as D/a²); choose the one "
                f"to match with --match {first} or --match {other} (the other is then off by "
                f"x{mean / asked:.3g} or x{asked / mean:.3g})")
    return first


def ratio_interval(lab, num, den):
    """The model's num/den (lab quantities) with an interval from the two means' intervals
    (the widest ratio of their ends: conservative, the lab's tables hold no joint interval)."""
    n, d = lab.values[TARGETS[num][0]], lab.values[TARGETS[den][0]]
    return n[0] / d[0], n[1] / d[2], n[2] / d[1]


def calibrate(density, a, targets, gravity, H, gap, W=None, duration=None, match=None,
              poisson=None, lab=None, D=1.0, a_lj=1.0, m=1.0, max_particles=MAX_PARTICLES):
    """The deck's values and units for a soil and scene (every input in SI).

    Parameters
    ----------
    density : float
        kg/m³.
    a : float
        The particle size (the bond length), m: the model's grain.
    targets : dict
        Some of ``E``, ``sigma_t``, ``ucs`` in Pa.
    gravity : float
        m/s².
    H, gap : float
        The layer's thickness (as stacked: the rows are :meth:`Lab.row_height` apart) and the
        cavity's width (3D: the diameter of its disc), m.
    W : float, optional
        The periodic window, m (default: 10/3 gap, the deck's ratio, at least gap + 4 H; 3D:
        W x W).
    duration : float, optional
        Seconds to run after the removal: a fixed t_end (default ``t_end auto``: the run ends
        when its outcome is settled, at t_max = t_remove + 10 free falls of 2.5 H at the latest).
    match : str, optional
        The target that fixes D (:func:`choose_match`).
    poisson : float, optional
        The soil's Poisson's ratio (compared with the model's; sets the plane-strain E).
    lab : Lab
    D, a_lj, m : float
        The LJ values of D, a and m (the LJ unit system is free: 1, 1, 1 by default).
    max_particles : int
        The dimension is the lab table's (``lab.dimension``).

    Returns
    -------
    Calibration

    Raises
    ------
    LJBreakInputError
        A value out of range, a scene the deck cannot hold, targets it cannot reach.
    """
    for name, value in (("density", density), ("a", a), ("gravity", gravity), ("H", H), ("gap", gap),
                        ("D", D), ("a_lj", a_lj), ("m", m), *targets.items()):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise LJBreakInputError(f"{name} = {value!r}: must be a number > 0")
    if poisson is not None and not -1 < poisson < 0.5:
        raise LJBreakInputError(f"poisson = {poisson!r}: a soil's Poisson's ratio lies in (-1, 0.5)")
    dim = lab.dimension
    nu_model = lab.values["nu"][0]
    nu_soil = poisson if poisson is not None else (nu_model / (1 + nu_model) if dim == 2 else nu_model)
    goal = dict(targets)
    if "E" in goal and dim == 2:
        goal["E"] = plane_strain(goal["E"], nu_soil)
    matched = choose_match(goal, lab, match)
    L = a / a_lj
    stress = goal[matched] / (lab.values[TARGETS[matched][0]][0] * D / a_lj ** dim)
    energy = stress * L ** dim                               # 2D: J per metre of depth
    mass = density * L ** dim / (m * lab.number_density() / a_lj ** dim)   # the packing's density
    time = L * math.sqrt(mass / energy)
    units = dict(length=L, time=time, mass=mass, energy=energy, stress=stress)
    cal = Calibration({}, units, matched)
    g = gravity * time ** 2 / L
    H_lj, gap_lj = H / L, gap / L
    W_lj = W / L if W is not None else max(10 / 3 * gap_lj, gap_lj + 4 * H_lj)
    row = lab.row_height() * a_lj
    cal.rows = round(H_lj / row)
    base = round(W_lj / a_lj) ** (dim - 1)                   # the window in a, per row
    cal.particles = round(base * ROW_COUNT[dim] * cal.rows + 2 * base)   # and the obstacle's 2 rows
    if cal.rows < MIN_ROWS:
        raise LJBreakInputError(f"H = {H:g} m is {cal.rows} rows of a = {a:g} m: a layer needs at least "
                                f"{MIN_ROWS}; give a smaller a (at most {H / (MIN_ROWS * row / a_lj):.3g} m)")
    if cal.particles > max_particles:
        raise LJBreakInputError(f"the scene (W = {W_lj * L:g} m, H = {H:g} m) at a = {a:g} m is {cal.particles:,} "
                                f"particles, more than max_particles {max_particles:,}: give a larger a "
                                f"(about {a * math.sqrt(cal.particles / max_particles):.3g} m) or a smaller scene")
    if gap_lj >= W_lj - 2 * a_lj:
        raise LJBreakInputError(f"gap = {gap:g} m: must be narrower than the window W = {W_lj * L:g} m "
                                f"less 2 a, so that supports remain")
    fall = math.sqrt(5 * H_lj / g)
    load = m * g * a_lj / D
    stack_factor = max(1.0, LAB_STACK_LOAD / load)
    tau = a_lj * math.sqrt(m / D)
    t_remove = T_REMOVE * tau
    # the deck's H counts rows of the perfect lattice (round(H/h)): the rows that stack to H
    cal.deck = dict(dimension=dim) if dim == 3 else {}
    cal.deck.update(D=D, D_stack=D, a=a_lj, m=m, g=g, stack_factor=stack_factor, W=W_lj,
                    H=cal.rows * ROW_SPACING[dim] * a_lj,
                    gap=gap_lj, dt=DT * tau, t_remove=t_remove, ke_rest=1e-12 * D)
    if duration is not None:
        cal.deck.update(t_end=t_remove + duration / time)
    else:
        thermo = THERMO_DT * tau
        cal.deck.update(t_end="auto", t_max=t_remove + 10 * fall, thermo_dt=thermo,
                        dump_dt=thermo * max(1, round((t_remove + fall) / 40 / thermo)))
    cal.deck.update(extra_vars=EXTRA_VARS, **{f"unit_{k}": v for k, v in units.items()})
    for other in targets:
        if other != matched:
            model = lab.values[TARGETS[other][0]][0] * D / a_lj ** dim * stress
            cal.mismatches.append((other, goal[other], model,
                                   f"{TARGETS[other][1]}: asked {fmt_si(goal[other], 'Pa')}"
                                   + (" (plane strain)" if other == "E" and dim == 2 else "")
                                   + f", the model gives {fmt_si(model, 'Pa')} at the matched "
                                   f"{matched}: x{model / goal[other]:.3g}"))
    nu_lo, nu_hi = lab.values["nu"][1:]
    if poisson is not None and dim == 2:
        asked2d = poisson / (1 - poisson)
        cal.mismatches.append(("nu", asked2d, nu_model, f"Poisson's ratio: asked {poisson:g} (2D plane strain "
                               f"{asked2d:.3g}), the model's is fixed by the packing at {nu_model:.3g} "
                               f"[{nu_lo:.3g}, {nu_hi:.3g}] (plane strain {nu_model / (1 + nu_model):.3g})"))
    elif poisson is not None:
        nu_z = lab.values["nu_z"]
        cal.mismatches.append(("nu", poisson, nu_model, f"Poisson's ratio: asked {poisson:g}, the model's is "
                               f"fixed by the packing at {nu_model:.3g} [{nu_lo:.3g}, {nu_hi:.3g}] across the "
                               f"layer and {nu_z[0]:.3g} [{nu_z[1]:.3g}, {nu_z[2]:.3g}] within it"))
    rows = LAB_ROWS[dim]
    if load > CHECKED_LOAD[dim] or abs(cal.rows - rows) > 2:
        cal.notes.append(f"the layer's weight per bond, m g a/D = {load:.3g} over {cal.rows} rows, lies outside "
                         f"the lab's measured range ({LAB_LOAD:g}-{CHECKED_LOAD[dim]:g} over {rows} rows): E and "
                         f"sigma_t of its packing are not measured; run studies/lab.py"
                         f"{' --dimension 3' if dim == 3 else ''} --load {load:.3g} "
                         f"--stack-factor {stack_factor:.3g} to measure them")
    return cal


def fmt_si(value, unit):
    """``30000, 'Pa'`` -> ``30 kPa``."""
    for factor, prefix in ((1e9, "G"), (1e6, "M"), (1e3, "k"), (1.0, ""), (1e-3, "m")):
        if abs(value) >= factor:
            return f"{value / factor:.4g} {prefix}{unit}"
    return f"{value:.4g} {unit}"


def sweep_text(cal, command):
    """The sweep file (TOML, :mod:`ljbreak.plan`'s format) of a calibration, units as comments too."""
    labels = UNIT_LABELS[cal.deck.get("dimension", 2)]
    lines = [f"# {command}", "# ljbreak calibrate: the deck's values for a soil and scene given in SI",
             "# (docs/calibration.md). One LJ unit is:"]
    lines += [f"#   {k:7s} {v:.6g} {labels[k]}" for k, v in cal.units.items()]
    lines += [f"# matched: {cal.matched}; {cal.rows} rows, about {cal.particles:,} particles"]
    lines += [f"# cannot match: {text}" for *_, text in cal.mismatches]
    lines += [f"# note: {n}" for n in cal.notes]
    lines += ["#   ljbreak sweep OUT --file THIS_FILE", "[set]"]
    for k, v in cal.deck.items():
        lines.append(f'{k} = "{v}"' if isinstance(v, str) else f"{k} = {v:.10g}")
    return "\n".join(lines) + "\n"


def report_lines(cal):
    """What ``ljbreak calibrate`` prints: the -var set, the units, what it cannot match."""
    out = ["deck variables (-var NAME VALUE):"]
    dim = cal.deck.get("dimension", 2)
    labels = UNIT_LABELS[dim]
    out += [f"  {k} = {v}" if isinstance(v, str) else f"  {k} = {v:.6g}" for k, v in cal.deck.items()
            if not k.startswith("unit_") and k != "extra_vars"]
    out += [f"units (one LJ unit in SI{'; 2D: mass and energy per metre of depth' if dim == 2 else ''}):"]
    out += [f"  {k:7s} {v:.6g} {labels[k]}" for k, v in cal.units.items()]
    s = cal.units["time"]
    end = (f"t_end = {cal.deck['t_end'] * s:.4g} s" if cal.deck["t_end"] != "auto" else
           f"t_end auto (when the outcome is settled; t_max = {cal.deck['t_max'] * s:.4g} s)")
    out += [f"  dt = {cal.deck['dt'] * s:.4g} s, {end}, D = {cal.deck['D'] * cal.units['energy']:.4g} "
            f"{labels['energy']}, m = {cal.deck['m'] * cal.units['mass']:.4g} {labels['mass']} per particle",
            f"matched: {cal.matched}; {cal.rows} rows, about {cal.particles:,} particles"]
    out += [f"cannot match: {text}" for *_, text in cal.mismatches]
    out += [f"note: {n}" for n in cal.notes]
    return out
