"""What a means: the a-scaling identities of the lj/break sheet, measured in LAMMPS.

A 2D triangular lattice of spacing a with nearest-neighbour bonds Pi(r) = D[(a/r)^12 -
2(a/r)^6] is an isotropic sheet with bond stiffness C = Pi''(a) = 72 D/a^2, Young's modulus
E = 2C/sqrt(3), density rho = m/A0 (A0 = sqrt(3)/2 a^2, the area per particle) and, under
uniaxial strain along a bond, an ideal tensile strength sigma_f proportional to f(b)/a
(f(b) = Pi'(b) the largest bond tension, b = a (13/7)^(1/6)). Hence:

* the paper's way, D and m fixed: E, rho and sigma_f all scale as 1/a^2;
* the same material finer or coarser, D ~ a^2 and m ~ a^2: E, rho and sigma_f do not change
  (while the fracture energy per unit crack length, ~ D/a, grows like a).

Expected values come from python/ljbreak/potential.py's Pi(r) by numerical derivatives, not
from the closed forms and never from LAMMPS; the measured ones from small periodic lattices:
C11 and C12 from +-1e-4 uniaxial strain (E = (C11^2 - C12^2)/C11), rho from the box, the
stress just before the first bond reaches b under uniaxial strain along x.
"""

import math

import pytest

from ljbreak.potential import bond_energy, bond_force, critical_distance

SQ3 = math.sqrt(3.0)
A_VALUES = (0.5, 0.7, 1.0, 1.4)                   # the a-study
A_REF, D_REF, M_REF = 1.0, 1.0, 1.0
NX, NY = 6, 4                                     # cells of the periodic lattice
STRAIN = 1e-4


def material(a, way):
    """(D, m) of the sheet of spacing a: fixed (the paper's way) or scaled ~ a^2."""
    k = (a / A_REF) ** 2 if way == "scaled" else 1.0
    return D_REF * k, M_REF * k


def second_derivative(f, x, h):
    return (f(x + h) - 2 * f(x) + f(x - h)) / (h * h)


def tension(r, D, a):
    """Bond tension Pi'(r), by a central difference of potential.py's Pi."""
    h = 1e-6 * a
    return (bond_energy(r + h, D, a) - bond_energy(r - h, D, a)) / (2 * h)


def expected(a, D, m):
    """E, rho and sigma_f of the ideal sheet, from Pi(r) alone."""
    C = second_derivative(lambda r: bond_energy(r, D, a), a, 1e-4 * a)
    b = critical_distance(a)
    eps_f = b / a - 1                              # the axial bond reaches b first
    sigma = 0.0
    for bx, by in ((a, 0.0), (a / 2, SQ3 / 2 * a), (-a / 2, SQ3 / 2 * a)):
        x, y = bx * (1 + eps_f), by
        r = math.hypot(x, y)
        sigma += tension(r, D, a) * x * x / r
    sigma /= SQ3 / 2 * a * a * (1 + eps_f)
    return dict(C=C, E=2 * C / SQ3, rho=m / (SQ3 / 2 * a * a), sigma_f=sigma, f_b=tension(b, D, a),
                eps_f=eps_f)


def sheet(make_lmp, a, D, m):
    lmp = make_lmp()
    for c in ["units lj", "dimension 2", "boundary p p p", "atom_style atomic",
              f"lattice hex {2.0 / (SQ3 * a * a)!r}",
              f"region box block 0 {NX} 0 {NY} -0.5 0.5", "create_box 1 box", "create_atoms 1 box",
              f"mass 1 {m!r}", f"neighbor {0.3 * a!r} bin", "pair_style lj/break", f"pair_coeff 1 1 {D!r} {a!r}",
              "compute net all pair lj/break", "thermo_style custom step pe pxx pyy c_net[1] c_net[2]",
              "thermo_modify norm no", "run 0"]:
        lmp.command(c)
    return lmp


def strained_stress(make_lmp, a, D, m, exx):
    """(sigma_xx, sigma_yy, broken bonds) after a uniaxial strain exx of the bonded sheet."""
    lmp = sheet(make_lmp, a, D, m)
    lmp.command(f"change_box all x scale {1 + exx!r} remap units box")
    lmp.command("run 0")
    p = lmp.extract_compute("thermo_press", 0, 1)
    return -p[0], -p[1], lmp.extract_compute("net", 0, 1)[1]


