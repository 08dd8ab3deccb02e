"""Outputs: ``compute pair lj/break`` and ``compute lj/break/atom`` read every way.

The tests run the hot 2D triangular lattice of the force-style case ``hex-2d-hot``
(periodic, 120 atoms, 360 bonds, temperature 0.5), in which about a fifth of the bonds
break within its 500 steps; their decks come from ``force_styles.deck``. The numbers
themselves (network, per-atom array, ``single()``, newton on/off, two ranks, ``write_data``)
are checked against the model by ``test_force_styles.py``; here the global vector is read
from thermo and from Python, the per-atom array from Python, from ``dump custom`` and
through ``compute reduce``: they must agree with each other and with what the network must
satisfy (intact + broken = formed, per-atom sums are twice the bond counts, half of each
released energy, ``KE + PE - released`` conserved). The ``delete_atoms`` tests check how
the network forgets bonds to deleted atoms, and to atoms moved away between runs.
"""

import re

import numpy as np
import pytest
from lammps import LMP_STYLE_ATOM, LMP_STYLE_GLOBAL, LMP_TYPE_ARRAY, LMP_TYPE_VECTOR

from ljbreak.potential import B_OVER_A, bond_energy
from ljbreak_testlib import fmt, pairs_within, run_deck, thermo_blocks
from force_styles import cases, deck
from ljbreak.dumpio import read_frames

CASE = cases.load("hex-2d-hot")
HOT_STEPS = CASE["run_steps"]
NATOMS = CASE["natoms"]
SKIN = 0.3  # the neighbour skin of the decks
THERMO = dict(columns=["v_etot"], variables=["variable etot equal ke+pe-c_pr[3]"])


def lattice(periodic=True):
    """The case's atoms: positions and box, periodic or with free space around (``f``)."""
    case = CASE if periodic else dict(CASE, boundary="f")
    return case, cases.system(case)


def bonds_of(sys):
    """Pairs closer than ``b`` (minimum image when periodic), as a set of ID pairs."""
    pairs = pairs_within(sys["x"], B_OVER_A, sys["hi"] - sys["lo"], sys["periodic"])
    return {(int(i) + 1, int(j) + 1) for i, j in pairs}


def lattice_deck(tmp_path, periodic=True, hot=True, source=None):
    """Deck lines of the lattice (data file written to ``tmp_path``) up to its runs.

    A ``run 0`` forms the network; with ``hot`` the case's NVE run follows.
    """
    case, _ = lattice(periodic)
    deck.write_system(case, tmp_path / "case.data")
    lines = deck.head(case, source=source or "case.data", **THERMO) + ["run 0"]
    return lines + ([f"run {HOT_STEPS}"] if hot else [])


def network(lmp):
    """The ``compute pair lj/break`` vector from Python."""
    return np.array(lmp.numpy.extract_compute("pr", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR))


def per_atom(lmp):
    """``compute lj/break/atom`` rows ordered by atom ID."""
    nlocal = lmp.extract_global("nlocal")
    ids = np.array(lmp.numpy.extract_atom("id")[:nlocal])
    values = np.array(lmp.numpy.extract_compute("pa", LMP_STYLE_ATOM, LMP_TYPE_ARRAY)[:nlocal])
    return values[np.argsort(ids)], np.sort(ids)


@pytest.fixture
def hot(make_lmp, tmp_path):
    """The hot lattice after its run, in-process, with its log."""
    log = tmp_path / "log.lammps"
    lmp = make_lmp("-log", str(log))
    # in-process LAMMPS reads and writes relative to the pytest working directory
    for line in lattice_deck(tmp_path, hot=False, source=str(tmp_path / "case.data")):
        lmp.command(line)
    lmp.command(f"dump pa all custom {HOT_STEPS} {tmp_path / 'pa.dump'} "
                "id " + " ".join(deck.PER_ATOM))
    lmp.command("dump_modify pa format float %.17g")
    lmp.command(f"run {HOT_STEPS}")
    return dict(lmp=lmp, log=log)


def test_global_vector_python_and_thermo(hot):
    """The vector from Python equals the thermo columns; its entries fit together."""
    vec = network(hot["lmp"])
    rows = thermo_blocks(hot["log"].read_text())[-1]
    assert rows[-1]["Step"] == HOT_STEPS
    assert list(vec) == [rows[-1][c] for c in deck.NETWORK]
    formed = CASE["init_network"][3]
    for row in rows:
        assert row["c_pr[1]"] + row["c_pr[2]"] == formed == row["c_pr[4]"], row
    broken = [row["c_pr[2]"] for row in rows]
    released = [row["c_pr[3]"] for row in rows]
    assert broken == sorted(broken) and released == sorted(released)
    # the run does break bonds, but far from all
    assert 20 <= vec[1] <= formed / 2
    # each break releases -Pi(r), r just beyond b: a bit less than -Pi(b)
    release = -bond_energy(B_OVER_A)
    assert release * vec[1] * 0.97 < vec[2] <= release * vec[1]


