"""Outputs: ``compute pair lj/break``, ``compute lj/break/atom``, ``single()``.

Most tests run a hot 2D triangular lattice (nearest-neighbour distance 1,
periodic, 120 atoms, 360 bonds, ``velocity all create 0.5``), in which
about a fifth of the bonds break within 500 steps. The global vector is
read from thermo and from Python, the per-atom array from Python, from
``dump custom`` and through ``compute reduce``; they must agree with each
other and with what the network must satisfy (intact + broken = formed,
per-atom sums are twice the bond counts, half of each released energy).
The ``delete_atoms`` tests check how the network forgets bonds to deleted
atoms, and to atoms moved away between runs.
"""

import math
import re

import numpy as np
import pytest
from lammps import (LMP_SIZE_ROWS, LMP_STYLE_ATOM, LMP_STYLE_GLOBAL, LMP_STYLE_LOCAL,
                    LMP_TYPE_ARRAY, LMP_TYPE_SCALAR, LMP_TYPE_VECTOR)

from conftest import run_deck, thermo_blocks
from ljbreak.dumpio import read_frames
from ljbreak_testlib import B_OVER_A, fmt

B = (13.0 / 7.0) ** (1.0 / 6.0)  # default b for D = a = 1
NX, NY = 10, 12  # atoms per row, rows
SKIN = 0.3  # LAMMPS's default neighbour skin in LJ units
HOT_STEPS = 500


def pi(r):
    """``Pi(r)`` for D = a = 1."""
    s6 = r ** -6
    return s6 * s6 - 2.0 * s6


def lattice(periodic=True):
    """Triangular lattice positions (IDs in order) and box bounds.

    Parameters
    ----------
    periodic : bool
        Box equal to the lattice (periodic); otherwise 5 of free space
        around it (non-periodic).

    Returns
    -------
    x : numpy.ndarray
        ``(NX NY, 3)`` positions, atom ``k`` has ID ``k + 1``.
    lo, hi : tuple of float
        Box bounds in x and y.
    """
    h = math.sqrt(3.0) / 2.0
    x = np.array([((i + 0.5 * (j % 2)) + 0.25, (j + 0.5) * h, 0.0)
                  for j in range(NY) for i in range(NX)], float)
    if periodic:
        return x, (0.0, 0.0), (float(NX), NY * h)
    return x, (-5.0, -5.0), (NX + 5.0, NY * h + 5.0)


def bonds_of(x, lo, hi, periodic):
    """Pairs closer than ``b`` (minimum image when periodic), as a set of ID pairs."""
    d = x[:, None, :] - x[None, :, :]
    if periodic:
        length = np.array([hi[0] - lo[0], hi[1] - lo[1], 1.0])
        d -= length * np.round(d / length)
    r = np.sqrt((d ** 2).sum(-1))
    i, j = np.nonzero(np.triu(r < B, 1))
    return {(a + 1, b + 1) for a, b in zip(i, j)}


def deck(periodic=True, hot=True):
    """Input lines of the lattice deck up to (and including) the first runs.

    A ``run 0`` forms the network; with ``hot`` a 500-step NVE run at initial
    temperature 0.5 follows.
    """
    x, lo, hi = lattice(periodic)
    bc = "p p p" if periodic else "f f p"
    lines = [
        "units lj",
        "dimension 2",
        "atom_style atomic",
        "atom_modify map array",
        f"boundary {bc}",
        f"region box block {fmt(lo[0])} {fmt(hi[0])} {fmt(lo[1])} {fmt(hi[1])} -0.5 0.5",
        "create_box 1 box",
        "mass 1 1.0",
    ]
    lines += [f"create_atoms 1 single {fmt(p[0])} {fmt(p[1])} 0.0" for p in x]
    lines += [
        "pair_style lj/break",
        "pair_coeff 1 1 1.0 1.0",
        "compute pr all pair lj/break",
        "compute pa all lj/break/atom",
        "compute red all reduce sum c_pa[1] c_pa[2] c_pa[3] c_pa[4]",
        "compute vir all pressure NULL virial",
        "variable etot equal ke+pe-c_pr[3]",
        "thermo_style custom step ke pe c_pr[1] c_pr[2] c_pr[3] c_pr[4] "
        "c_red[1] c_red[2] c_red[3] c_red[4] v_etot c_vir",
        "thermo_modify norm no format float %.17g flush yes",
        "thermo 50",
        "timestep 0.002",
        "velocity all create 0.5 8812 loop geom",
        "fix nve all nve",
        "run 0",
    ]
    if hot:
        lines.append(f"run {HOT_STEPS}")
    return lines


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
    lines = deck()
    for line in lines[:-1]:
        lmp.command(line)
    initial = dict(network=network(lmp), per_atom=per_atom(lmp)[0])
    # in-process LAMMPS writes relative to the pytest working directory
    lmp.command(f"dump pa all custom {HOT_STEPS} {tmp_path / 'pa.dump'} "
                "id c_pa[1] c_pa[2] c_pa[3] c_pa[4]")
    lmp.command("dump_modify pa format float %.17g")
    lmp.command(f"run {HOT_STEPS}")
    return dict(lmp=lmp, log=log, initial=initial)