def measured(make_lmp, a, D, m):
    plus = strained_stress(make_lmp, a, D, m, STRAIN)
    minus = strained_stress(make_lmp, a, D, m, -STRAIN)
    c11, c12 = (plus[0] - minus[0]) / (2 * STRAIN), (plus[1] - minus[1]) / (2 * STRAIN)
    lmp = sheet(make_lmp, a, D, m)
    lo, hi = lmp.extract_box()[:2]
    rho = lmp.get_natoms() * m / ((hi[0] - lo[0]) * (hi[1] - lo[1]))
    eps_f = critical_distance(a) / a - 1
    before = strained_stress(make_lmp, a, D, m, eps_f * (1 - 1e-7))
    after = strained_stress(make_lmp, a, D, m, eps_f * (1 + 1e-7))
    return dict(E=(c11 * c11 - c12 * c12) / c11, rho=rho, sigma_f=before[0],
                broken_before=before[2], broken_after=after[2])


@pytest.fixture(scope="module")
def results():
    """Measured and expected values for every a, both ways (one LAMMPS sheet per strain)."""
    from ljbreak_testlib import new_lammps
    made = []

    def factory(*args):
        made.append(new_lammps(*args))
        return made[-1]

    out = {}
    for way in ("fixed", "scaled"):
        for a in A_VALUES:
            D, m = material(a, way)
            out[way, a] = (measured(factory, a, D, m), expected(a, D, m))
            while made:
                made.pop().close()
    return out


@pytest.mark.parametrize("way", ["fixed", "scaled"])
@pytest.mark.parametrize("a", A_VALUES)
def test_stiffness_is_72_D_over_a2(a, way):
    """potential.py's Pi has the bond stiffness C = 72 D/a^2 (the deck's formula)."""
    D, m = material(a, way)
    assert expected(a, D, m)["C"] == pytest.approx(72 * D / a ** 2, rel=1e-6)


@pytest.mark.python_only
@pytest.mark.parametrize("a", A_VALUES)
def test_potential_py_against_its_definition(a):
    """potential.py, which the tests take the model from, against numbers derived here: Pi has
    its minimum -D at a, its force is -Pi', and b is where Pi'' changes sign (Pi'' = 0 gives
    (a/b)^6 = 7/13)."""
    D = 1.3
    assert bond_energy(a, D, a) == pytest.approx(-D, rel=1e-15)
    assert bond_force(a, D, a) == pytest.approx(0.0, abs=1e-12)
    for r in (0.9 * a, 1.05 * a, 1.3 * a):
        assert bond_force(r, D, a) == pytest.approx(-tension(r, D, a), rel=1e-7)
    b, h = critical_distance(a), 1e-3 * a
    curvature = [second_derivative(lambda r: bond_energy(r, D, a), x, 1e-5 * a)
                 for x in (b - h, b + h)]
    assert curvature[0] > 0 > curvature[1]


@pytest.mark.parametrize("way", ["fixed", "scaled"])
@pytest.mark.parametrize("a", A_VALUES)
def test_measured_sheet_matches_the_potential(results, a, way):
    """E = 2C/sqrt(3), rho = m/A0 and the ideal strength, measured, against Pi(r)."""
    got, want = results[way, a]
    assert got["E"] == pytest.approx(want["E"], rel=1e-4)        # strain 1e-4: O(eps^2) error
    assert got["rho"] == pytest.approx(want["rho"], rel=1e-12)
    assert got["broken_before"] == 0 and got["broken_after"] > 0   # fails at eps_f = b/a - 1
    assert got["sigma_f"] == pytest.approx(want["sigma_f"], rel=1e-5)


def test_same_material_finer_or_coarser(results):
    """D ~ a^2, m ~ a^2: E, rho and the ideal strength are the same for every a."""
    ref = results["scaled", A_REF][0]
    for a in A_VALUES:
        got = results["scaled", a][0]
        for key in ("E", "rho", "sigma_f"):
            assert got[key] == pytest.approx(ref[key], rel=1e-5), (a, key)


def test_paper_way_scales_as_inverse_a2(results):
    """D, m fixed: E, rho and the ideal strength all scale as 1/a^2."""
    ref = results["fixed", A_REF][0]
    for a in A_VALUES:
        got = results["fixed", a][0]
        for key in ("E", "rho", "sigma_f"):
            assert got[key] * a ** 2 == pytest.approx(ref[key] * A_REF ** 2, rel=1e-5), (a, key)


def test_strength_is_proportional_to_f_b_over_a(results):
    """sigma_f a / f(b) is one number (the lattice geometry) for every a, D and m."""
    ratios = [got["sigma_f"] * a / want["f_b"] for (way, a), (got, want) in results.items()]
    assert max(ratios) == pytest.approx(min(ratios), rel=1e-5)
