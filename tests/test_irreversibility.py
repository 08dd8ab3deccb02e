"""Bonds break for good: a broken pair never attracts again, and nothing re-bonds.
A pair the network left out (``form F``: one formed at F b <= r < b) never attracts either.

Motion is prescribed with ``fix move`` where the test needs an exactly known
path, so that forces can be compared with the model formulas at each step.
"""

from itertools import combinations

import numpy as np
import pytest

from ljbreak.potential import B_OVER_A, bond_energy, bond_force
from ljbreak_testlib import (THERMO_EXACT, box_commands, by_id, contact_energy, contact_force, fmt,
                             global_vector, hex_lattice, minimum_image, pairs_within)

D, A, B = 1.0, 1.0, 1.1
HALF_BOX = 4.0  # box [-4, 4]: longer than 2 b in every periodic direction

# Unit directions with exact rational components, so that the pair is not axis-aligned.
DIRECTION = {2: np.array([0.8, 0.6, 0.0]), 3: np.array([2.0, 3.0, 6.0]) / 7.0}

GEOMETRIES = [
    pytest.param(2, False, id="2d-fixed"),
    pytest.param(2, True, id="2d-periodic"),
    pytest.param(3, False, id="3d-fixed"),
    pytest.param(3, True, id="3d-periodic"),
]


def two_atom_system(make_lmp, dim, periodic, newton, r0):
    """Two bonded atoms ``r0`` apart; atom 1 has no integrator, so it stays put.

    In periodic boxes atom 1 sits near the upper corner, so that atom 2 lies
    across the periodic boundaries and the pair is computed through ghosts.

    Returns
    -------
    lammps.lammps
        Instance with compute ``p`` (``pair lj/break``) defined.
    """
    lo, hi = [-HALF_BOX] * 3, [HALF_BOX] * 3
    x1 = np.array([3.8, 3.7, 3.5 if dim == 3 else 0.0]) if periodic else np.zeros(3)
    x2 = x1 + r0 * DIRECTION[dim]
    lengths = np.full(3, 2 * HALF_BOX)
    x2 = np.where(np.abs(x2) > HALF_BOX, x2 - lengths * np.sign(x2), x2) if periodic else x2
    lmp = make_lmp()
    lmp.commands_string("\n".join([
        f"newton {newton}",
        box_commands(dim, periodic, lo, hi),
        f"create_atoms 1 single {fmt(*x1)} units box",
        f"create_atoms 1 single {fmt(*x2)} units box",
        "pair_style lj/break",
        f"pair_coeff 1 1 {D} {A} {B}",
        "neighbor 0.3 bin",
        "neigh_modify every 1 delay 0 check yes",
        "compute p all pair lj/break",
        "thermo_style custom step pe c_p[1] c_p[2]",
        THERMO_EXACT,
        "timestep 0.005",
        "group mover id 2",
    ]))
    return lmp


def pair_state(lmp, dim, periodic):
    """Distance, unit vector 1->2, force on atom 1, compute vector and pe after a step."""
    x = by_id(lmp, "x")
    lengths = np.full(3, 2 * HALF_BOX)
    d = minimum_image(x[1] - x[0], lengths, [periodic, periodic, periodic and dim == 3])
    r = np.linalg.norm(d)
    return r, d / r, by_id(lmp, "f")[0], global_vector(lmp, "p"), lmp.get_thermo("pe")


@pytest.mark.parametrize("newton", ["on", "off"])
@pytest.mark.parametrize("dim,periodic", GEOMETRIES)
def test_pair_breaks_once_and_never_attracts_again(make_lmp, dim, periodic, newton):
    """Pull a bonded pair past b, push it back to below a.

    Out: bonded force and energy up to b, one break in the first step beyond
    b. In: zero force and energy for a < r < b, where the bond attracted;
    contact repulsion ``Pi + D`` below a. The counts stay (0 intact, 1 broken).
    """
    lmp = two_atom_system(make_lmp, dim, periodic, newton, r0=1.0021)
    speed = 1.0  # 0.005 per step
    u = speed * DIRECTION[dim]
    lmp.command(f"fix out mover move linear {fmt(*u)}")
    seen = {"bonded": 0, "broken": 0, "free_inside_b": 0, "contact": 0}
    r_break = None
    while True:
        lmp.command("run 1")
        r, e, f1, c, pe = pair_state(lmp, dim, periodic)
        if r <= B:
            seen["bonded"] += 1
            assert list(c[[0, 1, 3]]) == [1, 0, 1], f"r={r}"
            np.testing.assert_allclose(f1, -bond_force(r) * e, rtol=1e-11, atol=1e-13)
            assert pe == pytest.approx(bond_energy(r), rel=1e-12)
        else:
            if r_break is None:
                r_break = r  # the distance at which the bond broke
            seen["broken"] += 1
            assert list(c[[0, 1, 3]]) == [0, 1, 1], f"r={r}"
            assert c[2] == pytest.approx(-bond_energy(r_break), rel=1e-12)
            assert np.all(f1 == 0.0) and pe == 0.0
        if r > 1.25:
            break
    assert r_break is not None and r_break - B < speed * 0.005 + 1e-12

    lmp.command("unfix out")
    lmp.command(f"fix in mover move linear {fmt(*-u)}")
    while True:
        lmp.command("run 1")
        r, e, f1, c, pe = pair_state(lmp, dim, periodic)
        assert list(c[[0, 1, 3]]) == [0, 1, 1], f"r={r}"
        assert c[2] == pytest.approx(-bond_energy(r_break), rel=1e-12)
        if r >= A:
            # where the bond pulled with up to 2.7 D/a there is nothing now
            if r < B:
                seen["free_inside_b"] += 1
            assert np.all(f1 == 0.0) and pe == 0.0, f"attraction at r={r}"
        else:
            seen["contact"] += 1
            np.testing.assert_allclose(f1, -contact_force(r) * e, rtol=1e-11, atol=1e-13)
            assert f1 @ e < 0  # repulsion pushes atom 1 away from atom 2
            assert pe == pytest.approx(float(contact_energy(r)), rel=1e-11, abs=1e-14)
        if r < 0.92:
            break
    # the path sampled every regime several times
    assert min(seen.values()) >= 5, seen


