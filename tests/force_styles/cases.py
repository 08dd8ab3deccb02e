"""Force-style test cases: the YAML files of this folder, and the systems they describe.

A case file, like the ones of LAMMPS's ``unittest/force-styles``, holds the input of a
case (geometry, coefficients, run length) above the line :data:`MARKER` and its reference
numbers, written by ``generate.py``, below it. Positions, types and velocities are not
listed: :func:`system` draws them from the lattice spec and the seed of the case.
"""

from pathlib import Path

import numpy as np
import yaml

from ljbreak.potential import B_OVER_A
from ljbreak_testlib import fcc_lattice, hex_lattice

HERE = Path(__file__).resolve().parent

#: The line above which a case file is input (kept as written), below it references.
MARKER = "# --- references: written by generate.py, do not edit by hand ---"

#: LAMMPS's equilibrium distance of lj/cut is 2^(1/6) sigma; lj/break's is a.
TWO_M16 = 2.0 ** (-1.0 / 6.0)


def names():
    """Names of the case files (without ``.yaml``), sorted."""
    return sorted(p.stem for p in HERE.glob("*.yaml"))


def load(name):
    """The case ``name`` as a dict (input and references), with ``name`` set."""
    case = yaml.safe_load((HERE / f"{name}.yaml").read_text())
    case["name"] = name
    return case


def input_text(name):
    """The input part of a case file, up to and including :data:`MARKER`."""
    text = (HERE / f"{name}.yaml").read_text()
    head, sep, _ = text.partition(MARKER)
    return head.rstrip("\n") + "\n\n" + MARKER + "\n"


def type_coeffs(case):
    """Per-type ``(D, a, b, gamma)``, 1-based rows: ``b`` defaults to ``a (13/7)^(1/6)``."""
    gammas = case.get("gamma", [0.0] * len(case["types"]))
    rows = [(0.0, 0.0, 0.0, 0.0)]
    for (D, a, *b), g in zip(case["types"], gammas):
        rows.append((float(D), float(a), float(b[0]) if b else a * B_OVER_A, float(g)))
    return np.array(rows)


def pair_coeffs(case):
    """``(ntypes+1, ntypes+1, 4)`` array of ``(D, a, b, gamma)`` for every type pair.

    Mixing as docs/pair_lj_break.md states it: D and gamma geometrically, a and b by
    the case's ``mix`` rule.
    """
    t = type_coeffs(case)
    n = len(t)
    out = np.zeros((n, n, 4))
    for i in range(1, n):
        for j in range(1, n):
            (Di, ai, bi, gi), (Dj, aj, bj, gj) = t[i], t[j]
            if i == j:
                out[i, j] = t[i]
                continue
            if case.get("mix", "geometric") == "geometric":
                dist = lambda p, q: np.sqrt(p * q)  # noqa: E731
            else:
                dist = lambda p, q: 0.5 * (p + q)  # noqa: E731
            out[i, j] = (np.sqrt(Di * Dj), dist(ai, aj), dist(bi, bj), np.sqrt(gi * gj))
    return out


def system(case):
    """Positions, types, velocities and box of a case.

    Either listed (``positions``, optional ``atom_types``, ``velocities`` and ``box``)
    or drawn from ``lattice``: ``style`` ``hex`` (2D triangular, ``cells: [nx, ny]``
    atoms per row and rows) or ``fcc`` (``cells: [nx, ny, nz]`` conventional cells),
    nearest neighbours 1 apart, each atom moved by a uniform jitter, given a type drawn
    from 1..ntypes and a velocity of temperature ``temperature`` (uniform components,
    no net momentum), all from ``seed``. With ``boundary: f`` the box leaves ``margin``
    of free space around the lattice; with ``p`` it is the lattice's periodic cell.

    Returns
    -------
    dict
        ``x`` ``(n, 3)``, ``types`` ``(n,)``, ``v`` ``(n, 3)``, ``lo``/``hi`` box
        bounds, ``periodic`` (three bools).
    """
    dim = case["dimension"]
    periodic = [case["boundary"] == "p"] * 2 + [dim == 2 or case["boundary"] == "p"]
    if "positions" in case:
        x = np.array(case["positions"], dtype=float)
        n = len(x)
        types = np.array(case.get("atom_types", [1] * n))
        v = np.array(case.get("velocities", np.zeros((n, 3))), dtype=float)
        (lo, hi) = np.array(case["box"], dtype=float).T
        return dict(x=x, types=types, v=v, lo=lo, hi=hi, periodic=periodic)
    spec = case["lattice"]
    cells = spec["cells"]
    if spec["style"] == "hex":
        x = hex_lattice(*cells)
        hi = np.array([cells[0], cells[1] * np.sqrt(3.0) / 2.0, 0.5])
    else:
        x = fcc_lattice(*cells)
        hi = np.array(cells, dtype=float) * np.sqrt(2.0)
    lo = np.zeros(3) if dim == 3 else np.array([0.0, 0.0, -0.5])
    n = len(x)
    rng = np.random.default_rng(spec["seed"])
    x = x + rng.uniform(-1.0, 1.0, (n, 3)) * spec.get("jitter", 0.0)
    types = rng.integers(1, len(case["types"]) + 1, n)
    v = rng.uniform(-1.0, 1.0, (n, 3)) * np.sqrt(3.0 * spec.get("temperature", 0.0))
    if dim == 2:
        x[:, 2] = v[:, 2] = 0.0
    v -= v.mean(axis=0)
    if case["boundary"] == "p":
        length = hi - lo
        x[:, :dim] = lo[:dim] + (x[:, :dim] - lo[:dim]) % length[:dim]
    else:
        margin = np.full(3, spec.get("margin", 5.0))
        if dim == 2:
            margin[2] = 0.0
        lo, hi = lo - margin, hi + margin
    return dict(x=x, types=types, v=v, lo=lo, hi=hi, periodic=periodic)


def volume(sys, dim):
    """Box volume (area in 2D): what ``compute pressure`` divides the virial by."""
    length = sys["hi"] - sys["lo"]
    return float(np.prod(length[:dim]))