def test_energy_with_released_is_conserved(hot):
    """``KE + PE - c_ID[3]`` is conserved in NVE (to discretisation error)."""
    rows = thermo_blocks(hot["log"].read_text())[-1]
    etot = np.array([row["v_etot"] for row in rows])
    released = rows[-1]["c_pr[3]"]
    # without the released energy the drift would be `released` itself
    assert np.max(np.abs(etot - etot[0])) < 0.02 * released, (etot[0], etot.min(), etot.max())
    ke_pe = np.array([row["KinEng"] + row["PotEng"] for row in rows])
    assert np.max(np.abs(ke_pe - ke_pe[0])) > 0.5 * released


def test_per_atom_columns(hot, tmp_path):
    """Per-atom array: Python, dump custom and compute reduce agree with the globals."""
    lmp = hot["lmp"]
    intact, broken, released, formed = network(lmp)
    pa, ids = per_atom(lmp)
    assert list(ids) == list(range(1, NATOMS + 1))
    assert pa[:, 0].sum() == 2 * intact
    assert pa[:, 1].sum() == 2 * broken
    assert np.all(pa[:, 0] + pa[:, 1] == 6.0)  # nothing deleted: all formed bonds
    np.testing.assert_array_equal(pa[:, 2], pa[:, 1] / (pa[:, 0] + pa[:, 1]))
    assert abs(pa[:, 3].sum() - released) <= 1e-12 * released
    # column 4: half of -Pi(r) of each broken bond, r just beyond b
    half = -0.5 * bond_energy(B_OVER_A)
    assert np.all(pa[:, 3] <= half * pa[:, 1] * (1 + 1e-12))
    assert np.all(pa[:, 3] >= 0.97 * half * pa[:, 1])
    assert np.any(pa[:, 1] >= 2) and np.any(pa[:, 1] == 0)

    reduced = np.array(lmp.numpy.extract_compute("red", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR))
    np.testing.assert_allclose(reduced, pa.sum(axis=0), rtol=1e-12, atol=0)

    # the dump written at the last step, by ID
    last = read_frames(tmp_path / "pa.dump", item="ATOMS")[-1]
    assert last.step == HOT_STEPS
    assert last.columns == ["id", *deck.PER_ATOM]
    rows = last.data[np.argsort(last["id"])]
    np.testing.assert_array_equal(rows[:, 1:], pa)


# --- delete_atoms and atoms moved away between runs ----------------------

WARNING = re.compile(r"WARNING: Pair style lj/break: (\d+) bond ends")
DELETED = [10, 11, 12, 55]  # IDs; 10-12 are neighbours of each other


def removal_deck(tmp_path, action, periodic=True, hot=False):
    """Lattice deck, then ``action`` between runs, then ``run 0``.

    Per-atom values are written to ``before.dump`` and ``after.dump``.
    """
    lines = lattice_deck(tmp_path, periodic=periodic, hot=hot)
    lines += [deck.dump_line("before.dump", columns=["x", "y"]), action, "run 0",
              deck.dump_line("after.dump", columns=["x", "y"])]
    return "\n".join(lines) + "\n"


def read_per_atom(path):
    """Per-atom columns of a one-snapshot :func:`removal_deck` dump.

    Returns
    -------
    by_id : dict of int to numpy.ndarray
        The four ``lj/break/atom`` columns of each atom ID.
    by_position : dict of tuple to numpy.ndarray
        The same, keyed by the exact ``(x, y)`` (for renumbered atoms).
    """
    (frame,) = read_frames(path, item="ATOMS")
    values = np.column_stack([frame[c] for c in deck.PER_ATOM])
    by_id = {int(i): row for i, row in zip(frame["id"], values)}
    by_position = {(x, y): by_id[int(i)] for i, x, y in zip(frame["id"], frame["x"], frame["y"])}
    return by_id, by_position


def run_removal(tmp_path, action, periodic=True, hot=False):
    """Run :func:`removal_deck`; network before and after, warning count, dumps."""
    run = run_deck(tmp_path, removal_deck(tmp_path, action, periodic, hot))
    assert run.returncode == 0, run.output[-3000:]
    blocks = thermo_blocks(run.log)
    before, after = blocks[-2][-1], blocks[-1][-1]
    warnings = [int(m.group(1)) for m in WARNING.finditer(run.output)]
    (dump_before, _), (dump_after, after_at) = (read_per_atom(tmp_path / name)
                                                for name in ("before.dump", "after.dump"))
    return dict(before=before, after=after, warnings=warnings, dump_before=dump_before,
                dump_after=dump_after, after_at=after_at)


def net(row):
    """The ``c_pr[1..4]`` columns of a thermo row."""
    return [row[f"c_pr[{k}]"] for k in range(1, 5)]


