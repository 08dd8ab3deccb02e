"""A broken pair that leaves the neighbour list and comes back stays broken.

Bond states are looked up by atom ID when lists are rebuilt, so a pair that
is out of every list (beyond cutoff + skin) for many rebuilds, or whose
atoms migrate to another rank meanwhile, must come back unbonded: no
attraction for a < r < b, only the contact repulsion below a. A bonded
witness pair makes the same trips and must still be bonded.
"""

import numpy as np
import pytest

from ljbreak.potential import bond_force
from ljbreak_testlib import (THERMO_EXACT, all_thermo_rows, box_commands, by_id, contact_force,
                             fmt, global_vector, run_deck)

D, A, B = 1.0, 1.0, 1.1
SKIN = 0.3  # the pair is in the list while r < b + skin = 1.4
HALF_BOX = 4.0


def neighbour_pairs(lmp):
    """Atom-ID pairs in the lj/break neighbour list of a one-rank instance."""
    nall = lmp.extract_global("nlocal") + lmp.extract_global("nghost")
    tag = np.array(lmp.numpy.extract_atom("id", nelem=nall))
    nlist = lmp.numpy.get_neighlist(lmp.find_pair_neighlist("lj/break"))
    pairs = set()
    for k in range(len(nlist)):
        i, neighbours = nlist.get(k)
        pairs.update(frozenset((int(tag[i]), int(tag[j]))) for j in neighbours)
    return pairs


@pytest.mark.parametrize("dim,periodic", [pytest.param(2, True, id="2d-periodic"),
                                          pytest.param(3, False, id="3d-fixed")])
def test_broken_pair_out_of_the_list_and_back(make_lmp, dim, periodic):
    """Break 1-2, take atom 2 to 3.0 (out of the list for many rebuilds), bring it back.

    Atom 1 is not integrated; atom 2 and the witness pair 3-4 (bonded at 1.05)
    move by ``fix move`` along x with the same velocity, so the witness keeps
    its length. In the periodic box atom 2 crosses the periodic boundary on
    the way out and back.
    """
    y3 = 2.0
    x0 = 2.8 if periodic else -1.5  # periodic: atom 2 wraps through x = 4
    lmp = make_lmp()
    lmp.commands_string("\n".join([
        box_commands(dim, periodic, [-HALF_BOX] * 3, [HALF_BOX] * 3),
        f"create_atoms 1 single {fmt(x0, 0, 0)} units box",
        f"create_atoms 1 single {fmt(x0 + 1.0, 0, 0)} units box",
        f"create_atoms 1 single {fmt(x0, y3, 0)} units box",
        f"create_atoms 1 single {fmt(x0 + 1.05, y3, 0)} units box",
        "pair_style lj/break",
        f"pair_coeff 1 1 {D} {A} {B}",
        f"neighbor {SKIN} bin",
        "neigh_modify every 1 delay 0 check yes",
        "compute p all pair lj/break",
        "thermo_style custom step pe c_p[1] c_p[2]",
        THERMO_EXACT,
        "timestep 0.01",
        "group movers id 2 3 4",
    ]))
    lengths, flags = np.full(3, 2 * HALF_BOX), [periodic, periodic, periodic or dim == 2]

    def state():
        x, f = by_id(lmp, "x"), by_id(lmp, "f")
        d = x[1] - x[0]
        d -= np.where(flags, lengths * np.round(d / lengths), 0.0)
        return float(np.linalg.norm(d)), f, global_vector(lmp, "p")

    def witness_is_bonded(f):
        np.testing.assert_allclose(f[2], [-bond_force(1.05), 0, 0], rtol=1e-9, atol=1e-12)

    lmp.command("fix out movers move linear 1.0 0 0")
    builds = []
    for _ in range(20):  # 0.1 per chunk: 1.0 -> 3.0
        lmp.command("run 10")
        r, f, c = state()
        witness_is_bonded(f)
        if r > B:
            assert list(c[[0, 1, 3]]) == [1, 1, 2]
        if r > B + SKIN + 0.1:
            assert frozenset((1, 2)) not in neighbour_pairs(lmp)
            builds.append(lmp.extract_global("ntimestep"))
    assert r == pytest.approx(3.0, abs=1e-9)
    assert len(builds) >= 10  # the pair was out of the list for a long stretch

    lmp.command("unfix out")
    lmp.command("fix in movers move linear -1.0 0 0")
    seen = {"inside_b": 0, "contact": 0}
    r = 3.0
    while r > 0.9:  # back to 0.9, step by step once inside 1.2
        lmp.command("run 10" if r > 1.2 else "run 1")
        r, f, c = state()
        witness_is_bonded(f)
        assert list(c[[0, 1, 3]]) == [1, 1, 2], f"r={r}"
        if A <= r < B:
            seen["inside_b"] += 1
            assert frozenset((1, 2)) in neighbour_pairs(lmp)
            assert np.all(f[0] == 0.0), f"attraction at r={r}"
        elif r < A:
            seen["contact"] += 1
            np.testing.assert_allclose(f[0], [-float(contact_force(r)), 0, 0], rtol=1e-9,
                                       atol=1e-12)
    assert seen["inside_b"] >= 9 and seen["contact"] >= 9, seen