def chain_system(make_lmp, dim, periodic, n, b_weak):
    """Chain of ``n`` atoms at spacing a along x: atom 1 held, atom n pulled, damped interior.

    The two halves have types 1 and 2; the one 1-2 bond in the middle breaks at
    ``b_weak``, the others at the default b. Without the weak link every bond
    is near b when the first breaks (b is where the bond force peaks), and the
    unloading wave arrives too late to save the ones near the held end.
    """
    lo = [-2.0, -3.0, -3.0]
    hi = [n + 6.0, 3.0, 3.0]  # room for the pull; periodic length > chain + 2 cutoffs
    lines = [box_commands(dim, periodic, lo, hi, ntypes=2)]
    lines += [f"create_atoms {1 if k < n // 2 else 2} single {fmt(k * A)} 0 0 units box"
              for k in range(n)]
    lines += [
        "pair_style lj/break",
        f"pair_coeff * * {D} {A} gamma 2.0",  # default b = a (13/7)^(1/6)
        f"pair_coeff 1 2 {D} {A} {b_weak} gamma 2.0",
        "comm_modify vel yes",
        "neighbor 0.3 bin",
        "neigh_modify every 1 delay 0 check yes",
        "group held id 1",
        f"group pulled id {n}",
        f"group inner id 2:{n - 1}",
        "fix nve inner nve",
        "fix 2d all enforce2d" if dim == 2 else "",
        "compute p all pair lj/break",
        "thermo_style custom step pe c_p[1] c_p[2]",
        THERMO_EXACT,
        "timestep 0.005",
    ]
    lmp = make_lmp()
    lmp.commands_string("\n".join(lines))
    return lmp