def test_network_formed_from_positions(hot):
    """At the first run every pair within b is bonded: 6 per atom."""
    x, lo, hi = lattice()
    nbonds = len(bonds_of(x, lo, hi, periodic=True))
    assert nbonds == 3 * NX * NY
    assert list(hot["initial"]["network"]) == [nbonds, 0.0, 0.0, nbonds]
    assert np.all(hot["initial"]["per_atom"] == [6.0, 0.0, 0.0, 0.0])


def test_global_vector_python_and_thermo(hot):
    """The vector from Python equals the thermo columns; its entries fit together."""
    vec = network(hot["lmp"])
    rows = thermo_blocks(hot["log"].read_text())[-1]
    assert rows[-1]["Step"] == HOT_STEPS
    assert list(vec) == [rows[-1][f"c_pr[{k}]"] for k in range(1, 5)]
    formed = 3 * NX * NY
    for row in rows:
        assert row["c_pr[1]"] + row["c_pr[2]"] == formed == row["c_pr[4]"], row
    broken = [row["c_pr[2]"] for row in rows]
    released = [row["c_pr[3]"] for row in rows]
    assert broken == sorted(broken) and released == sorted(released)
    # the run does break bonds, but far from all
    assert 20 <= vec[1] <= formed / 2
    # each break releases -Pi(r), r just beyond b: a bit less than -Pi(b)
    assert -pi(B) * vec[1] * 0.97 < vec[2] <= -pi(B) * vec[1]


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
    assert list(ids) == list(range(1, NX * NY + 1))
    assert pa[:, 0].sum() == 2 * intact
    assert pa[:, 1].sum() == 2 * broken
    assert np.all(pa[:, 0] + pa[:, 1] == 6.0)  # nothing deleted: all formed bonds
    np.testing.assert_array_equal(pa[:, 2], pa[:, 1] / (pa[:, 0] + pa[:, 1]))
    assert abs(pa[:, 3].sum() - released) <= 1e-12 * released
    # column 4: half of -Pi(r) of each broken bond, r just beyond b
    half = -0.5 * pi(B)
    assert np.all(pa[:, 3] <= half * pa[:, 1] * (1 + 1e-12))
    assert np.all(pa[:, 3] >= 0.97 * half * pa[:, 1])
    assert np.any(pa[:, 1] >= 2) and np.any(pa[:, 1] == 0)

    reduced = np.array(lmp.numpy.extract_compute("red", LMP_STYLE_GLOBAL, LMP_TYPE_VECTOR))
    np.testing.assert_allclose(reduced, pa.sum(axis=0), rtol=1e-12, atol=0)

    # the dump written at the last step, by ID
    last = read_frames(tmp_path / "pa.dump", item="ATOMS")[-1]
    assert last.step == HOT_STEPS
    assert last.columns == ["id", "c_pa[1]", "c_pa[2]", "c_pa[3]", "c_pa[4]"]
    rows = last.data[np.argsort(last["id"])]
    np.testing.assert_array_equal(rows[:, 1:], pa)


def test_single_agrees_with_compute(hot):
    """``compute pair/local`` (single()) sums to the pair energy and virial."""
    lmp = hot["lmp"]
    lmp.command("compute pl all pair/local dist eng force")
    lmp.command("run 0")
    nrows = lmp.extract_compute("pl", LMP_STYLE_LOCAL, LMP_SIZE_ROWS)
    local = np.array(lmp.numpy.extract_compute("pl", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY))
    assert local.shape == (nrows, 3)
    dist, eng, force = local.T
    pe = lmp.get_thermo("pe")
    assert abs(eng.sum() - pe) <= 1e-12 * abs(pe)
    # sum of r f(r) over pairs = W_xx + W_yy = 2 A p_virial
    x, lo, hi = lattice()
    area = (hi[0] - lo[0]) * (hi[1] - lo[1])
    pvir = lmp.numpy.extract_compute("vir", LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR)
    assert abs((force * dist).sum() - 2.0 * area * pvir) <= 1e-10 * abs(2.0 * area * pvir)
    # each pair is a bond (Pi), a contact (Pi + 1 below a) or free (0);
    # the bonds are exactly the intact ones
    bonded = np.isclose(eng, pi(dist), rtol=0, atol=1e-12) & (eng != 0.0)
    contact = (dist < 1.0) & np.isclose(eng, pi(dist) + 1.0, rtol=0, atol=1e-12)
    free = (dist >= 1.0) & (eng == 0.0) & (force == 0.0)
    assert np.all(bonded | contact | free)
    assert bonded.sum() == network(lmp)[0]
    assert contact.sum() > 0


