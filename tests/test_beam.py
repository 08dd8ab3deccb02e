"""Regression tests of the beam-under-self-weight validation (docs/beam.md, studies/beam.py).

A layer of n rows of the triangular lattice (row spacing s = sqrt(3)/2 a) is a plate of
thickness h = n s with the lattice's E = 2C/sqrt(3) and G = sqrt(3)/4 C (C = 72 D/a^2).
Its axial stiffness is therefore E n s, and its bending stiffness that of n rows of
axial stiffness E s at spacing s about the middle one, E s^3 n (n^2 - 1)/12. Clamped at
both ends over a span L_c, under its weight q per length, the midspan sag is
(Timoshenko, kappa = 5/6)

    w = q L_c^4 / (384 E I) + q L_c^2 / (8 kappa G h).

The clamp is the row-ends of the held atoms: with the held region starting a/4 beyond the
span's last free atom of the even rows and 3a/4 of the odd rows, the mean last held atom
lies a/2 beyond the nominal span on each side, L_c = L + a. Expected values come from these
formulas only; the tolerances are about twice what studies/beam.py measured.
"""

import math

import numpy as np
import pytest

SQ3 = math.sqrt(3.0)
S = SQ3 / 2
C = 72.0
E_LAT, G_LAT, KAPPA = 2 * C / SQ3, SQ3 / 4 * C, 5.0 / 6.0


def layer(make_lmp, n, xlo, xhi, boundary):
    lmp = make_lmp()
    for c in ["units lj", "dimension 2", "atom_style atomic", "atom_modify map array",
              f"boundary {boundary}", f"lattice hex {2 / SQ3!r}",
              f"region box block {xlo} {xhi} -2 {n * S + 1} -0.5 0.5 units box",
              "create_box 2 box",
              f"region body block INF INF -0.1 {(n - 1) * S + 0.1} INF INF units box",
              "create_atoms 1 region body", "mass * 1.0",
              "pair_style lj/break", "pair_coeff * * 1.0 1.0",
              "neigh_modify exclude type 2 2", "compute net all pair lj/break",
              "thermo_style custom step pe pxx vol fnorm c_net[2]",
              "fix e2d all enforce2d", "min_style fire"]:
        lmp.command(c)
    return lmp


def test_layer_axial_stiffness_is_lattice_modulus_times_rows(make_lmp):
    n, w, eps = 4, 20, 1e-3
    lmp = layer(make_lmp, n, 0, w, "p s p")
    force = {}
    for e in (eps, -eps):
        lmp.command(f"change_box all x scale {1 + e!r} remap units box")
        lmp.command("minimize 0.0 1e-11 100000 1000000")
        force[e] = -lmp.get_thermo("pxx") * lmp.get_thermo("vol") / (w * (1 + e))
        lmp.command(f"change_box all x scale {1 / (1 + e)!r} remap units box")
    # central difference: the anharmonic error is ~55 eps^2 = 6e-5
    assert (force[eps] - force[-eps]) / (2 * eps) == pytest.approx(E_LAT * n * S, rel=2e-4)


def clamped_layer(make_lmp, n, span, x0=0.25, clamp=3):
    """An n-row layer over a span, its atoms beyond it held: (lmp, g, nfree, midspan mask).

    Loaded by its weight at a bending strain of ~1e-3 at the clamps."""
    lmp = layer(make_lmp, n, x0 - clamp - 1, x0 + span + clamp + 1, "s s p")
    lmp.command(f"region outside block {x0} {x0 + span} INF INF INF INF side out units box")
    lmp.command("set region outside type 2")
    lmp.command("group free type 1")
    lmp.command("group held type 2")
    lmp.command("fix hold held setforce 0.0 0.0 0.0")
    h = n * S
    g = 2e-3 * E_LAT * h * h / (span * span * n)
    lmp.command(f"fix grav free addforce 0.0 {-g!r} 0.0")
    lmp.command("fix_modify grav energy yes")
    lmp.command("run 0")
    nlocal = lmp.extract_global("nlocal")
    x = lmp.numpy.extract_atom("x")[:nlocal]
    types = lmp.numpy.extract_atom("type")[:nlocal]
    mid = (types == 1) & (np.abs(x[:, 0] - (x0 + span / 2)) < 0.51)
    return lmp, g, int(np.count_nonzero(types == 1)), mid


@pytest.mark.parametrize("n,span", [(4, 35), (6, 52)])
def test_clamped_layer_sag_matches_row_timoshenko(make_lmp, n, span):
    lmp, g, nfree, mid = clamped_layer(make_lmp, n, span)
    nlocal = lmp.extract_global("nlocal")
    y0 = lmp.numpy.extract_atom("x")[:nlocal][mid, 1].copy()
    lmp.command(f"minimize 0.0 {1e-8 * g * nfree!r} 1000000 10000000")
    x = lmp.numpy.extract_atom("x")[:nlocal]
    sag = float(np.mean(y0 - x[mid, 1]))
    assert lmp.extract_compute("net", 0, 1)[1] == 0
    h = n * S
    q, span_c = n * g, span + 1.0
    ei = E_LAT * S ** 3 * n * (n * n - 1) / 12
    expected = q * span_c ** 4 / (384 * ei) + q * span_c ** 2 / (8 * KAPPA * G_LAT * h)
    assert sag == pytest.approx(expected, rel=2e-2)      # measured: 0.998 and 0.992


@pytest.mark.parametrize("dt,converges", [(0.005, True), (0.02, False)])
def test_fire_relaxes_only_below_the_stability_bound(make_lmp, dt, converges):
    """FIRE's step grows to tmax x timestep (tmax = 10). The lattice's velocity-Verlet bound
    is 2/sqrt(6 C/m) = 0.096: at tmax dt = 0.05 a long clamped span (4 rows, L/h = 20)
    relaxes in a few thousand iterations (measured 2,688); at 0.2, twice the bound, the
    stiffest modes blow up, each blow-up resets FIRE's velocities, and the span only creeps.
    0.02 is the deck's stage-1 dt_stack, which read_restart restores: why studies/beam.py sets
    the timestep itself (docs/beam.md)."""
    lmp, g, nfree, _ = clamped_layer(make_lmp, 4, 69)
    lmp.command(f"timestep {dt}")
    ftol = 1e-7 * g * nfree
    lmp.command(f"minimize 0.0 {ftol!r} 20000 200000")
    assert (lmp.get_thermo("fnorm") <= ftol) == converges
    assert (lmp.get_thermo("step") < 10000) == converges
