"""Forces are minus the gradient of the energy (central differences).

Random clusters: a lattice with nearest-neighbour distance 1, jittered with a
seeded RNG. Most atoms exist when the network forms, so the pairs closer
than ``b`` are bonded; a few ("late") atoms are created only after that, so
they have no bonds and their close neighbours are contacts. Two atom types
with geometric mixing give mixed pairs too. Configurations are redrawn until
no pair sits within ``MARGIN`` of a branch boundary (``b`` at formation,
``a`` for contacts), so that displacements of ``H`` cannot change a pair's
branch and no bond breaks or is pruned between the ``run 0`` calls.
"""

import ctypes
import math

import numpy as np
import pytest
from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR

from ljbreak.potential import B_OVER_A
from ljbreak_testlib import fmt

H = 1e-6  # finite-difference step
MARGIN = 5e-3  # least distance of any pair from the branch boundary
RTOL = 1e-6

# per-type (D, a, b); type 2 has its own b
TYPES = {1: (1.0, 1.0, B_OVER_A), 2: (1.7, 1.04, 1.14)}

CLUSTERS = [
    dict(id="3d-fcc-periodic", dim=3, lattice="fcc", cells=(2, 2, 2),
         periodic=(True, True, True), shift=True, newton="on", seed=11),
    dict(id="3d-fcc-slab", dim=3, lattice="fcc", cells=(2, 2, 2),
         periodic=(True, False, True), shift=False, newton="on", seed=12),
    dict(id="3d-fcc-free", dim=3, lattice="fcc", cells=(2, 2, 2),
         periodic=(False, False, False), shift=False, newton="off", seed=13),
    dict(id="2d-hex-periodic", dim=2, lattice="hex", cells=(5, 3),
         periodic=(True, True), shift=False, newton="on", seed=21),
    dict(id="2d-hex-free", dim=2, lattice="hex", cells=(5, 4),
         periodic=(False, False), shift=True, newton="off", seed=22),
    dict(id="2d-hex-strip", dim=2, lattice="hex", cells=(6, 3),
         periodic=(False, True), shift=True, newton="on", seed=23),
]


def lattice_sites(kind, cells):
    """Sites of a lattice with nearest-neighbour distance 1, and its cell.

    Parameters
    ----------
    kind : {"fcc", "hex"}
        3D face-centred cubic or 2D triangular.
    cells : tuple of int
        Unit cells per direction.

    Returns
    -------
    sites : numpy.ndarray
        ``(n, 3)`` positions (z = 0 in 2D), inside ``[0, lengths)``.
    lengths : numpy.ndarray
        Extent of the cells in x, y, z (z = 1 in 2D).
    """
    if kind == "fcc":
        c = math.sqrt(2.0)
        basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * c
        cell = np.array([c, c, c])
        grid = np.array([(i, j, k) for i in range(cells[0]) for j in range(cells[1])
                         for k in range(cells[2])], float)
    else:
        h = math.sqrt(3.0)
        basis = np.array([[0.25, 0.25 * h, 0], [0.75, 0.75 * h, 0]])
        cell = np.array([1.0, h, 1.0])
        grid = np.array([(i, j, 0) for i in range(cells[0]) for j in range(cells[1])], float)
    sites = (grid[:, None, :] * cell + basis[None, :, :]).reshape(-1, 3)
    lengths = cell * np.array(list(cells) + [1] * (3 - len(cells)))
    return sites, lengths


def pair_coeffs(ti, tj):
    """Geometrically mixed ``(D, a, b)`` of a type pair (LAMMPS's default mix)."""
    (D1, a1, b1), (D2, a2, b2) = TYPES[ti], TYPES[tj]
    return math.sqrt(D1 * D2), math.sqrt(a1 * a2), math.sqrt(b1 * b2)


def distances(x, lengths, periodic):
    """All pair distances, minimum image in the periodic directions."""
    d = x[:, None, :] - x[None, :, :]
    for k, p in enumerate(periodic):
        if p:
            d[..., k] -= lengths[k] * np.round(d[..., k] / lengths[k])
    return np.sqrt((d ** 2).sum(axis=-1))


def make_cluster(spec):
    """Draw a jittered configuration that keeps clear of all branch boundaries.

    Parameters
    ----------
    spec : dict
        One entry of ``CLUSTERS``.

    Returns
    -------
    dict
        ``x`` (positions, late atoms last), ``types``, ``nlate``, ``lengths``
        and the counts ``bonds`` and ``contacts`` of the configuration.
    """
    rng = np.random.default_rng(spec["seed"])
    sites, lengths = lattice_sites(spec["lattice"], spec["cells"])
    n, dim = len(sites), spec["dim"]
    periodic = tuple(spec["periodic"]) + (True,) * (3 - dim)
    for _ in range(1000):
        types = rng.integers(1, 3, n)
        late = np.zeros(n, bool)
        late[rng.choice(n, 4, replace=False)] = True
        jitter = rng.normal(0.0, 0.035, (n, 3))
        if dim == 2:
            jitter[:, 2] = 0.0
        x = sites + jitter
        r = distances(x, lengths, periodic)
        a = np.vectorize(lambda i, j: pair_coeffs(i, j)[1])(types[:, None], types[None, :])
        b = np.vectorize(lambda i, j: pair_coeffs(i, j)[2])(types[:, None], types[None, :])
        iu = np.triu_indices(n, 1)
        r, a, b = r[iu], a[iu], b[iu]
        with_late = (late[:, None] | late[None, :])[iu]
        # early pairs: bonded iff r < b at formation; late pairs: contact iff r < a
        boundary = np.where(with_late, a, b)
        if np.any(np.abs(r - boundary) < MARGIN) or np.any(r < 0.85):
            continue
        bonds = int(np.sum(~with_late & (r < b)))
        contacts = int(np.sum(with_late & (r < a)))
        if contacts < 4:
            continue
        order = np.argsort(late, kind="stable")  # late atoms get the last IDs
        return dict(x=x[order], types=types[order], nlate=int(late.sum()), lengths=lengths,
                    periodic=periodic, bonds=bonds, contacts=contacts)
    raise RuntimeError("no admissible configuration drawn")


