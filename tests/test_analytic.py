"""Energy and force of one pair against the formulas of docs/pair_lj_break.md.

Two atoms in a large non-periodic box, moved between ``run 0`` commands:

* bonded pair (network formed at the first ``run 0`` with the atoms inside
  ``b``): ``Pi(r) - offset`` for ``r <= b``;
* contact (a pair that never bonded, or whose bond broke): ``Pi(r) + D``
  for ``r < a``, nothing beyond;
* damping ``F_i = -gamma (v_ij . e_ij) e_ij`` on bonded pairs and contacts.

Expected values are computed here with plain float arithmetic from the
coefficients in ``CASES`` (mixing done by hand), never copied from LAMMPS.
``pair->single()`` is checked through ``compute pair/local`` and
``pair->extract()`` through ``lammps.extract_pair`` (LAMMPS >= 29 Aug 2024)
and through ``fix adapt``, which uses it.
"""

import math

import numpy as np
import pytest
from lammps import (LMP_SIZE_ROWS, LMP_STYLE_GLOBAL, LMP_STYLE_LOCAL, LMP_TYPE_ARRAY,
                    LMP_TYPE_VECTOR)

from ljbreak.potential import B_OVER_A, bond_energy, bond_force
from ljbreak_testlib import fmt

RTOL = 1e-12

# Per-type coefficients (D, a, b); b None means the default a (13/7)^(1/6).
# "pair" is the types of the two atoms; "c12" an explicit pair_coeff 1 2.
CASES = [
    dict(id="unit", t1=(1.0, 1.0, None), t2=(1.0, 1.0, None), pair=(1, 1),
         mix="geometric", shift=False),
    dict(id="unit-shift", t1=(1.0, 1.0, None), t2=(1.0, 1.0, None), pair=(1, 1),
         mix="geometric", shift=True),
    dict(id="D2.5-a0.8-b1.0", t1=(2.5, 0.8, 1.0), t2=(1.0, 1.0, None), pair=(1, 1),
         mix="geometric", shift=True),
    dict(id="D0.3-a1.7-type2", t1=(1.0, 1.0, None), t2=(0.3, 1.7, None), pair=(2, 2),
         mix="arithmetic", shift=False),
    dict(id="D7-a1.25-b1.6", t1=(7.0, 1.25, 1.6), t2=(1.0, 1.0, None), pair=(1, 1),
         mix="geometric", shift=False),
    dict(id="mix-geometric", t1=(1.0, 1.0, 1.15), t2=(2.0, 1.3, 1.5), pair=(1, 2),
         mix="geometric", shift=False),
    dict(id="mix-geometric-shift", t1=(1.0, 1.0, 1.15), t2=(2.0, 1.3, 1.5), pair=(1, 2),
         mix="geometric", shift=True),
    dict(id="mix-arithmetic", t1=(0.5, 0.9, 1.2), t2=(3.0, 1.4, 1.5), pair=(2, 1),
         mix="arithmetic", shift=False),
    dict(id="mix-arithmetic-shift", t1=(0.5, 0.9, 1.2), t2=(3.0, 1.4, 1.5), pair=(1, 2),
         mix="arithmetic", shift=True),
    dict(id="mix-arithmetic-default-b", t1=(1.0, 0.9, None), t2=(4.0, 1.2, None),
         pair=(1, 2), mix="arithmetic", shift=True),
    dict(id="explicit-12", t1=(1.0, 1.0, None), t2=(2.0, 1.3, None), c12=(0.7, 1.1, 1.3),
         pair=(1, 2), mix="arithmetic", shift=True),
]

# Distances as multiples of a. Bonded: up to b (shifted energies vanish at b,
# so with shift the last point stays 2 % of a inside, where the difference
# Pi(r) - Pi(b) is still well conditioned). None of them sits where Pi or f
# is zero (r = 2^(-1/6) a and r = a), where a relative error means nothing.
BONDED_S = [0.84, 0.87, 0.93, 0.97, 0.985, 1.015, 1.04, 1.07]
CONTACT_S = [0.8, 0.85, 0.93, 0.97, 0.99]
# contacts feel nothing from a on, also where a bond would still hold
FREE_S = [1.002, 1.05]