@pytest.mark.parametrize("compress", ["no", "yes"])
def test_delete_atoms_cold(tmp_path, compress):
    """Bonds to deleted atoms leave the network: intact and formed drop alike.

    ``compress yes`` (LAMMPS's default) renumbers the survivors; the
    network must still be the one of the surviving atoms, which are found
    by their (unchanged) positions.
    """
    _, sys = lattice()
    x, bonds = sys["x"], bonds_of(sys)
    gone = set(DELETED)
    touching = [p for p in bonds if set(p) & gone]
    to_survivors = [p for p in touching if not set(p) <= gone]
    action = f"group gone id {' '.join(map(str, DELETED))}\n" \
             f"delete_atoms group gone compress {compress}"
    out = run_removal(tmp_path, action)
    left = len(bonds) - len(touching)
    assert net(out["before"]) == [len(bonds), 0, 0, len(bonds)]
    assert out["warnings"] == [len(to_survivors)]  # one end each, on the survivor
    assert net(out["after"]) == [left, 0, 0, left]
    # every survivor: its bonds to survivors, none broken
    survivors = sorted(set(range(1, NATOMS + 1)) - gone)
    degree = {i: sum(1 for p in bonds if i in p and not set(p) & gone) for i in survivors}
    after = out["after_at"]
    assert len(after) == len(survivors)
    for i in survivors:
        where = (x[i - 1][0], x[i - 1][1])
        assert list(after[where]) == [degree[i], 0, 0, 0], f"atom {i} at {where}"


def test_delete_atoms_hot(tmp_path):
    """After breaks: deleting atoms leaves the broken count as it was."""
    gone = set(DELETED)
    action = f"group gone id {' '.join(map(str, DELETED))}\n" \
             "delete_atoms group gone compress no"
    out = run_removal(tmp_path, action, hot=True)
    before, after = out["dump_before"], out["dump_after"]
    intact_gone = sum(before[i][0] for i in gone)
    # the test means something only if deleted atoms had broken bonds
    assert sum(before[i][1] for i in gone) > 0
    lost = sum(before[i][0] - after[i][0] for i in after)  # survivors' bond ends
    assert out["warnings"] == [lost] and lost > 0
    for i in after:
        assert after[i][1] == before[i][1], f"atom {i}: broken count changed"
    b0, b1 = net(out["before"]), net(out["after"])
    # intact bonds among the deleted, plus those to survivors
    assert b1[0] == b0[0] - (intact_gone + lost) / 2
    assert b1[3] == b1[0] + b1[1]
    # "bonds broken so far" is history: deleting atoms does not undo breaks
    assert b1[1] == b0[1], f"broken count changed by delete_atoms: {b0} -> {b1}"


def test_delete_atoms_damage_of_survivors(tmp_path):
    """Docs: bonds to deleted atoms leave as if never formed, breaks stay counted.

    A survivor's damage becomes broken / (intact + broken) of its remaining bonds.
    """
    action = f"group gone id {' '.join(map(str, DELETED))}\n" \
             "delete_atoms group gone compress no"
    out = run_removal(tmp_path, action, hot=True)
    before, after = out["dump_before"], out["dump_after"]
    changed = [i for i in after if after[i][0] != before[i][0]]
    # the test means something only if a survivor with broken bonds lost bonds
    assert any(before[i][1] > 0 for i in changed)
    for i in after:
        intact, broken, damage = after[i][:3]
        assert broken == before[i][1], f"atom {i}: broken count changed"
        expected = broken / (intact + broken) if intact + broken else 0.0
        assert damage == pytest.approx(expected, rel=1e-15), f"atom {i}"


@pytest.mark.parametrize("far", [False, True], ids=["stretched-past-b", "far-away"])
def test_atom_moved_between_runs(tmp_path, far):
    """A partner moved beyond b breaks (counted); one moved far away is forgotten."""
    atom = 45
    _, sys = lattice(periodic=False)
    x, lo, bonds = sys["x"], sys["lo"], bonds_of(sys)
    mine = [p for p in bonds if atom in p]
    assert len(mine) == 6
    moved = x.copy()
    if far:  # into the free margin, beyond every neighbour cutoff
        moved[atom - 1] = (lo[0] + 1.0, lo[1] + 1.0, 0.0)
    else:  # one bond ends up a little beyond b, none beyond b + skin
        moved[atom - 1, 0] += 0.15
    p = moved[atom - 1]
    out = run_removal(tmp_path, f"set atom {atom} x {fmt(p[0])} y {fmt(p[1])}", periodic=False)
    r = {q: float(np.linalg.norm(moved[q[0] - 1] - moved[q[1] - 1])) for q in mine}
    total = len(bonds)
    if not far:
        stretched = sum(1 for d in r.values() if d > B_OVER_A)
        assert 0 < stretched < 6 and all(d < B_OVER_A + SKIN for d in r.values())
        # within the neighbour cutoff: they break in the setup and count as broken
        assert out["warnings"] == []
        assert net(out["after"])[:2] == [total - stretched, stretched]
        assert net(out["after"])[3] == total
    else:
        assert min(r.values()) > B_OVER_A + SKIN
        # both ends of each of its 6 bonds are forgotten, none counted as broken
        assert out["warnings"] == [12]
        assert net(out["after"]) == [total - 6, 0, 0, total - 6]
        assert list(out["dump_after"][atom]) == [0, 0, 0, 0]
