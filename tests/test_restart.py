"""write_restart/read_restart keeps the bond network: a restart continues the run.

Each deck runs in its own ``lmp`` process, so ``read_restart`` always starts
from a fresh LAMMPS (the load line that ``run_deck`` prepends registers the
plugin before it).
"""

import numpy as np
import pytest

from ljbreak_testlib import (THERMO_EXACT, all_thermo_rows, bond_energy, bond_force, box_commands,
                             fmt, pairs_within, read_dump, run_deck, tension_commands,
                             tension_specimen, write_data)

N_BEFORE, N_AFTER = 1600, 1400  # the crack starts before step 1600 and grows after it
PULL = 0.05
HALF_BOX = 4.0  # the small-system tests' box: [-4, 4] in each direction
THERMO_EVERY = 20
# unwrapped coordinates: the 3D bar is periodic across
DUMP = "write_dump all custom {} id xu yu zu vx vy vz modify sort id format float %.17g"

# The continued run need not be bitwise the uninterrupted one: read_restart
# hands the atoms out in file order and the setup after it sorts and
# re-neighbours them, so pair forces are summed in another order (a plain
# "run N; run M" in one process re-neighbours too). Measured, against
# "run N+M" (gamma = 0): at most 7e-14 (2D strip) and 8e-12 (3D bar) in
# positions, 1e-12 and 2.5e-11 in velocities, on 1 and 2 ranks and both
# builds; against "run N; run M" (gamma > 0): bitwise equal. 1e-9 leaves a
# margin of 40 and stays far below the ~1e-5 that one break decided in
# another step would cause.
STATE_TOL = 1e-9


