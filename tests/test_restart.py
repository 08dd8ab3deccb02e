"""write_restart/read_restart keeps the bond network: behaviour around a restart.

That a restart continues a run (energies, forces, virial, network, on 1 and 2 ranks, with
and without damping) is checked for every force-style case by ``test_force_styles.py``.
Here: no bonding after ``read_restart`` until ``pair_style`` is issued again, a break
decided in the very step a restart file is written, and ``form`` kept by a restart (and an
older file, from before the keyword, read as ``form 1``). The decks come from
``force_styles.deck`` (the atoms are listed cases); each runs in its own ``lmp`` process,
so ``read_restart`` always starts from a fresh LAMMPS (the load line that ``run_deck``
prepends registers the plugin before it).
"""

import numpy as np
import pytest

from force_styles import deck
from ljbreak.potential import bond_energy, bond_force
from ljbreak_testlib import all_thermo_rows, pairs_within, pre_form_restart, read_dump, run_deck

HALF_BOX = 4.0  # the tests' box: [-4, 4] in each direction


def listed_case(dim, periodic, positions, timestep):
    """A force-style case of listed atoms in the tests' box: one type, D = a = 1, b = 1.1."""
    box = [[-HALF_BOX, HALF_BOX]] * 2 + [[-HALF_BOX, HALF_BOX] if dim == 3 else [-0.5, 0.5]]
    return dict(dimension=dim, boundary="p" if periodic else "f", box=box,
                positions=np.asarray(positions, float).tolist(), types=[[1.0, 1.0, 1.1]],
                timestep=timestep)


def listed_head(tmp_path, case, nprocs, names, source="case.data", thermo=0):
    """:func:`force_styles.deck.head` of a listed case that integrates nothing: only
    ``fix move`` moves atoms; thermo (every ``thermo`` steps, 0: first and last) shows
    ``fx`` of the atoms in ``names`` (IDs)."""
    if source == "case.data":
        deck.write_system(case, tmp_path / "case.data")
    return deck.head(case, source=source, processors="2 1 1" if nprocs > 1 else None,
                     atom_map="yes", integrate=False, thermo=thermo,
                     variables=[f"variable fx{k} equal fx[{k}]" for k in names],
                     columns=[f"v_fx{k}" for k in names])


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