# the first atom, and the (unit) direction towards the second
ORIGIN = (0.25, -0.5, 0.75)
DIRECTION = (2.0 / 7.0, 3.0 / 7.0, 6.0 / 7.0)


def case_id(case):
    """Test id of a case."""
    return case["id"]


def type_coeffs(coeffs):
    """Per-type ``(D, a, b)`` with the default ``b`` filled in."""
    D, a, b = coeffs
    return D, a, (B_OVER_A * a if b is None else b)


def pair_params(case, itype=None, jtype=None):
    """Coefficients ``(D, a, b)`` of a type pair, mixed by hand.

    Parameters
    ----------
    case : dict
        One entry of ``CASES``.
    itype, jtype : int, optional
        Type pair; default ``case["pair"]``.

    Returns
    -------
    tuple of float
        ``D`` mixed geometrically, ``a`` and ``b`` by the mixing rule of the
        case, unless ``case`` sets the 1-2 pair explicitly.
    """
    if itype is None:
        itype, jtype = case["pair"]
    i, j = sorted((itype, jtype))
    by_type = {1: type_coeffs(case["t1"]), 2: type_coeffs(case["t2"])}
    if i == j:
        return by_type[i]
    if case.get("c12"):
        return type_coeffs(case["c12"])
    (D1, a1, b1), (D2, a2, b2) = by_type[1], by_type[2]
    if case["mix"] == "geometric":
        dist = lambda p, q: math.sqrt(p * q)
    else:
        dist = lambda p, q: 0.5 * (p + q)
    return math.sqrt(D1 * D2), dist(a1, a2), dist(b1, b2)


def expected(case, r, bonded):
    """Expected pair energy and scalar force at distance ``r``.

    Parameters
    ----------
    case : dict
        One entry of ``CASES``.
    r : float
        Distance of the two atoms.
    bonded : bool
        Bond state of the pair.

    Returns
    -------
    tuple of float
        ``(energy, f)``, with ``f`` positive when repulsive.
    """
    D, a, b = pair_params(case)
    if bonded:
        if r > b:
            return 0.0, 0.0
        offset = bond_energy(b, D, a) if case["shift"] else 0.0
        return bond_energy(r, D, a) - offset, bond_force(r, D, a)
    if r >= a:
        return 0.0, 0.0
    return bond_energy(r, D, a) + D, bond_force(r, D, a)


def assert_rel(got, want, what, rtol=RTOL):
    """Relative comparison; a zero expectation must be met exactly."""
    got, want = np.asarray(got, float), np.asarray(want, float)
    scale = np.max(np.abs(want))
    if scale == 0.0:
        assert np.all(got == 0.0), f"{what}: got {got}, expected exactly 0"
    else:
        err = np.max(np.abs(got - want)) / scale
        assert err < rtol, f"{what}: got {got}, expected {want}, relative error {err:.3g}"


def coeff_line(i, j, coeffs, extra=""):
    """``pair_coeff`` line for ``coeffs = (D, a, b)``; ``b`` None is left out."""
    D, a, b = coeffs
    return f"pair_coeff {i} {j} {fmt(D)} {fmt(a)}" + ("" if b is None else f" {fmt(b)}") + extra