def migration_deck(dim, newton):
    """Two ranks split at x = 0; the broken pair and the witness both change ranks.

    Pair 1-2 straddles x = 0 (1.0 apart); atom 2 goes to x = 3.5 (the bond
    breaks on the way), then atom 1 crosses to rank 1 and approaches atom 2
    down to 0.95. Witness 3-4 (bonded at 1.05) goes from rank 0 to rank 1
    and back. Thermo every 5 steps gives the distance and the forces.
    """
    z = 0.5 if dim == 3 else 0.0
    atoms = [(-0.5, 0, z), (0.5, 0, z), (-2.5, 2.0, z), (-1.45, 2.0, z)]
    variables = [
        "variable r12 equal sqrt((x[2]-x[1])^2+(y[2]-y[1])^2+(z[2]-z[1])^2)",
        "variable x1 equal x[1]",
        "variable x2 equal x[2]",
        "variable x3 equal x[3]",
        "variable x4 equal x[4]",
    ] + [f"variable f{c}{k} equal f{c}[{k}]" for k in (1, 2, 3) for c in "xyz"]
    columns = " ".join(["v_r12 v_x1 v_x2 v_x3 v_x4"]
                       + [f"v_f{c}{k}" for k in (1, 2, 3) for c in "xyz"])
    return "\n".join([
        f"newton {newton}",
        "atom_modify map yes",
        "processors 2 1 1",
        box_commands(dim, False, [-HALF_BOX] * 3, [HALF_BOX] * 3),
        *[f"create_atoms 1 single {fmt(*p)} units box" for p in atoms],
        "pair_style lj/break",
        f"pair_coeff 1 1 {D} {A} {B}",
        f"neighbor {SKIN} bin",
        "neigh_modify every 1 delay 0 check yes",
        "compute p all pair lj/break",
        *variables,
        f"thermo_style custom step c_p[1] c_p[2] c_p[4] {columns}",
        THERMO_EXACT,
        "thermo 5",
        "timestep 0.01",
        "group two id 2",
        "group one id 1",
        "group witness id 3 4",
        # leg 1: atom 2 from 0.5 to 3.5, witness from rank 0 to rank 1 (x3: -2.5 -> 0.5)
        "fix m2 two move linear 1.0 0 0",
        "fix mw witness move linear 1.0 0 0",
        "run 300",
        "unfix m2",
        # leg 2: atom 1 from -0.5 to 2.55 (r12 from 4.0 to 0.95), witness back to rank 0
        "unfix mw",
        "fix m1 one move linear 1.0 0 0",
        "fix mw witness move linear -1.0 0 0",
        "run 305",
    ])



@pytest.mark.parametrize("dim,newton", [(2, "on"), (2, "off"), (3, "on")])
def test_broken_pair_migrates_and_meets_again(tmp_path, dim, newton):
    """Across ranks: broken on the rank boundary, apart on rank 1, together again on rank 1.

    With newton on, the break of a pair that spans two ranks is decided on
    one of them and must reach the other before the pair can meet again.
    """
    result = run_deck(tmp_path, migration_deck(dim, newton), nprocs=2)
    assert result.returncode == 0, result.output[-2000:]
    rows = all_thermo_rows(result.log)
    assert len(rows) == 61 + 62
    cut = B + SKIN
    far = [row for row in rows if row["v_r12"] > cut + 1.0]
    back = [row for row in rows if row["Step"] > 300 and row["v_r12"] < cut]
    # design: out of the list for a long time; back in the list with both atoms on rank 1
    assert len(far) >= 20 and len(back) >= 8
    assert all(row["v_x1"] > 0 and row["v_x2"] > 0 for row in back)
    # the witness went to rank 1 and came back to rank 0
    assert max(row["v_x3"] for row in rows) > 0 and rows[-1]["v_x3"] < 0

    for row in rows:
        step, r = row["Step"], row["v_r12"]
        if step <= 10:  # 1-2 breaks in step 11, at r = 1.11
            continue
        assert [row["c_p[1]"], row["c_p[2]"], row["c_p[4]"]] == [1, 1, 2], step
        # the witness bond pulls atom 3 towards atom 4 (+x) all the way
        assert row["v_fx3"] == pytest.approx(-bond_force(1.05), rel=1e-9), step
        assert row["v_fy3"] == 0 and row["v_fz3"] == 0
        if A <= r:
            assert (row["v_fx1"], row["v_fy1"], row["v_fz1"]) == (0, 0, 0), f"force at r={r}"
        else:
            assert row["v_fx1"] == pytest.approx(-float(contact_force(r)), rel=1e-9), step
            assert row["v_fx2"] == pytest.approx(float(contact_force(r)), rel=1e-9), step
    assert any(A <= row["v_r12"] < B for row in back) and any(row["v_r12"] < A for row in back)