def tension_deck(spec, nprocs, runs, gamma, restart_in=None, restart_out=None, dump="final.dump"):
    """Deck of a tension run: from ``specimen.data``, or continued from ``restart_in``.

    ``runs`` is the list of ``run`` lengths, one after the other;
    ``restart_out`` is written after the first.

    After ``read_restart`` the pair style, its coefficients and the network
    come from the file; fixes and computes are defined again (fix move picks
    up its state from the file by ID), the velocity ramp is not.
    """
    grid = ("2 1 1" if spec["dim"] == 2 else "1 1 2") if nprocs > 1 else None
    head = [
        "units lj",
        f"dimension {spec['dim']}",
        f"boundary {spec['boundary']}",
        "atom_style atomic",
        f"processors {grid}" if grid else "",
    ]
    if restart_in:
        head += [f"read_restart {restart_in}"]
    else:
        head += ["read_data specimen.data", "pair_style lj/break",
                 f"pair_coeff * * 1.0 1.0 gamma {gamma}"]
    return "\n".join(head + [
        tension_commands(spec, PULL, gamma, ramp=restart_in is None),
        "compute p all pair lj/break",
        "thermo_style custom step pe c_p[1] c_p[2] c_p[3] c_p[4]",
        THERMO_EXACT,
        f"thermo {THERMO_EVERY}",
        "timestep 0.005",
        f"run {runs[0]}",
        f"write_restart {restart_out}" if restart_out else "",
        *[f"run {steps}" for steps in runs[1:]],
        DUMP.format(dump),
    ])


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("case,gamma", [("2d-strip", 0.0), ("2d-strip", 0.5), ("3d-bar", 0.0)])
def test_restart_continues_exactly(tmp_path, case, gamma, nprocs):
    """``run N; write_restart`` + (new process) ``read_restart; run M`` continues the run.

    Without damping the reference is ``run N+M``. With damping it is
    ``run N; write_restart; run M`` in one process: the setup of any run
    evaluates the damping force with the on-step velocities v(t), where the
    step it replaces used v(t - dt/2), so even a split run differs from
    ``run N+M`` (by ~1e-6 here; LAMMPS does this for every velocity-dependent
    pair style, see the report). Compared: intact/broken/formed counts at
    every thermo step after the restart (exact), released energy and pe
    (round-off), final positions and velocities (STATE_TOL).
    """
    spec = tension_specimen(case)
    write_data(tmp_path / "specimen.data", spec["x"], spec["lo"], spec["hi"], types=spec["types"],
               ntypes=3)

    def run(name, runs, **kw):
        result = run_deck(tmp_path, tension_deck(spec, nprocs, runs, gamma, **kw), nprocs=nprocs,
                          name=name)
        assert result.returncode == 0, result.output[-2000:]
        return result

    if gamma == 0:
        ref = run("in.ref", [N_BEFORE + N_AFTER], dump="ref.dump")
        first = run("in.first", [N_BEFORE], restart_out="state.restart", dump="first.dump")
    else:
        # write_restart between the runs does not change them (the run after it sets up anyway)
        ref = first = run("in.ref", [N_BEFORE, N_AFTER], restart_out="state.restart",
                          dump="ref.dump")
    second = run("in.second", [N_AFTER], restart_in="state.restart")

    ref_rows = {int(row["Step"]): row for row in all_thermo_rows(ref.log)}
    rows = second.thermo()
    steps = range(N_BEFORE, N_BEFORE + N_AFTER + 1, THERMO_EVERY)
    assert [row["Step"] for row in rows] == list(steps)
    # design: bonds break both before and after the restart
    assert 0 < ref_rows[N_BEFORE]["c_p[2]"] < ref_rows[N_BEFORE + N_AFTER]["c_p[2]"]
    at_write = all_thermo_rows(first.log)[N_BEFORE // THERMO_EVERY]
    assert at_write["Step"] == N_BEFORE and at_write["c_p[2]"] == ref_rows[N_BEFORE]["c_p[2]"]
    for row in rows:
        want = ref_rows[int(row["Step"])]
        for column in ("c_p[1]", "c_p[2]", "c_p[4]"):
            assert row[column] == want[column], (row["Step"], column)
        assert row["c_p[3]"] == pytest.approx(want["c_p[3]"], rel=1e-10, abs=1e-12)
        assert row["PotEng"] == pytest.approx(want["PotEng"], rel=1e-10, abs=1e-12)

    got, want = read_dump(tmp_path / "final.dump"), read_dump(tmp_path / "ref.dump")
    np.testing.assert_array_equal(got["id"], want["id"])
    for column in ("xu", "yu", "zu", "vx", "vy", "vz"):
        spread = np.max(np.abs(got[column] - want[column]))
        assert spread < STATE_TOL, f"{column}: max difference {spread:.3g}"



def probe_positions(dim):
    """Five atoms: 1-2 and 3-4 bonded pairs across x = 0 (the 2-rank boundary), 5 unbonded.

    No atom is integrated: only the ``fix move`` ones move.

    Returns
    -------
    numpy.ndarray
        ``(5, 3)`` positions: pair 1-2 at y = -1.5, 1.0 apart; pair 3-4 at
        y = 1.5, 1.05 apart (stretched: it pulls); atom 5 1.5 from atom 4
        along x.
    """
    z = 0.7 if dim == 3 else 0.0
    return np.array([[-0.5, -1.5, z], [0.5, -1.5, z],
                     [-0.5, 1.5, z], [0.55, 1.5, z], [2.05, 1.5, z]])


def probe_deck(dim, periodic, nprocs, stage):
    """Deck for one stage of the no-re-bonding test.

    ``before``: atom 2 is pulled from 1.0 to 1.3 from atom 1 (the bond breaks),
    then the state is written. ``after``: from the restart, atom 2 comes back
    to 1.05 (a < r < b) and atom 5 to 1.05 from atom 4; then ``pair_style``
    is issued again and ``run 0`` forms the new network.
    """
    flag = "p" if periodic else "f"
    boundary = f"{flag} {flag} p" if dim == 2 else f"{flag} {flag} {flag}"
    # before the box exists: kept by read_restart too
    common = ["atom_modify map yes", "processors 2 1 1" if nprocs > 1 else ""]  # map: fx[k]
    tail = [
        "neighbor 0.3 bin",
        "neigh_modify every 1 delay 0 check yes",
        "group two id 2",
        "group five id 5",
        "compute p all pair lj/break",
        *[f"variable fx{k} equal fx[{k}]" for k in range(1, 6)],
        "thermo_style custom step pe c_p[1] c_p[2] c_p[3] c_p[4] "
        + " ".join(f"v_fx{k}" for k in range(1, 6)),
        THERMO_EXACT,
        "timestep 0.01",
    ]
    if stage == "before":
        return "\n".join(common + [
            box_commands(dim, periodic, [-HALF_BOX] * 3, [HALF_BOX] * 3),
            *[f"create_atoms 1 single {fmt(*p)} units box" for p in probe_positions(dim)],
            "pair_style lj/break",
            "pair_coeff 1 1 1.0 1.0 1.1",
            *tail,
            "fix out two move linear 1.0 0 0",
            "run 30",  # 1.0 -> 1.3
            "write_restart probe.restart",
        ])
    return "\n".join(common + [
        "units lj",
        f"dimension {dim}",
        f"boundary {boundary}",
        "atom_style atomic",
        "read_restart probe.restart",
        *tail,
        "fix in two move linear -1.0 0 0",
        "fix near five move linear -1.0 0 0",
        "run 25",  # 1-2: 1.3 -> 1.05; 4-5: 1.5 -> 1.25
        "unfix in",
        "run 20",  # 4-5: 1.25 -> 1.05; 1-2 stays at 1.05
        "unfix near",
        "write_dump all custom close.dump id x y z modify sort id format float %.17g",
        "pair_style lj/break",
        "pair_coeff 1 1 1.0 1.0 1.1",
        "run 0",
    ])


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("dim,periodic", [pytest.param(2, False, id="2d-fixed"),
                                          pytest.param(3, True, id="3d-periodic")])
def test_no_bonding_after_read_restart_until_pair_style_is_reissued(tmp_path, dim, periodic,
                                                                    nprocs):
    """After read_restart, pairs that come within b stay unbonded; a new pair_style bonds afresh.

    The broken pair 1-2 and the never-bonded pair 4-5 are brought to 1.05
    (a < r < b = 1.1): no force between them, counts (1 intact, 1 broken,
    2 formed) as before the restart, and the restored bond 3-4 (at 1.05)
    still pulls.
    Issuing ``pair_style lj/break`` again forms a new network of every pair
    within b of the dumped positions, with nothing broken.
    """
    before = run_deck(tmp_path, probe_deck(dim, periodic, nprocs, "before"), nprocs=nprocs,
                      name="in.before")
    assert before.returncode == 0, before.output[-2000:]
    last = before.thermo()[-1]
    assert [last[f"c_p[{k}]"] for k in (1, 2, 4)] == [1, 1, 2]

    after = run_deck(tmp_path, probe_deck(dim, periodic, nprocs, "after"), nprocs=nprocs,
                     name="in.after")
    assert after.returncode == 0, after.output[-2000:]
    rows = all_thermo_rows(after.log)
    continued, fresh = rows[:-1], rows[-1]  # the last row is the run 0 after pair_style
    assert len(continued) == 4  # first and last rows of the two runs after read_restart
    for row in continued:
        assert [row[f"c_p[{k}]"] for k in (1, 2, 4)] == [1, 1, 2], row
    close = continued[-1]
    # 1-2 and 4-5 at 1.05, where a bond would pull with |f| = 2.2 D/a: nothing
    assert close["v_fx1"] == 0.0 and close["v_fx2"] == 0.0 and close["v_fx5"] == 0.0
    # the restored bond 3-4 at 1.05 still pulls its atoms together
    assert close["v_fx3"] == pytest.approx(-bond_force(1.05), rel=1e-9)
    assert close["v_fx4"] == pytest.approx(bond_force(1.05), rel=1e-9)

    x = read_dump(tmp_path / "close.dump")
    pos = np.column_stack([x["x"], x["y"], x["z"]])
    assert np.linalg.norm(pos[1] - pos[0]) == pytest.approx(1.05, abs=1e-12)
    assert np.linalg.norm(pos[4] - pos[3]) == pytest.approx(1.05, abs=1e-12)
    lengths = np.full(3, 2 * HALF_BOX)
    flags = [periodic, periodic, dim == 2 or periodic]
    within_b = len(pairs_within(pos, 1.1, lengths, flags))
    assert within_b == 3

    assert [fresh[f"c_p[{k}]"] for k in (1, 2, 3, 4)] == [within_b, 0, 0, within_b]
    # the new bonds 1-2 and 4-5 attract at 1.05: f(1.05) < 0 pulls atom 1 towards +x
    assert fresh["v_fx1"] == pytest.approx(-bond_force(1.05), rel=1e-9)
    assert fresh["v_fx5"] == pytest.approx(bond_force(1.05), rel=1e-9)


def break_at_write_decks(geometry, how):
    """Decks: a bond breaks in step 11, and the restart file is written in step 11.

    ``geometry``: ``periodic`` (one rank; the pair straddles the periodic x
    boundary, so it is computed through a ghost image) or ``ranks`` (two
    ranks; the pair straddles the rank boundary x = 0). ``how``:
    ``write_restart`` after ``run 11``, or the ``restart 11`` command, which
    writes during the run. Atom 2 moves along +x: the distance is
    1.0895 + 0.001 n, 1.0995 after step 10 and 1.1005 > b after step 11. The
    second deck reads the file and brings atom 2 back to 1.0495 (a < r < b).
    """
    periodic = geometry == "periodic"
    x1 = np.array([3.5, 0.0, 0.0]) if periodic else np.array([-0.5, 0.0, 0.0])
    x2 = x1 + [1.0895 - (8.0 if periodic else 0.0), 0, 0]  # periodic: the image across x = 4
    head = ["atom_modify map yes", "" if periodic else "processors 2 1 1"]
    tail = [
        "neighbor 0.3 bin",
        "neigh_modify every 1 delay 0 check yes",
        "compute p all pair lj/break",
        "variable fx1 equal fx[1]",
        "thermo_style custom step c_p[1] c_p[2] c_p[3] c_p[4] v_fx1",
        THERMO_EXACT,
        "thermo 1",
        "timestep 0.001",
    ]
    first = head + [
        box_commands(2, periodic, [-HALF_BOX] * 3, [HALF_BOX] * 3),
        f"create_atoms 1 single {fmt(*x1)} units box",
        f"create_atoms 1 single {fmt(*x2)} units box",
        "pair_style lj/break",
        "pair_coeff 1 1 1.0 1.0 1.1",
        *tail,
        "group two id 2",
        "fix out two move linear 1.0 0 0",
        "restart 11 state.*.restart" if how == "restart" else "",
        "run 11",
        "write_restart state.11.restart" if how == "write_restart" else "",
    ]
    second = head + [
        "units lj",
        "dimension 2",
        f"boundary {'p p p' if periodic else 'f f p'}",
        "atom_style atomic",
        "read_restart state.11.restart",
        *tail,
        "fix in two move linear -1.0 0 0",
        "run 51",
    ]
    return "\n".join(first), "\n".join(second)


@pytest.mark.parametrize("how", ["write_restart", "restart"])
@pytest.mark.parametrize("geometry,nprocs", [("periodic", 1), ("ranks", 2)])
def test_break_in_the_step_a_restart_is_written(tmp_path, geometry, nprocs, how):
    """A break decided through a ghost in the very step a restart file is written is kept.

    With newton on, the rank that computes the pair queues the break for the
    owner of the other atom until the next reneighbouring. The restart file
    must hold the bond as broken on both atoms: after read_restart the
    counts are 0 intact, 1 broken, 1 formed, the full released energy
    -Pi(1.1005), and the pair brought back inside b does not attract.
    """
    first, second = break_at_write_decks(geometry, how)
    out = run_deck(tmp_path, first, nprocs=nprocs, name="in.first")
    assert out.returncode == 0, out.output[-2000:]
    rows = out.thermo()
    assert [r["c_p[2]"] for r in rows] == [0] * 11 + [1]  # design: the break is in step 11
    released = -bond_energy(1.1005)
    assert rows[-1]["c_p[3]"] == pytest.approx(released, rel=1e-9)

    back = run_deck(tmp_path, second, nprocs=nprocs, name="in.second")
    assert back.returncode == 0, back.output[-2000:]
    rows = back.thermo()
    assert len(rows) == 52
    for row in rows:
        assert [row[f"c_p[{k}]"] for k in (1, 2, 4)] == [0, 1, 1], row
        assert row["c_p[3]"] == pytest.approx(released, rel=1e-9)
    # at 1.0495 a bond would pull with |f| = 2.1 D/a
    assert all(row["v_fx1"] == 0.0 for row in rows)