@pytest.mark.parametrize("dim,periodic", [GEOMETRIES[0], GEOMETRIES[3]])
def test_chain_breaks_once_and_does_not_rebond(make_lmp, dim, periodic):
    """Pull a chain of N atoms: exactly one bond breaks; closing the gap re-bonds nothing.

    The pulled end then travels back 0.5 past its start, so the two pieces
    are pressed together: the broken pair ends up in contact (r < a < b) and
    the counts stay N-2 intact, 1 broken.
    """
    n, b_weak = 10, 1.05
    lmp = chain_system(make_lmp, dim, periodic, n, b_weak)
    speed, chunk, dt = 0.1, 100, 0.005
    lmp.command(f"fix pull pulled move linear {speed} 0 0")
    lmp.command("run 0")
    c = global_vector(lmp, "p")
    assert list(c) == [n - 1, 0, 0, n - 1]  # nearest neighbours only: 2a > b

    travelled = 0.0
    while global_vector(lmp, "p")[1] == 0:
        lmp.command(f"run {chunk}")
        travelled += speed * chunk * dt
        assert travelled < 3.0, "the chain did not break"
    # the break relieves the tension: pulling further breaks nothing more
    for _ in range(5):
        lmp.command(f"run {chunk}")
        travelled += speed * chunk * dt
        c = global_vector(lmp, "p")
        assert list(c[[0, 1, 3]]) == [n - 2, 1, n - 1]

    # the weak link is the one that broke; the others are still within b
    gaps = np.diff(by_id(lmp, "x")[:, 0])
    broken = n // 2 - 1
    assert gaps[broken] > b_weak
    assert np.all(np.delete(gaps, broken) < B_OVER_A * A)

    lmp.command("unfix pull")
    lmp.command(f"fix push pulled move linear {-speed} 0 0")
    steps_back = int(round((travelled + 0.5) / (speed * dt)))
    closest = np.inf
    for _ in range(steps_back // chunk):
        lmp.command(f"run {chunk}")
        c = global_vector(lmp, "p")
        assert list(c[[0, 1, 3]]) == [n - 2, 1, n - 1], "a bond re-formed"
        x = by_id(lmp, "x")[:, 0]
        closest = min(closest, x[broken + 1] - x[broken])
    # the broken pair came well inside b, into contact
    assert closest < A


# --- the network's formation: pair_style lj/break form F ---------------------

def formation_positions(r_lone):
    """A 2D triangular patch of 16 atoms (spacing 1.03 a), each moved at random by up to
    0.05 a along x and y, so that nearest-neighbour distances spread over 0.96 to 1.11 a,
    and a lone pair ``r_lone`` apart (along DIRECTION[2]), farther than b from the patch."""
    rng = np.random.default_rng(20250101)
    patch = hex_lattice(4, 4, spacing=1.03) + [-3.0, -3.0, 0.0]
    patch[:, :2] += rng.uniform(-0.05, 0.05, (len(patch), 2))
    lone = np.array([[1.5, 1.5, 0.0], [1.5, 1.5, 0.0] + r_lone * DIRECTION[2]])
    return np.vstack([patch, lone])


def formed_network(make_lmp, x, style):
    """Forces by atom ID, compute pair lj/break's vector and pe after ``run 0`` with the
    atoms ``x`` and ``pair_style {style}``, where the network forms."""
    lmp = make_lmp()
    lmp.commands_string("\n".join([
        box_commands(2, False, [-HALF_BOX] * 3, [HALF_BOX] * 3),
        *[f"create_atoms 1 single {fmt(*xi)} units box" for xi in x],
        f"pair_style {style}",
        f"pair_coeff 1 1 {D} {A} {B}",
        "compute p all pair lj/break",
        "thermo_style custom step pe c_p[1] c_p[4]",
        THERMO_EXACT,
        "run 0",
    ]))
    return by_id(lmp, "f"), global_vector(lmp, "p"), lmp.get_thermo("pe")


def model_forces(x, bonded):
    """Forces and energy of the model when exactly the pairs in ``bonded`` are bonds
    (Pi up to b) and every other pair is a contact (repulsion below a)."""
    f, pe = np.zeros_like(x), 0.0
    for i, j in combinations(range(len(x)), 2):
        d = x[i] - x[j]
        r = np.linalg.norm(d)
        if (i, j) in bonded and r <= B:
            fr, e = bond_force(r), bond_energy(r)
        elif r < A:
            fr, e = float(contact_force(r)), float(contact_energy(r))
        else:
            continue
        f[i] += fr * d / r
        f[j] -= fr * d / r
        pe += e
    return f, pe


@pytest.mark.parametrize("form", [0.95, 0.98])
def test_form_bonds_only_pairs_closer_than_form_b(make_lmp, form):
    """``form F``: the network is the pairs closer than F b, counted here from the positions;
    the pairs at F b <= r < b are contacts, and the lone pair between F b and b (and beyond
    a) feels nothing at all, where a bond would pull with about 2.6 D/a."""
    r_lone = 0.5 * (form * B + B)
    x = formation_positions(r_lone)
    bonded = {tuple(p) for p in pairs_within(x, form * B)}
    left_out = {tuple(p) for p in pairs_within(x, B)} - bonded
    # design: the patch has pairs on both sides of F b, and left-out pairs beyond a
    assert len(bonded) >= 20 and len(left_out) >= 4
    assert sum(np.linalg.norm(x[i] - x[j]) > A for i, j in left_out) >= 3

    f, c, pe = formed_network(make_lmp, x, f"lj/break form {form}")
    assert list(c[[0, 3]]) == [len(bonded), len(bonded)]
    expected, pe_expected = model_forces(x, bonded)
    np.testing.assert_allclose(f, expected, rtol=1e-11, atol=1e-12)
    assert pe == pytest.approx(pe_expected, rel=1e-12)
    assert np.all(f[-2:] == 0.0), f"the lone pair at r = {r_lone} is attracted"


def test_form_1_is_the_default_network(make_lmp):
    """``form 1`` and no keyword form the same network, every pair closer than b (the lone
    pair too, at b - 1e-9), to the last bit of the forces."""
    x = formation_positions(B - 1e-9)
    bonded = {tuple(p) for p in pairs_within(x, B)}
    default = formed_network(make_lmp, x, "lj/break")
    explicit = formed_network(make_lmp, x, "lj/break form 1")
    for run in (default, explicit):
        assert list(run[1][[0, 3]]) == [len(bonded), len(bonded)]
    assert np.array_equal(default[0], explicit[0]) and default[2] == explicit[2]
    expected, _ = model_forces(x, bonded)
    np.testing.assert_allclose(default[0], expected, rtol=1e-11, atol=1e-12)
    assert np.all(default[0][-1] @ DIRECTION[2] < 0)  # the lone bond pulls atom 18 back
