"""Regression tests of the validation claims (docs/validation.md, studies/validate.py).

A 2D triangular lattice of spacing a with nearest-neighbour lj/break bonds
(stiffness C = Pi''(a) = 72 D/a^2, area per atom A0 = sqrt(3)/2 a^2) is a
linear-elastic isotropic sheet with
    C11 = 3 sqrt(3)/4 C, C12 = C66 = sqrt(3)/4 C, K = sqrt(3)/2 C,
    E = 2C/sqrt(3), nu = 1/3,
and, for a wave vector k along a bond, the lattice dispersion
    omega_L^2 = C/m [2(1 - cos ka) + 1 - cos(ka/2)],  omega_T^2 = 3 C/m (1 - cos(ka/2)).
Velocity Verlet is stable for dt < 2/omega_max, omega_max = sqrt(6 C/m).
All expected values are computed here from these formulas, never from LAMMPS.
The tolerances are a few times the errors measured by studies/validate.py.
"""

import math

import numpy as np
import pytest

from ljbreak.potential import bond_force, critical_distance

D, A, M = 1.0, 1.0, 1.0
C = 72.0 * D / A ** 2
SQ3 = math.sqrt(3.0)
C11, C12, C66, K = 3 * SQ3 / 4 * C, SQ3 / 4 * C, SQ3 / 4 * C, SQ3 / 2 * C
E_YOUNG, NU = 2 * C / SQ3, 1.0 / 3.0
T0 = 2 * math.pi * math.sqrt(M / C)
DT_BOUND = 2.0 / math.sqrt(6 * C / M)
B = critical_distance(A)


def lattice(make_lmp, nx=4, ny=3, triclinic=False):
    lmp = make_lmp()
    for c in ["units lj", "dimension 2", "boundary p p p", "atom_style atomic",
              f"lattice hex {2.0 / (SQ3 * A * A)!r}",
              ("region box prism 0 %d 0 %d -0.5 0.5 0 0 0" if triclinic else
               "region box block 0 %d 0 %d -0.5 0.5") % (nx, ny),
              "create_box 1 box", "create_atoms 1 box", f"mass 1 {M!r}",
              "pair_style lj/break", f"pair_coeff 1 1 {D!r} {A!r}",
              "compute net all pair lj/break",
              "thermo_style custom step ke pe pxx pyy pxy c_net[1] c_net[2] c_net[3]",
              "thermo_modify norm no"]:
        lmp.command(c)
    lmp.command("run 0")
    return lmp


def box_len(lmp, i):
    lo, hi = lmp.extract_box()[:2]
    return hi[i] - lo[i]


def stress(lmp):
    """Cauchy stress sigma = -P (T = 0, 2D: force per length)."""
    lmp.command("run 0")
    p = lmp.extract_compute("thermo_press", 0, 1)
    return -p[0], -p[1], -p[3]


def strained(make_lmp, exx=0.0, eyy=0.0, gxy=0.0):
    lmp = lattice(make_lmp, triclinic=gxy != 0.0)
    ly = box_len(lmp, 1)
    if exx or eyy:
        lmp.command(f"change_box all x scale {1 + exx!r} y scale {1 + eyy!r} remap units box")
    if gxy:
        lmp.command(f"change_box all xy final {gxy * ly!r} remap units box")
    sxx, syy, sxy = stress(lmp)
    return sxx, syy, sxy, lmp.extract_compute("net", 0, 1)[1]


def test_elastic_constants_from_small_strain(make_lmp):
    e = 1e-4
    p, m = strained(make_lmp, exx=e), strained(make_lmp, exx=-e)
    assert (p[0] - m[0]) / (2 * e) == pytest.approx(C11, rel=5e-6)
    assert (p[1] - m[1]) / (2 * e) == pytest.approx(C12, rel=5e-6)
    bp, bm = strained(make_lmp, exx=e, eyy=e), strained(make_lmp, exx=-e, eyy=-e)
    # biaxial strain e: sigma_xx = (C11 + C12) e = 2 K e
    assert (bp[0] - bm[0]) / (4 * e) == pytest.approx(K, rel=5e-6)
    assert strained(make_lmp, gxy=e)[2] / e == pytest.approx(C66, rel=5e-6)


def test_young_and_poisson_in_uniaxial_stress(make_lmp):
    e = 1e-4
    got = {}
    for sgn in (1, -1):
        lmp = lattice(make_lmp)
        ly0 = box_len(lmp, 1)
        lmp.command(f"change_box all x scale {1 + sgn * e!r} remap units box")
        lmp.command("fix rel all box/relax y 0.0 vmax 1e-4 nreset 1")
        lmp.command("min_modify line quadratic")
        lmp.command("minimize 0 1e-13 20000 200000")
        lmp.command("unfix rel")
        sxx, syy, _ = stress(lmp)
        assert abs(syy) < 1e-8 * abs(sxx)
        got[sgn] = (sxx, box_len(lmp, 1) / ly0 - 1)
    assert (got[1][0] - got[-1][0]) / (2 * e) == pytest.approx(E_YOUNG, rel=1e-5)
    assert -(got[1][1] - got[-1][1]) / (2 * e) == pytest.approx(NU, rel=1e-5)