def setup_pair(lmp, case, r0, gamma=None):
    """Two atoms of ``case["pair"]`` at distance ``r0``, then ``run 0``.

    Parameters
    ----------
    lmp : lammps.lammps
        Fresh instance.
    case : dict
        One entry of ``CASES``.
    r0 : float
        Distance at the first ``run 0``, which forms the network.
    gamma : float, optional
        Damping coefficient for every type pair (adds ``comm_modify vel yes``).
    """
    itype, jtype = case["pair"]
    g = "" if gamma is None else f" gamma {fmt(gamma)}"
    cmds = [
        "units lj",
        "atom_style atomic",
        "atom_modify map array",
        "boundary f f f",
        "region box block -8 8 -8 8 -8 8",
        "create_box 2 box",
        "mass * 1.0",
        f"create_atoms {itype} single {' '.join(map(fmt, ORIGIN))}",
        f"create_atoms {jtype} single 0 0 0",
        "pair_style lj/break",
        coeff_line(1, 1, case["t1"], g),
        coeff_line(2, 2, case["t2"], g),
    ]
    if case.get("c12"):
        cmds.append(coeff_line(1, 2, case["c12"], g))
    cmds += [
        f"pair_modify mix {case['mix']} shift {'yes' if case['shift'] else 'no'}",
        "compute pr all pair lj/break",
        "compute pl all pair/local dist eng force",
        "thermo_style custom step pe c_pr[1] c_pr[2] c_pr[3] c_pr[4]",
        "thermo_modify norm no",
    ]
    if gamma is not None:
        cmds.append("comm_modify vel yes")
    for cmd in cmds:
        lmp.command(cmd)
    place(lmp, r0)
    lmp.command("run 0")


def place(lmp, r):
    """Put atom 1 at ``ORIGIN`` and atom 2 at distance ``r`` along ``DIRECTION``."""
    x = [o + r * d for o, d in zip(ORIGIN, DIRECTION)]
    lmp.command(f"set atom 1 x {fmt(ORIGIN[0])} y {fmt(ORIGIN[1])} z {fmt(ORIGIN[2])}")
    lmp.command(f"set atom 2 x {fmt(x[0])} y {fmt(x[1])} z {fmt(x[2])}")


def set_velocity(lmp, v):
    """Give atom 2 the velocity ``v`` (atom 1 keeps its own)."""
    lmp.command("set atom 2 " + " ".join(f"v{c} {fmt(x)}" for c, x in zip("xyz", v)))


def measure(lmp):
    """Energy, forces and geometry after a ``run 0``.

    Returns
    -------
    dict
        ``pe``; ``f1``, ``f2`` (forces on atoms 1 and 2); ``r`` and ``e``
        (distance and unit vector from 1 to 2, from LAMMPS's coordinates, as
        the pair style computes them); ``local`` (rows of compute pair/local);
        ``network`` (compute pair lj/break vector).
    """
    nlocal = lmp.extract_global("nlocal")
    order = np.argsort(lmp.numpy.extract_atom("id")[:nlocal])
    x = np.array(lmp.numpy.extract_atom("x")[:nlocal][order])
    f = np.array(lmp.numpy.extract_atom("f")[:nlocal][order])
    # same subtraction as the pair style: x_i - x_j, squared and summed
    d = x[1] - x[0]
    r = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    # the 2021 numpy wrapper fails on an empty local array: ask for its size first
    nrows = lmp.extract_compute("pl", LMP_STYLE_LOCAL, LMP_SIZE_ROWS)
    local = np.zeros((0, 3))
    if nrows:
        local = np.array(lmp.numpy.extract_compute("pl", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY))
    network = np.array(lmp.numpy.extract_compute("pr", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR))
    return dict(pe=lmp.get_thermo("pe"), f1=f[0], f2=f[1], r=r, e=d / r, local=local,
                network=network)


def check_point(m, case, bonded, what):
    """Compare one measurement with the formulas (energy, forces, single())."""
    eng, fr = expected(case, m["r"], bonded)
    assert_rel(m["pe"], eng, f"{what}: energy")
    # f > 0 pushes atom 2 away from atom 1
    assert_rel(m["f2"], fr * m["e"], f"{what}: force on atom 2")
    assert_rel(m["f1"], -fr * m["e"], f"{what}: force on atom 1")
    _, _, b = pair_params(case)
    if m["r"] < b:
        # compute pair/local lists pairs within the cutoff (b) and asks single()
        assert m["local"].shape[0] == 1, f"{what}: pair/local rows {m['local']}"
        dist, leng, lforce = m["local"][0]
        assert_rel(dist, m["r"], f"{what}: pair/local dist")
        assert_rel(leng, eng, f"{what}: single() energy")
        assert_rel(lforce, fr, f"{what}: single() force")


