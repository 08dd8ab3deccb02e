"""The lj/break pair potential: ``Pi(r) = D [(a/r)^12 - 2 (a/r)^6]`` and its critical distance.

Plain numpy, so that the readers of :mod:`ljbreak.dumpio` can use it without MDAnalysis.
"""

import numpy as np

#: ``b / a`` for the default critical distance, the inflection point of Pi.
B_OVER_A = (13.0 / 7.0) ** (1.0 / 6.0)


def critical_distance(a=1.0):
    """Default critical distance ``b = a (13/7)^(1/6)`` of ``lj/break``.

    Parameters
    ----------
    a : float
        Equilibrium distance.

    Returns
    -------
    float
    """
    return a * B_OVER_A


def bond_energy(r, D=1.0, a=1.0):
    """``Pi(r) = D [(a/r)^12 - 2 (a/r)^6]``."""
    s6 = (a / np.asarray(r, dtype=float)) ** 6
    return D * (s6 * s6 - 2.0 * s6)


def bond_force(r, D=1.0, a=1.0):
    """``f(r) = -Pi'(r) = (12 D/a) [(a/r)^13 - (a/r)^7]`` (positive: repulsion)."""
    s = a / np.asarray(r, dtype=float)
    return 12.0 * D / a * (s ** 13 - s ** 7)
