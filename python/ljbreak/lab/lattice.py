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


def close_packed_moduli(D=1.0, a=1.0):
    """The ideal close-packed (fcc) lattice of spacing a, bonds to its 12 neighbours of
    stiffness C = 72 D/a², loaded within a close-packed plane (x-z, y normal to it: the 3D
    deck's layers): Young's modulus E_x and Poisson's ratios nu_yx (across the layers) and
    nu_zx (within them), in D/a³.

    The stiffness of a Bravais lattice of central springs at rest is affine,
    C_ijkl = sum over bonds of C a² n_i n_j n_k n_l / (2 V), V = a³/sqrt(2) per atom; the
    bonds: 6 in the plane, 3 above and 3 below it at height a sqrt(2/3) (fcc: the layers above
    and below sit on opposite hollows). E = 1/S_xx in the compliance, nu = -S_yx/S_xx."""
    k = 72 * D / (a * a)
    h, r = math.sqrt(2 / 3), 1 / SQ3
    bonds = [(math.cos(t), 0.0, math.sin(t)) for t in np.arange(6) * math.pi / 3]
    bonds += [(r * math.cos(t), s * h, r * math.sin(t))
              for s, phase in ((1, math.pi / 6), (-1, -math.pi / 6))
              for t in phase + np.arange(3) * 2 * math.pi / 3]
    voigt = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]
    c = np.zeros((6, 6))
    for n in bonds:
        for I, (i, j) in enumerate(voigt):
            for J, (p, q) in enumerate(voigt):
                c[I, J] += k * a * a * n[i] * n[j] * n[p] * n[q] / (2 * a ** 3 / math.sqrt(2))
    s = np.linalg.inv(c)
    return dict(E=float(1 / s[0, 0]), nu_y=float(-s[1, 0] / s[0, 0]), nu_z=float(-s[2, 0] / s[0, 0]))