@pytest.mark.parametrize("pol", ["L", "T"])
def test_standing_wave_frequency(make_lmp, tmp_path, pol):
    """omega of a long-wavelength standing wave: the lattice dispersion to 1e-4 (the
    velocity-Verlet phase error (omega dt)^2/24 at dt = T0/100), the continuum wave
    speed to the lattice-dispersion correction."""
    n = 16
    k = 2 * math.pi / n
    lmp = lattice(make_lmp, nx=n, ny=2)
    dt = T0 / 100
    lmp.command("fix x0 all store/state 0 x")
    lmp.command("compute d all displace/atom")
    lmp.command(f"variable dx atom 1e-4*sin({k!r}*x)")
    lmp.command(f"displace_atoms all move {'v_dx 0 0' if pol == 'L' else '0 v_dx 0'} units box")
    lmp.command(f"variable q atom c_d[{1 if pol == 'L' else 2}]*sin({k!r}*f_x0)")
    lmp.command("compute q all reduce sum v_q")
    lmp.command("fix nve all nve")
    lmp.command(f"timestep {dt!r}")
    c = math.sqrt((9 if pol == "L" else 3) * C / (8 * M)) * A
    lmp.command(f"fix out all ave/time 1 1 1 c_q file {tmp_path / 'q.txt'}")
    lmp.command(f"run {int(1.2 * n / c / dt)}")
    lmp.command("unfix out")
    data = np.loadtxt(tmp_path / "q.txt")
    t, q = data[:, 0] * dt, data[:, 1]
    i = np.where(np.sign(q[:-1]) != np.sign(q[1:]))[0]
    zc = t[i] + dt * q[i] / (q[i] - q[i + 1])
    assert len(zc) >= 2
    omega = math.pi / (zc[1] - zc[0])
    if pol == "L":
        om_lat = math.sqrt(C / M * (2 * (1 - math.cos(k * A)) + 1 - math.cos(k * A / 2)))
    else:
        om_lat = math.sqrt(3 * C / M * (1 - math.cos(k * A / 2)))
    assert omega == pytest.approx(om_lat, rel=1e-4)
    assert omega / k == pytest.approx(c, rel=1e-2)


@pytest.mark.parametrize("direction", ["x", "y"])
def test_ideal_strength_uniaxial_strain(make_lmp, direction):
    """Bonds fail exactly where their length reaches b; the stress just before is the
    sum of the bond tensions over the current area."""
    if direction == "x":
        eps_f = B / A - 1
    else:
        eps_f = math.sqrt((4 * B * B / (A * A) - 1) / 3) - 1
    kw = (lambda e: dict(exx=e)) if direction == "x" else (lambda e: dict(eyy=e))
    before = strained(make_lmp, **kw(eps_f * (1 - 1e-6)))
    after = strained(make_lmp, **kw(eps_f * (1 + 1e-6)))
    assert before[3] == 0 and after[3] > 0
    sig = 0.0
    for bx, by in [(A, 0.0), (A / 2, SQ3 / 2 * A), (-A / 2, SQ3 / 2 * A)]:
        x, y = (bx * (1 + eps_f), by) if direction == "x" else (bx, by * (1 + eps_f))
        r = math.hypot(x, y)
        comp = x if direction == "x" else y
        sig += -bond_force(r, D, A) * comp * comp / r
    sig /= SQ3 / 2 * A * A * (1 + eps_f)
    idx = 0 if direction == "x" else 1
    assert before[idx] == pytest.approx(sig, rel=1e-5)
    assert after[idx] < 0.3 * sig


def nve_energy_error(make_lmp, dt_t0, ncycles, kT=0.01, chunk=None, stop=None):
    lmp = lattice(make_lmp, nx=6, ny=4)
    lmp.command(f"velocity all create {kT!r} 4928459 mom yes dist gaussian")
    lmp.command("fix nve all nve")
    dt = dt_t0 * T0
    lmp.command(f"timestep {dt!r}")
    lmp.command("run 0")
    ke0 = lmp.get_thermo("ke")
    e0 = ke0 + lmp.get_thermo("pe") - lmp.extract_compute("net", 0, 1)[2]
    chunk = chunk or max(1, int(0.25 / dt_t0))
    dev = 0.0
    for _ in range(int(ncycles / dt_t0 / chunk)):
        lmp.command(f"run {chunk} pre no post no")
        e = lmp.get_thermo("ke") + lmp.get_thermo("pe") - lmp.extract_compute("net", 0, 1)[2]
        assert math.isfinite(e)
        dev = max(dev, abs(e - e0))
        if stop and dev > stop * ke0:
            break
    return dev / ke0


def test_intact_energy_error_second_order_in_dt(make_lmp):
    big = nve_energy_error(make_lmp, 0.04, 10)
    small = nve_energy_error(make_lmp, 0.02, 10)
    assert big < 0.05
    assert 3.0 < big / small < 5.0


def test_largest_stable_dt_is_the_verlet_bound(make_lmp):
    """Just below 2/omega_max the lattice stays bounded; just above, it blows up
    (stopped at 10 KE0, long before atoms could be lost)."""
    below = nve_energy_error(make_lmp, 0.95 * DT_BOUND / T0, 40, kT=1e-4, chunk=5, stop=10)
    above = nve_energy_error(make_lmp, 1.05 * DT_BOUND / T0, 40, kT=1e-4, chunk=1, stop=10)
    assert below < 10
    assert above > 10
