"""The one place that turns a force-style case into LAMMPS commands.

The driver (``force_styles/driver.py``, run by ``tests/test_force_styles.py`` and
``tests/test_gpu_force_styles.py``) and the behavioural tests that need their
own script (``test_restart.py``, ``test_outputs.py``) all build their decks here: a
:func:`head` (system, pair style, computes, thermo, integrator) to which they append
their own run lines.
"""

import numpy as np

from force_styles.cases import TWO_M16, pair_coeffs, system, type_coeffs
from ljbreak_testlib import THERMO_EXACT, fmt, gpu_deck_head, write_data

#: Global vector of ``compute pair lj/break``, per-atom sums of ``compute lj/break/atom``
#: and the pair virial (pressure times volume), as thermo columns.
NETWORK = [f"c_pr[{k}]" for k in range(1, 5)]
PER_ATOM_SUMS = [f"c_red[{k}]" for k in range(1, 5)]
VIRIAL = [f"c_vir[{k}]" for k in range(1, 7)]

#: Per-atom dump columns: forces and the ``compute lj/break/atom`` array.
FORCES = ["fx", "fy", "fz"]
PER_ATOM = [f"c_pa[{k}]" for k in range(1, 5)]


def write_system(case, path):
    """Write the atoms of ``case`` (:func:`~force_styles.cases.system`) as a data file."""
    sys = system(case)
    write_data(path, sys["x"], sys["lo"], sys["hi"], types=sys["types"],
               ntypes=len(case["types"]), velocities=sys["v"])


def pair_lines(case, style="lj/break"):
    """``pair_style``, ``pair_coeff`` and ``pair_modify`` lines of ``case``.

    ``style`` ``lj/cut`` gives the equivalent of an intact network: ``epsilon = D``,
    ``sigma = a 2^(-1/6)``, cutoff ``b`` (sigma and the cutoff mix as a and b do).
    A case's ``form`` (optional) is lj/break's ``form`` keyword.
    """
    coeffs = type_coeffs(case)[1:]
    if style == "lj/break":
        lines = ["pair_style lj/break" + (f" form {fmt(case['form'])}" if "form" in case else "")]
        lines += [f"pair_coeff {t} {t} {fmt(D, a, b)}" + (f" gamma {fmt(g)}" if g else "")
                  for t, (D, a, b, g) in enumerate(coeffs, 1)]
    elif style == "lj/cut":
        lines = ["pair_style lj/cut 2.0"]
        lines += [f"pair_coeff {t} {t} {fmt(D, a * TWO_M16, b)}"
                  for t, (D, a, b, _) in enumerate(coeffs, 1)]
    else:
        raise ValueError(style)
    return lines + [modify_line(case)]


def modify_line(case):
    """``pair_modify`` line of ``case``: its mixing rule and shift."""
    return f"pair_modify mix {case.get('mix', 'geometric')} shift {case.get('shift', 'no')}"


def damped(case):
    """Whether any pair of ``case`` has damping (it needs ghost velocities)."""
    return bool(np.any(pair_coeffs(case)[..., 3] > 0))


def head(case, *, style="lj/break", newton="on", source="case.data", coeffs=True,
         processors=None, columns=(), variables=(), thermo=None, atom_map="array",
         integrate=True, device="cpu"):
    """Deck lines of ``case`` up to its first run.

    Parameters
    ----------
    case : dict
        A case (:func:`force_styles.cases.load`, or a dict with the same keys).
    style : {"lj/break", "lj/cut"}
    newton : {"on", "off"}
        ``newton`` for pairs (a restart keeps its own).
    source : str
        The file the atoms come from: ``read_restart`` for ``*.restart`` (it brings the
        pair style and network), otherwise ``read_data`` (written by
        :func:`write_system`, or by ``write_data``).
    coeffs : bool
        Issue ``pair_coeff`` lines; ``False`` with a data file that carries them
        (``pair_style`` and ``pair_modify`` are then issued before ``read_data``).
    processors : str, optional
        ``processors`` grid, e.g. ``"2 1 1"``.
    columns, variables : sequence of str
        Extra thermo columns, and ``variable`` lines they use.
    thermo : int, optional
        Thermo interval (default: the case's ``thermo_every``, else its ``run_steps``).
    atom_map : str
        ``atom_modify map`` (``yes`` or ``array``: ``fx[k]`` in variables needs one).
    integrate : bool
        ``fix nve`` on all atoms (``False``: only what the caller moves moves).
    device : {"cpu", "gpu"}
        ``gpu``: the style's ``/gpu`` variant (:func:`ljbreak_testlib.gpu_deck_head`), which
        needs ``newton`` off.
    """
    restart = source.endswith(".restart")
    dim, flag = case["dimension"], case["boundary"]
    if thermo is None:
        thermo = case.get("thermo_every", case.get("run_steps", 0))
    if device == "gpu" and newton != "off":
        raise ValueError("the GPU package runs newton pair off")
    lines = gpu_deck_head().split("\n") if device == "gpu" else []
    lines += ["units lj", f"dimension {dim}",
             # 2D: z periodic, as LAMMPS requires
             f"boundary {flag} {flag} {'p' if dim == 2 else flag}",
             f"newton {newton}", "atom_style atomic", f"atom_modify map {atom_map}",
             f"processors {processors}" if processors else ""]
    pair = pair_lines(case, style)
    if restart:
        lines.append(f"read_restart {source}")
    elif coeffs:
        lines += [f"read_data {source}", *pair]
    else:
        lines += [pair[0], pair[-1], f"read_data {source}"]
    lines += ["comm_modify vel yes" if damped(case) else "",
              "neighbor 0.3 bin", "neigh_modify every 1 delay 0 check yes",
              "compute vir all pressure NULL virial"]
    thermo_columns = ["step", "ke", "pe", *VIRIAL]
    if style == "lj/break":
        lines += ["compute pr all pair lj/break", "compute pa all lj/break/atom",
                  "compute red all reduce sum " + " ".join(PER_ATOM)]
        thermo_columns += NETWORK + PER_ATOM_SUMS
    lines += [*variables,
              # thermo_style resets thermo_modify: this order
              "thermo_style custom " + " ".join(thermo_columns + list(columns)),
              THERMO_EXACT + " flush yes",
              f"thermo {thermo}",
              f"timestep {fmt(case['timestep'])}",
              "fix nve all nve" if integrate else ""]
    return [line for line in lines if line]


def dump_line(name, style="lj/break", columns=()):
    """``write_dump`` line of forces (and the per-atom array) by atom ID, exact."""
    cols = FORCES + (PER_ATOM if style == "lj/break" else []) + list(columns)
    return (f"write_dump all custom {name} id {' '.join(cols)} "
            "modify sort id format float %.17g")