def probe_deck(tmp_path, dim, periodic, nprocs, stage):
    """Deck for one stage of the no-re-bonding test.

    ``before``: atom 2 is pulled from 1.0 to 1.3 from atom 1 (the bond breaks),
    then the state is written. ``after``: from the restart, atom 2 comes back
    to 1.05 (a < r < b) and atom 5 to 1.05 from atom 4; then ``pair_style``
    is issued again and ``run 0`` forms the new network.
    """
    case = listed_case(dim, periodic, probe_positions(dim), 0.01)
    groups = ["group two id 2", "group five id 5"]
    if stage == "before":
        return "\n".join(listed_head(tmp_path, case, nprocs, range(1, 6)) + groups + [
            "fix out two move linear 1.0 0 0",
            "run 30",  # 1.0 -> 1.3
            "write_restart probe.restart",
        ])
    return "\n".join(listed_head(tmp_path, case, nprocs, range(1, 6), "probe.restart") + groups + [
        "fix in two move linear -1.0 0 0",
        "fix near five move linear -1.0 0 0",
        "run 25",  # 1-2: 1.3 -> 1.05; 4-5: 1.5 -> 1.25
        "unfix in",
        "run 20",  # 4-5: 1.25 -> 1.05; 1-2 stays at 1.05
        "unfix near",
        "write_dump all custom close.dump id x y z modify sort id format float %.17g",
        *deck.pair_lines(case),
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
    before = run_deck(tmp_path, probe_deck(tmp_path, dim, periodic, nprocs, "before"),
                      nprocs=nprocs, name="in.before")
    assert before.returncode == 0, before.output[-2000:]
    last = before.thermo()[-1]
    assert [last[f"c_pr[{k}]"] for k in (1, 2, 4)] == [1, 1, 2]

    after = run_deck(tmp_path, probe_deck(tmp_path, dim, periodic, nprocs, "after"),
                     nprocs=nprocs, name="in.after")
    assert after.returncode == 0, after.output[-2000:]
    rows = all_thermo_rows(after.log)
    continued, fresh = rows[:-1], rows[-1]  # the last row is the run 0 after pair_style
    assert len(continued) == 4  # first and last rows of the two runs after read_restart
    for row in continued:
        assert [row[f"c_pr[{k}]"] for k in (1, 2, 4)] == [1, 1, 2], row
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

    assert [fresh[f"c_pr[{k}]"] for k in (1, 2, 3, 4)] == [within_b, 0, 0, within_b]
    # the new bonds 1-2 and 4-5 attract at 1.05: f(1.05) < 0 pulls atom 1 towards +x
    assert fresh["v_fx1"] == pytest.approx(-bond_force(1.05), rel=1e-9)
    assert fresh["v_fx5"] == pytest.approx(bond_force(1.05), rel=1e-9)


@pytest.mark.parametrize("nprocs", [1, 2])
def test_pair_style_respecified_straight_after_read_restart_keeps_the_network(tmp_path, nprocs):
    """Inputs that re-specify ``pair_style lj/break`` and its coefficients after
    ``read_restart``, before any run, continue the restart's network (as a pair style with
    history does in LAMMPS): the broken pair 1-2, brought back to 1.05 < b, stays broken.
    A fresh network needs a run in between (the test above)."""
    before = run_deck(tmp_path, probe_deck(tmp_path, 2, False, nprocs, "before"),
                      nprocs=nprocs, name="in.before")
    assert before.returncode == 0, before.output[-2000:]
    case = listed_case(2, False, probe_positions(2), 0.01)
    after = run_deck(tmp_path, "\n".join(
        listed_head(tmp_path, case, nprocs, range(1, 6), "probe.restart") + [
            *deck.pair_lines(case), "group two id 2", "fix in two move linear -1.0 0 0",
            "run 25"]),  # 1-2: 1.3 -> 1.05
        nprocs=nprocs, name="in.after")
    assert after.returncode == 0, after.output[-2000:]
    rows = all_thermo_rows(after.log)
    for row in rows:
        assert [row[f"c_pr[{k}]"] for k in (1, 2, 4)] == [1, 1, 2], row
    assert rows[-1]["v_fx1"] == 0.0 and rows[-1]["v_fx3"] == pytest.approx(-bond_force(1.05), rel=1e-9)


def break_at_write_decks(tmp_path, geometry, how):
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
    case = listed_case(2, periodic, [x1, x2], 0.001)
    nprocs = 1 if periodic else 2
    first = listed_head(tmp_path, case, nprocs, [1], thermo=1) + [
        "group two id 2",
        "fix out two move linear 1.0 0 0",
        "restart 11 state.*.restart" if how == "restart" else "",
        "run 11",
        "write_restart state.11.restart" if how == "write_restart" else "",
    ]
    second = listed_head(tmp_path, case, nprocs, [1], "state.11.restart", thermo=1) + [
        "group two id 2",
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
    first, second = break_at_write_decks(tmp_path, geometry, how)
    out = run_deck(tmp_path, first, nprocs=nprocs, name="in.first")
    assert out.returncode == 0, out.output[-2000:]
    rows = out.thermo()
    assert [r["c_pr[2]"] for r in rows] == [0] * 11 + [1]  # design: the break is in step 11
    released = -bond_energy(1.1005)
    assert rows[-1]["c_pr[3]"] == pytest.approx(released, rel=1e-9)

    back = run_deck(tmp_path, second, nprocs=nprocs, name="in.second")
    assert back.returncode == 0, back.output[-2000:]
    rows = back.thermo()
    assert len(rows) == 52
    for row in rows:
        assert [row[f"c_pr[{k}]"] for k in (1, 2, 4)] == [0, 1, 1], row
        assert row["c_pr[3]"] == pytest.approx(released, rel=1e-9)
    # at 1.0495 a bond would pull with |f| = 2.1 D/a
    assert all(row["v_fx1"] == 0.0 for row in rows)


#: Pair lengths of :func:`form_positions`, and the tilt of each pair: the right atom (on
#: rank 1 of 2) lower in y (-1) or higher; with newton on the rank of the lower atom decides
#: whether the pair is bonded.
FORM_PAIRS = [(1.0, 1), (1.03, -1), (1.06, -1), (1.09, 1)]


def form_positions(dim):
    """Four pairs across x = 0 (the 2-rank boundary) at y = -3, -1, 1, 3, along (0.8, +-0.6):
    1.0, 1.03, 1.06 and 1.09 long, so that with b = 1.1 and form 0.95 (F b = 1.045) the
    last two (atoms 5-6 and 7-8) are left out; the rows are farther than b apart."""
    z = 0.7 if dim == 3 else 0.0
    x = []
    for (r, tilt), y in zip(FORM_PAIRS, [-3.0, -1.0, 1.0, 3.0]):
        half = 0.5 * r * np.array([0.8, 0.6 * tilt, 0.0])
        x += [[-half[0], y - half[1], z], [half[0], y + half[1], z]]
    return np.array(x)


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("dim,periodic", [pytest.param(2, False, id="2d-fixed"),
                                          pytest.param(3, True, id="3d-periodic")])
def test_form_is_kept_by_a_restart_written_before_the_network(tmp_path, dim, periodic, nprocs):
    """A restart written before the first run (the network not formed yet) keeps ``form``,
    on every rank: the run after read_restart bonds only the pairs closer than F b, and the
    pair at 1.06 (a < r < b, decided on rank 1 of 2) feels nothing. The same file as
    lj/break wrote it before the keyword (no form record) reads as ``form 1``: every pair
    within b bonded, the one at 1.06 pulling."""
    form = 0.95
    case = {**listed_case(dim, periodic, form_positions(dim), 0.01), "form": form}
    written = run_deck(tmp_path, "\n".join(listed_head(tmp_path, case, nprocs, [5]) +
                                           ["write_restart form.restart"]),
                       nprocs=nprocs, name="in.write")
    assert written.returncode == 0, written.output[-2000:]
    restart = tmp_path / "form.restart"
    (tmp_path / "older.restart").write_bytes(pre_form_restart(restart.read_bytes(), form))

    pos = form_positions(dim)
    lengths = np.full(3, 2 * HALF_BOX)
    flags = [periodic, periodic, dim == 2 or periodic]
    # a bond 5-6 would pull atom 5 towards atom 6, along +x: f(1.06) < 0
    for name, cut, fx5 in [("form", form * 1.1, 0.0), ("older", 1.1, -0.8 * bond_force(1.06))]:
        read = run_deck(tmp_path, "\n".join(
            listed_head(tmp_path, case, nprocs, [5], f"{name}.restart") + ["run 0"]),
            nprocs=nprocs, name=f"in.{name}")
        assert read.returncode == 0, read.output[-2000:]
        row = read.thermo()[-1]
        nbonds = len(pairs_within(pos, cut, lengths, flags))
        assert [row[f"c_pr[{k}]"] for k in (1, 2, 4)] == [nbonds, 0, nbonds], name
        assert row["v_fx5"] == pytest.approx(fx5, rel=1e-9, abs=0.0), name