@pytest.mark.parametrize("newton", ["on", "off"])
def test_outputs_consistent_on_two_ranks(tmp_path, newton):
    """On two ranks, breaks across the subdomain boundary are counted once."""
    body = "\n".join([f"newton {newton}"] + deck()) + "\n"
    run = run_deck(tmp_path, body, nprocs=2, timeout=120)
    assert run.returncode == 0, run.output[-3000:]
    assert "2 by 1 by 1 MPI processor grid" in run.log or "1 by 2 by 1" in run.log
    rows = run.thermo()
    assert rows[-1]["Step"] == HOT_STEPS and rows[-1]["c_pr[2]"] >= 20
    for row in rows:
        assert row["c_pr[1]"] + row["c_pr[2]"] == row["c_pr[4]"] == 3 * NX * NY, row
        assert row["c_red[1]"] == 2 * row["c_pr[1]"], row
        assert row["c_red[2]"] == 2 * row["c_pr[2]"], row
        assert abs(row["c_red[4]"] - row["c_pr[3]"]) <= 1e-12 * max(row["c_pr[3]"], 1.0), row


# --- delete_atoms and atoms moved away between runs ----------------------

WARNING = re.compile(r"WARNING: Pair style lj/break: (\d+) bond ends")
DELETED = [10, 11, 12, 55]  # IDs; 10-12 are neighbours of each other


def removal_deck(action, periodic=True, hot=False):
    """Lattice deck, then ``action`` between runs, then ``run 0``.

    Per-atom values are written to ``before.dump`` and ``after.dump``.
    """
    write = "write_dump all custom {} id x y c_pa[1] c_pa[2] c_pa[3] c_pa[4] " \
            "modify format float %.17g"
    lines = deck(periodic=periodic, hot=hot)
    lines += [write.format("before.dump"), action, "run 0", write.format("after.dump")]
    return "\n".join(lines) + "\n"


def read_per_atom(path):
    """Per-atom columns of a one-snapshot ``id x y c1..c4`` dump.

    Returns
    -------
    by_id : dict of int to numpy.ndarray
        The four ``lj/break/atom`` columns of each atom ID.
    by_position : dict of tuple to numpy.ndarray
        The same, keyed by the exact ``(x, y)`` (for renumbered atoms).
    """
    (frame,) = read_frames(path, item="ATOMS")
    rows = frame.data
    by_id = {int(row[0]): row[3:] for row in rows}
    by_position = {(row[1], row[2]): row[3:] for row in rows}
    return by_id, by_position


def run_removal(tmp_path, action, periodic=True, hot=False):
    """Run :func:`removal_deck`; network before and after, warning count, dumps."""
    run = run_deck(tmp_path, removal_deck(action, periodic, hot))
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
    x, lo, hi = lattice()
    bonds = bonds_of(x, lo, hi, periodic=True)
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
    survivors = sorted(set(range(1, NX * NY + 1)) - gone)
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
    x, lo, hi = lattice(periodic=False)
    bonds = bonds_of(x, lo, hi, periodic=False)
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
        stretched = sum(1 for d in r.values() if d > B)
        assert 0 < stretched < 6 and all(d < B + SKIN for d in r.values())
        # within the neighbour cutoff: they break in the setup and count as broken
        assert out["warnings"] == []
        assert net(out["after"])[:2] == [total - stretched, stretched]
        assert net(out["after"])[3] == total
    else:
        assert min(r.values()) > B + SKIN
        # both ends of each of its 6 bonds are forgotten, none counted as broken
        assert out["warnings"] == [12]
        assert net(out["after"]) == [total - 6, 0, 0, total - 6]
        assert list(out["dump_after"][atom]) == [0, 0, 0, 0]


def test_write_data_keeps_full_precision(make_lmp, tmp_path):
    """write_data prints the coefficients exactly: b = a (13/7)^(1/6) reads back to the last bit."""
    lmp = make_lmp()
    for line in ("units lj", "atom_style atomic", "comm_modify vel yes",
                 "region box block 0 4 0 4 0 4", "create_box 2 box", "mass * 1.0", "pair_style lj/break",
                 "pair_coeff 1 1 1.0 1.0", f"pair_coeff 2 2 0.7 {fmt(0.97)} gamma 0.3",
                 f"write_data {tmp_path / 'coeffs.data'} pair ij"):
        lmp.command(line)
    text = (tmp_path / "coeffs.data").read_text()
    rows = re.findall(r"^(\d+) (\d+) (\S+) (\S+) (\S+) gamma (\S+)$", text, re.M)
    got = {(int(i), int(j)): tuple(map(float, v)) for i, j, *v in rows}
    assert got[1, 1] == (1.0, 1.0, B_OVER_A, 0.0)
    assert got[2, 2] == (0.7, 0.97, 0.97 * B_OVER_A, 0.3)
