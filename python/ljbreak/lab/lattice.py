"""The ideal triangular lattice of lj/break (spacing a, bonds to its 6 neighbors): theory
that studies/validate.py checks LAMMPS against and studies/tension.py compares packings to."""

import math

import numpy as np

from ljbreak.potential import B_OVER_A, bond_force as force

SQ3 = math.sqrt(3.0)


def ideal_strength_theory(direction, D=1.0, a=1.0):
    """Uniaxial strain (lateral box fixed, affine, T = 0) along x (bond direction) or y.

    Cauchy stress sigma(eps) = sum over the 3 bonds per atom of t(r) r_i r_i / r / A,
    A = A0 (1 + eps), t = -f the bond tension. Returns the failure strain (first bonds
    at b), the stress just before failure, the peak stress over [0, eps_fail], and the
    curve function."""
    b = a * B_OVER_A
    A0 = SQ3 / 2 * a * a
    bonds = [(a, 0.0), (a / 2, SQ3 / 2 * a), (-a / 2, SQ3 / 2 * a)]

    def sigma(eps):
        s = 0.0
        for bx, by in bonds:
            x, y = (bx * (1 + eps), by) if direction == "x" else (bx, by * (1 + eps))
            r = math.hypot(x, y)
            comp = x if direction == "x" else y
            s += -force(r, D, a) * comp * comp / r
        return s / (A0 * (1 + eps))

    if direction == "x":
        eps_f = b / a - 1
    else:
        eps_f = math.sqrt((4 * b * b / (a * a) - 1) / 3) - 1
    es = np.linspace(0, eps_f, 20001)
    sig = np.array([sigma(e) for e in es])
    i = int(np.argmax(sig))
    return dict(eps_fail=eps_f, sigma_at_fail=sigma(eps_f), sigma_peak=float(sig[i]),
                eps_peak=float(es[i]), f_b=-force(b, D, a)), sigma
