"""A bond breaks in the step where its length first exceeds b, and the counts are exact.

Two atoms: the step of the break is found from the trajectory (positions
extracted after each ``run 1``) and compared with the step at which the
compute's broken count changes. Rigid blocks: two lattice blocks are
separated by prescribed motion, so the bond lengths at every step follow
from the lattice geometry alone; the broken count must match them at every
step, on one rank and on two ranks whose boundary is the separation plane.
"""

import numpy as np
import pytest

from ljbreak.potential import bond_energy
from ljbreak_testlib import (THERMO_EXACT, box_commands, by_id, fcc_lattice, fmt, global_vector,
                             hex_lattice, minimum_image, pairs_within, run_deck, write_data)

D, A, B = 1.0, 1.0, 1.1
DT = 0.005
HALF_BOX = 4.0
DIRECTION = {2: np.array([0.8, 0.6, 0.0]), 3: np.array([2.0, 3.0, 6.0]) / 7.0}


def pair_distance(lmp, dim, periodic):
    """Distance of atoms 1 and 2 (minimum image) from the extracted positions."""
    x = by_id(lmp, "x")
    flags = [periodic, periodic, dim == 3 and periodic]
    d = minimum_image(x[1] - x[0], np.full(3, 2 * HALF_BOX), flags)
    return float(np.linalg.norm(d))


@pytest.mark.parametrize("shift", ["no", "yes"])
@pytest.mark.parametrize("motion", ["prescribed", "dynamic"])
@pytest.mark.parametrize("dim,periodic", [pytest.param(2, False, id="2d-fixed"),
                                          pytest.param(3, True, id="3d-periodic")])
def test_two_atoms_break_in_the_first_step_beyond_b(make_lmp, dim, periodic, motion, shift):
    """The broken count goes 0 -> 1 exactly in the first step with r > b.

    ``prescribed``: atom 2 moves at constant speed (``fix move``), atom 1 is
    not integrated, so no force acts on the motion and the step is also known
    in closed form. ``dynamic``: both atoms fly apart under NVE from r = a and
    are slowed by the bond until it breaks. The released energy is
    ``-(Pi(r) - offset)`` at the distance of the breaking step.
    """
    e = DIRECTION[dim]
    # in the periodic box the pair straddles the corner of the box
    centre = np.array([3.9, 3.9, 3.9 if dim == 3 else 0.0]) if periodic else np.zeros(3)
    r0 = 1.0 if motion == "dynamic" else 1.0017
    x1, x2 = centre - 0.5 * r0 * e, centre + 0.5 * r0 * e
    if periodic:
        x2 = np.where(x2 > HALF_BOX, x2 - 2 * HALF_BOX, x2)
    lmp = make_lmp()
    lmp.commands_string("\n".join([
        box_commands(dim, periodic, [-HALF_BOX] * 3, [HALF_BOX] * 3),
        f"create_atoms 1 single {fmt(*x1)} units box",
        f"create_atoms 1 single {fmt(*x2)} units box",
        "pair_style lj/break",
        f"pair_coeff 1 1 {D} {A} {B}",
        f"pair_modify shift {shift}",
        "neighbor 0.3 bin",
        "neigh_modify every 1 delay 0 check yes",
        "compute p all pair lj/break",
        "thermo_style custom step pe c_p[1] c_p[2]",
        THERMO_EXACT,
        f"timestep {DT}",
        "group one id 1",
        "group two id 2",
    ]))
    speed = 1.0
    if motion == "prescribed":
        lmp.command(f"fix mv two move linear {fmt(*(speed * e))}")
    else:
        # 1/2 mu v^2 = 0.5625 D exceeds the 0.19 D climb from a to b = 1.1
        lmp.command(f"velocity one set {fmt(*(-0.75 * e))} units box")
        lmp.command(f"velocity two set {fmt(*(0.75 * e))} units box")
        lmp.command("fix nve all nve")
    offset = bond_energy(B) if shift == "yes" else 0.0

    lmp.command("run 0")
    assert list(global_vector(lmp, "p")) == [1, 0, 0, 1]
    step_beyond_b = step_counted = None
    for step in range(1, 200):
        lmp.command("run 1")
        r = pair_distance(lmp, dim, periodic)
        c = global_vector(lmp, "p")
        assert abs(r - B) > 1e-12, "design: a step lands on b"
        if step_beyond_b is None and r > B:
            step_beyond_b, r_break = step, r
        if step_counted is None and c[1] > 0:
            step_counted = step
            assert list(c[[0, 1, 3]]) == [0, 1, 1]
            assert c[2] == pytest.approx(-(bond_energy(r) - offset), rel=1e-12, abs=1e-15)
        if step_beyond_b is not None and step > step_beyond_b + 5:
            break
    assert step_beyond_b is not None
    assert step_counted == step_beyond_b
    if motion == "prescribed":
        assert step_beyond_b == int(np.floor((B - r0) / (speed * DT))) + 1
    assert r_break - B < 2 * speed * DT