def run_at(lmp, r):
    """Place the pair at distance ``r``, ``run 0`` and :func:`measure`."""
    place(lmp, r)
    lmp.command("run 0")
    return measure(lmp)


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_bonded_pair(make_lmp, case):
    """A bonded pair follows ``Pi(r) - offset`` for every ``r`` up to ``b``."""
    D, a, b = pair_params(case)
    lmp = make_lmp()
    setup_pair(lmp, case, a)
    radii = [s * a for s in BONDED_S if s * a < b - 0.02 * a]
    if not case["shift"]:
        radii.append(b * (1.0 - 1e-9))  # the edge of the bond, still bonded
    assert len(radii) >= 6
    for r in radii:
        m = run_at(lmp, r)
        # moved within b between runs: the bond is kept (not pruned)
        assert list(m["network"][[0, 1, 3]]) == [1.0, 0.0, 1.0], f"r = {r}: {m['network']}"
        check_point(m, case, True, f"bonded r = {r}")


def break_bond(lmp, case):
    """Pull a bonded pair apart with a short NVE run until the bond breaks."""
    D, a, b = pair_params(case)
    speed = 8.0  # relative kinetic energy 16, above every well depth in CASES
    lmp.command("timestep 0.005")
    set_velocity(lmp, [speed * d for d in DIRECTION])
    lmp.command("fix nve all nve")
    lmp.command("run 100")
    lmp.command("unfix nve")
    lmp.command("velocity all set 0 0 0")
    m = measure(lmp)
    assert m["r"] > b, f"not pulled apart: r = {m['r']}"
    # broken in a step, not pruned between runs: counted as broken
    assert list(m["network"][[0, 1, 3]]) == [0.0, 1.0, 1.0], m["network"]
    # released: -(Pi(r) - offset) at the break, r within one step (speed dt)
    # beyond b, where |f| <= f(inflection) = 2.69 D/a
    offset = bond_energy(b, D, a) if case["shift"] else 0.0
    slack = 2.7 * D / a * speed * 0.005
    assert abs(m["network"][2] + (bond_energy(b, D, a) - offset)) < slack, m["network"]


@pytest.mark.parametrize("history", ["never-bonded", "broken"])
@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_contact(make_lmp, case, history):
    """A pair without a bond is ``Pi(r) + D`` below ``a`` and free above."""
    D, a, b = pair_params(case)
    lmp = make_lmp()
    if history == "never-bonded":
        setup_pair(lmp, case, b + 0.3 * a)
        assert list(measure(lmp)["network"]) == [0.0, 0.0, 0.0, 0.0]
    else:
        setup_pair(lmp, case, a)
        break_bond(lmp, case)
    radii = [s * a for s in CONTACT_S + FREE_S] + [b * (1.0 - 1e-9), b + 0.05 * a]
    for r in radii:
        m = run_at(lmp, r)
        assert m["network"][0] == 0.0, f"r = {r}: a bond formed: {m['network']}"
        check_point(m, case, False, f"contact ({history}) r = {r}")


# Damping: (distance / a, bonded?) and whether gamma acts there.
DAMPING_POINTS = [
    (0.93, True, True), (1.05, True, True),  # bond
    (0.93, False, True),  # contact
    (1.05, False, False),  # within b but neither bonded nor in contact
]


@pytest.mark.parametrize("s,bonded,damped", DAMPING_POINTS)
@pytest.mark.parametrize("case", [CASES[0], CASES[7]], ids=case_id)
def test_damping_force(make_lmp, case, s, bonded, damped):
    """``F_1 = -gamma (v_12 . e_12) e_12`` adds to the conservative force."""
    D, a, b = pair_params(case)
    gamma = 0.7
    lmp = make_lmp()
    setup_pair(lmp, case, a if bonded else b + 0.3 * a, gamma=gamma)
    place(lmp, s * a)
    # atom 2 moves away along e and sideways; only the normal part counts
    u, w = 0.6, (0.9, -0.6, 0.0)  # w is normal to DIRECTION
    v2 = [u * d + q for d, q in zip(DIRECTION, w)]
    set_velocity(lmp, v2)
    lmp.command("run 0")
    m = measure(lmp)
    assert m["network"][0] == (1.0 if bonded else 0.0)
    e = m["e"]  # from atom 1 to atom 2
    v12 = -np.array(v2)  # v_1 - v_2
    e12 = -e  # (x_1 - x_2) / r
    damp1 = -gamma * float(np.dot(v12, e12)) * e12 if damped else np.zeros(3)
    eng, fr = expected(case, m["r"], bonded)
    assert_rel(m["pe"], eng, "energy (damping adds none)")
    assert_rel(m["f1"], -fr * e + damp1, "force on atom 1")
    assert_rel(m["f2"], fr * e - damp1, "force on atom 2")
    if damped:
        # damping is far above the tolerance: the test can tell it from none
        assert np.linalg.norm(damp1) > 1e6 * RTOL * abs(fr)