def build(lmp, spec, cluster):
    """Box, early atoms, network (``run 0``), then the late atoms.

    The box is the lattice's cell in periodic directions and a wide margin
    around the cluster in the others.
    """
    dim, lengths = spec["dim"], cluster["lengths"]
    lo, hi = [], []
    for k in range(3):
        if cluster["periodic"][k]:
            lo.append(0.0)
            hi.append(lengths[k])
        else:
            lo.append(-3.0)
            hi.append(lengths[k] + 3.0)
    if dim == 2:
        lo[2], hi[2] = -0.5, 0.5
    bound = " ".join("p" if p else "f" for p in cluster["periodic"])
    cmds = [
        "units lj",
        f"dimension {dim}",
        "atom_style atomic",
        "atom_modify map array sort 0 0.0",
        f"newton {spec['newton']}",
        f"boundary {bound}",
        f"region box block {lo[0]} {hi[0]} {lo[1]} {hi[1]} {lo[2]} {hi[2]}",
        "create_box 2 box",
        "mass * 1.0",
    ]
    x = cluster["x"].copy()
    for k in range(3):
        if cluster["periodic"][k] and not (dim == 2 and k == 2):
            x[:, k] %= lengths[k]
    cluster["x"] = x
    nearly = len(x) - cluster["nlate"]
    atoms = [f"create_atoms {t} single {fmt(p[0])} {fmt(p[1])} {fmt(p[2])}"
             for t, p in zip(cluster["types"], x)]
    cmds += atoms[:nearly]
    cmds += ["pair_style lj/break"]
    cmds += [f"pair_coeff {t} {t} {' '.join(map(fmt, TYPES[t]))}" for t in TYPES]
    cmds += [
        f"pair_modify shift {'yes' if spec['shift'] else 'no'}",
        "compute pr all pair lj/break",
        "thermo_style custom step pe c_pr[1] c_pr[2] c_pr[3] c_pr[4]",
        "thermo_modify norm no",
        "run 0",
    ]
    cmds += atoms[nearly:]
    for cmd in cmds:
        lmp.command(cmd)


def set_positions(lmp, x):
    """Scatter ``(n, 3)`` positions to the atoms by ID."""
    flat = np.ascontiguousarray(x, dtype=float).ravel()
    lmp.scatter_atoms("x", 1, 3, (ctypes.c_double * flat.size)(*flat))


def gather(lmp, name, n):
    """Per-atom 3-vector ``name`` of all ``n`` atoms, ordered by ID."""
    return np.array(lmp.gather_atoms(name, 1, 3)[:3 * n]).reshape(n, 3)


def energy_at(lmp, x):
    """Potential energy (not normalised) with the atoms at ``x``."""
    set_positions(lmp, x)
    lmp.command("run 0")
    return lmp.get_thermo("pe")


@pytest.mark.parametrize("spec", CLUSTERS, ids=lambda s: s["id"])
def test_force_is_minus_energy_gradient(make_lmp, spec):
    """``F = -dE/dx`` by central differences, every atom and direction."""
    cluster = make_cluster(spec)
    lmp = make_lmp()
    build(lmp, spec, cluster)
    x0, n, dim = cluster["x"], len(cluster["x"]), spec["dim"]
    assert lmp.get_natoms() == n

    energy_at(lmp, x0)
    network = lmp.numpy.extract_compute("pr", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)
    # every bond of the drawn configuration, none broken or pruned
    assert list(network[[0, 1, 3]]) == [cluster["bonds"], 0, cluster["bonds"]]
    assert np.array_equal(gather(lmp, "x", n), x0)
    f0 = gather(lmp, "f", n)

    grad = np.zeros((n, 3))
    for i in range(n):
        for k in range(dim):
            xp, xm = x0.copy(), x0.copy()
            xp[i, k] += H
            xm[i, k] -= H
            grad[i, k] = (energy_at(lmp, xp) - energy_at(lmp, xm)) / (2.0 * H)
    fd = -grad

    network = lmp.numpy.extract_compute("pr", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR)
    assert list(network[[0, 1, 3]]) == [cluster["bonds"], 0, cluster["bonds"]]
    if dim == 2:
        assert np.all(f0[:, 2] == 0.0)
    frms = math.sqrt(np.mean(f0[:, :dim] ** 2))
    err = np.abs(fd - f0)[:, :dim] / (np.abs(f0[:, :dim]) + frms)
    worst = np.unravel_index(np.argmax(err), err.shape)
    assert err.max() < RTOL, (
        f"atom {worst[0] + 1} component {worst[1]}: force {f0[worst]}, "
        f"-dE/dx {fd[worst]}, relative error {err.max():.3g} "
        f"({cluster['bonds']} bonds, {cluster['contacts']} contacts)")