def block_geometry(case):
    """Two lattice blocks on either side of the plane ``y = 0`` (2D) or ``z = 0`` (3D).

    Returns
    -------
    dict
        ``x`` positions, ``upper`` mask, ``lo``/``hi`` box bounds, ``periodic``
        flags, ``dim``, ``crossing``: the number of bonds across the plane from
        the lattice's coordination (2 per atom of a hex row in the next row, 4
        per atom of an fcc (001) layer in the next layer, minus the missing end
        bond of an open row), ``procs``: the 2-rank grid cut at the plane.
    """
    if case.startswith("2d"):
        nx, ny = 12, 8
        x = hex_lattice(nx, ny)
        x[:, 1] -= 0.5 * (ny - 1) * np.sqrt(3.0) / 2.0  # rows at +-h/2, +-3h/2, ...
        upper = x[:, 1] > 0
        if case == "2d-periodic":
            lo, hi, periodic = [0, -8, -0.5], [nx, 8, 0.5], (True, False, True)
            crossing = 2 * nx
        else:
            lo, hi, periodic = [-4, -8, -0.5], [nx + 4, 8, 0.5], (False, False, True)
            crossing = 2 * nx - 1
        return dict(x=x, upper=upper, lo=lo, hi=hi, periodic=periodic, dim=2,
                    crossing=crossing, procs="1 2 1")
    n = 3
    x = fcc_lattice(n, n, 2)
    x[:, 2] -= 1.5 / np.sqrt(2.0)  # four (001) layers at +-s/2, +-3s/2
    side = n * np.sqrt(2.0)
    return dict(x=x, upper=x[:, 2] > 0, lo=[0, 0, -6], hi=[side, side, 6],
                periodic=(True, True, False), dim=3, crossing=4 * 2 * n * n, procs="1 1 2")


def expected_broken(geom, v_up, v_low, nsteps):
    """Broken bonds after each step 0..nsteps, from the rigid motion of the blocks.

    Also checks that no bond length comes within 1e-9 of b at any step, so
    that the expectation does not depend on round-off.
    """
    x0, lengths = geom["x"], np.subtract(geom["hi"], geom["lo"])
    bonds = pairs_within(x0, B, lengths, geom["periodic"])
    velocity = np.where(geom["upper"][:, None], v_up, v_low)
    first = np.full(len(bonds), np.inf)
    for n in range(nsteps + 1):
        x = x0 + velocity * (n * DT)
        d = minimum_image(x[bonds[:, 1]] - x[bonds[:, 0]], lengths, geom["periodic"])
        r = np.linalg.norm(d, axis=1)
        assert np.min(np.abs(r - B)) > 1e-9, "design: a bond length lands on b"
        first[(r > B) & np.isinf(first)] = n
    return len(bonds), np.array([np.count_nonzero(first <= n) for n in range(nsteps + 1)])


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("case", ["2d-periodic", "2d-fixed", "3d-periodic"])
def test_block_separation_counts_every_step(tmp_path, case, nprocs):
    """Separate two blocks obliquely: the bond families across the plane break in turn.

    The relative velocity has a component along the plane, so bonds leaning
    with it stretch faster than those leaning against it, and each family
    breaks in its own step. The compute's counts must equal the geometric
    expectation at every step, also on two ranks (newton on) where every
    crossing bond spans the rank boundary.
    """
    geom = block_geometry(case)
    dim = geom["dim"]
    v_rel = np.array([0.5, 1.0, 0.0]) if dim == 2 else np.array([0.4, 0.0, 1.0])
    v_up, v_low = 0.5 * v_rel, -0.5 * v_rel
    nsteps = 120
    nbonds, broken = expected_broken(geom, v_up, v_low, nsteps)
    # design: all crossing bonds break within the run, in more than one step
    assert broken[-1] == geom["crossing"] and broken[nsteps // 2] == geom["crossing"]
    assert len(set(broken)) >= 3

    types = np.where(geom["upper"], 2, 1)
    write_data(tmp_path / "blocks.data", geom["x"], geom["lo"], geom["hi"], types=types, ntypes=2)
    flags = " ".join("p" if p else "f" for p in geom["periodic"])
    body = "\n".join([
        "units lj",
        f"dimension {dim}",
        f"boundary {flags}",
        "atom_style atomic",
        f"processors {geom['procs']}" if nprocs > 1 else "",
        "read_data blocks.data",
        "pair_style lj/break",
        f"pair_coeff * * {D} {A} {B}",
        "neighbor 0.3 bin",
        "neigh_modify every 1 delay 0 check yes",
        "group up type 2",
        "group low type 1",
        f"fix mu up move linear {fmt(*v_up)}",
        f"fix ml low move linear {fmt(*v_low)}",
        "compute p all pair lj/break",
        "thermo_style custom step c_p[1] c_p[2] c_p[4]",
        THERMO_EXACT,
        "thermo 1",
        f"timestep {DT}",
        f"run {nsteps}",
    ])
    result = run_deck(tmp_path, body, nprocs=nprocs)
    assert result.returncode == 0, result.output[-2000:]
    rows = result.thermo()
    assert [row["Step"] for row in rows] == list(range(nsteps + 1))
    got = np.array([row["c_p[2]"] for row in rows])
    np.testing.assert_array_equal(got, broken)
    np.testing.assert_array_equal([row["c_p[1]"] for row in rows], nbonds - broken)
    assert all(row["c_p[4]"] == nbonds for row in rows)