@pytest.mark.parametrize("case", CASES, ids=case_id)
def test_extract_pair(make_lmp, case):
    """``extract()`` gives D, a, b, gamma for all type pairs, mixed ones too."""
    lmp = make_lmp()
    if not hasattr(lmp, "extract_pair"):
        pytest.skip("this LAMMPS Python module has no extract_pair (before 29 Aug 2024)")
    D, a, _ = pair_params(case)
    setup_pair(lmp, case, a, gamma=0.4)
    arrays = {name: lmp.extract_pair(name) for name in ("D", "a", "b", "gamma")}
    for i in (1, 2):
        for j in (1, 2):
            want = dict(zip("Dab", pair_params(case, i, j)), gamma=0.4)
            for name, value in want.items():
                assert_rel(arrays[name][i][j], value, f"extract {name}[{i}][{j}]")
    assert lmp.extract_pair("nonsense") is None


# fix adapt sets one coefficient of the 1-1 pair through extract(); the case
# has b well above a so that a change of a or b keeps a < r < b possible.
ADAPT_CASE = dict(id="adapt", t1=(1.5, 1.0, 1.3), t2=(1.0, 1.0, None), pair=(1, 1),
                  mix="geometric", shift=True)
ADAPT = [("D", 2.75), ("a", 1.1), ("b", 1.25)]


@pytest.mark.parametrize("name,value", ADAPT)
def test_fix_adapt(make_lmp, name, value):
    """``fix adapt`` changes D, a or b through ``extract()``; energy follows."""
    lmp = make_lmp()
    adapted = dict(ADAPT_CASE)
    D, a, b = ADAPT_CASE["t1"]
    adapted["t1"] = {"D": (value, a, b), "a": (D, value, b), "b": (D, a, value)}[name]
    setup_pair(lmp, ADAPT_CASE, 1.0)
    # defined after the network formed: the next run is the first it adapts
    lmp.command(f"variable new equal {fmt(value)}")
    lmp.command(f"fix ad all adapt 1 pair lj/break {name} 1 1 v_new")
    for s in (0.93, 1.02, 1.12):
        m = run_at(lmp, s)
        assert m["network"][0] == 1.0
        check_point(m, adapted, True, f"fix adapt {name} = {value}, r = {s}")
    # and the unadapted coefficients really give something else
    e_new, _ = expected(adapted, m["r"], True)
    e_old, _ = expected(ADAPT_CASE, m["r"], True)
    assert abs(e_new - e_old) > 1e-3 * abs(e_old)


def test_fix_adapt_gamma(make_lmp):
    """``fix adapt`` switching damping on (gamma 0 -> 0.5) damps the pair in that run."""
    lmp = make_lmp()
    setup_pair(lmp, ADAPT_CASE, 1.0, gamma=0.0)
    place(lmp, 1.05)
    v2 = [0.8 * d for d in DIRECTION]
    set_velocity(lmp, v2)
    lmp.command("variable new equal 0.5")
    lmp.command("fix ad all adapt 1 pair lj/break gamma 1 1 v_new")
    lmp.command("run 0")
    m = measure(lmp)
    _, fr = expected(ADAPT_CASE, m["r"], True)
    e = m["e"]
    damp1 = -0.5 * float(np.dot(-np.array(v2), -e)) * (-e)  # -gamma (v12.e12) e12
    assert_rel(m["f1"], -fr * e + damp1, "force on atom 1 in the first run with gamma adapted")
