"""Force-style tests as data: every case of ``tests/force_styles/*.yaml`` through one driver.

Like LAMMPS's ``unittest/force-styles``: a case file holds the input (atoms from a lattice
spec and a seed, coefficients, run length) and reference numbers that
``force_styles/generate.py`` computes with an independent numpy model of the physics
(``test_references_match_model`` keeps them from drifting away from it). Each case is run
as ``lmp`` decks built by ``force_styles.deck`` and checked against its references:

* the first setup (``init_*``) and the state after ``run_steps`` (``run_*``): pair energy,
  forces, the six pair virial components, the ``compute pair lj/break`` vector and the
  ``compute lj/break/atom`` array; newton on and off, 1 and 2 MPI ranks;
* ``write_restart`` at ``restart_step``, ``read_restart`` in a new process, the rest of
  the run: the state of the run straight through (damped cases: of the split run);
* ``write_data`` after the run, ``read_data``, ``run 0``: the coefficients to the last
  bit and a fresh network at those positions (``data_*``);
* ``single()`` through ``compute pair/local`` against the model, pair by pair;
* ``extract()`` through ``lammps.extract_pair`` where the Python module has it;
* cases with ``compare_with: lj/cut``: the same decks with lj/cut give the same numbers.
"""

import re

import numpy as np
import pytest

from conftest import thermo_blocks
from force_styles import cases, deck
from force_styles.generate import Model, references
from ljbreak_testlib import bond_energy, bond_force, read_dump, run_deck

NAMES = cases.names()
COMPARED = [n for n in NAMES if cases.load(n).get("compare_with")]
LAYOUTS = [pytest.param(newton, nprocs, id=f"newton-{newton}-{nprocs}rank")
           for nprocs in (1, 2) for newton in ("on", "off")]
GRID = re.compile(r"(\d+) by (\d+) by (\d+) MPI processor grid")
#: Dumped with the forces: the state, unwrapped (a restart reneighbours, wrapping atoms
#: at another step than the run straight through does).
STATE = ["xu", "yu", "zu", "vx", "vy", "vz"]


class Observed:
    """What one deck gave at one point: thermo row and ``write_dump`` columns by ID."""

    def __init__(self, row, dump, case):
        sys = cases.system(case)
        self.row, self.dump = row, dump
        self.vdwl = row["PotEng"]
        # compute pressure divides the virial by the volume (the area in 2D)
        self.stress = np.array([row[c] for c in deck.VIRIAL]) * cases.volume(sys, case["dimension"])
        self.forces = np.column_stack([dump[c] for c in deck.FORCES])
        self.network = [row.get(c) for c in deck.NETWORK]
        self.sums = [row.get(c) for c in deck.PER_ATOM_SUMS]
        self.peratom = (np.column_stack([dump[c] for c in deck.PER_ATOM])
                        if deck.PER_ATOM[0] in dump else None)


def close(got, want, eps, what):
    """``got`` within ``eps`` of ``want``, relative to the largest entry (at least 1)."""
    got, want = np.asarray(got, float), np.asarray(want, float)
    scale = max(np.max(np.abs(want)), 1.0)
    err = np.max(np.abs(got - want))
    assert err <= eps * scale, f"{what}: max difference {err:.3g} (scale {scale:.3g})"


def check(obs, case, prefix):
    """An :class:`Observed` against the case's ``prefix`` references (``init``, ``run``...)."""
    eps = case["epsilon"]
    close(obs.vdwl, case[f"{prefix}_vdwl"], eps, f"{prefix} energy")
    close(obs.forces, case[f"{prefix}_forces"], eps, f"{prefix} forces")
    if case["dimension"] == 2:
        assert np.all(obs.forces[:, 2] == 0.0), f"{prefix}: a force out of the plane"
    close(obs.stress, case[f"{prefix}_stress"], eps, f"{prefix} stress")
    want = case[f"{prefix}_network"]
    got = obs.network
    assert [got[k] for k in (0, 1, 3)] == [want[k] for k in (0, 1, 3)], (prefix, got, want)
    close(got[2], want[2], eps, f"{prefix} released energy")
    # per-atom array: whole bond counts exactly, damage and released within eps
    pa, ref = obs.peratom, np.array(case[f"{prefix}_peratom"])
    np.testing.assert_array_equal(pa[:, :2], ref[:, :2])
    close(pa[:, 2:], ref[:, 2:], eps, f"{prefix} damage and released per atom")
    # and its sums (compute reduce) fit the global vector: each bond has two ends
    assert obs.sums[0] == 2 * got[0] and obs.sums[1] == 2 * got[1], (obs.sums, got)
    close(obs.sums[3], got[2], eps, f"{prefix} per-atom released sum")


def observe(result, folder, case, blocks, dumps):
    """:class:`Observed` of thermo block ``blocks[k]``'s last row with dump ``dumps[k]``."""
    rows = thermo_blocks(result.log)
    return [Observed(rows[b][-1], read_dump(folder / d), case) for b, d in zip(blocks, dumps)]


def lammps(tmp_path, lines, nprocs, name):
    """Run deck ``lines`` in ``tmp_path`` on ``nprocs`` ranks; it must succeed on that many."""
    result = run_deck(tmp_path, "\n".join(lines) + "\n", nprocs=nprocs, name=name)
    assert result.returncode == 0, result.output[-3000:]
    grid = GRID.search(result.log)
    assert grid and np.prod([int(g) for g in grid.groups()]) == nprocs, result.output[-3000:]
    return result


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """Cached runs of a case straight through: ``(init, run)`` observations, the folder and
    the thermo rows of the run."""
    done = {}

    def get(name, style="lj/break", newton="on", nprocs=1):
        key = (name, style, newton, nprocs)
        if key not in done:
            case = cases.load(name)
            where = tmp_path_factory.mktemp(f"{name}-{style.replace('/', '')}-{newton}-{nprocs}")
            deck.write_system(case, where / "case.data")
            lines = deck.head(case, style=style, newton=newton) + [
                "run 0", deck.dump_line("init.dump", style, STATE),
                f"run {case['run_steps']}", deck.dump_line("run.dump", style, STATE),
                "write_data final.data pair ij"]
            result = lammps(where, lines, nprocs, "in.straight")
            done[key] = (observe(result, where, case, [0, -1], ["init.dump", "run.dump"]), where,
                         thermo_blocks(result.log)[-1])
        return done[key]

    return get


@pytest.mark.python_only
@pytest.mark.parametrize("name", NAMES)
def test_references_match_model(name):
    """The references in the file are what the generator's model gives today."""
    case = cases.load(name)
    for key, want in references(case).items():
        np.testing.assert_allclose(np.asarray(case[key], float), np.asarray(want, float),
                                   rtol=1e-13, atol=1e-13, err_msg=key)


@pytest.mark.parametrize("newton,nprocs", LAYOUTS)
@pytest.mark.parametrize("name", NAMES)
def test_init_and_run(straight, name, newton, nprocs):
    """First setup and the state after the run equal the model's, in every layout."""
    case = cases.load(name)
    (init, run), _, rows = straight(name, newton=newton, nprocs=nprocs)
    check(init, case, "init")
    check(run, case, "run")
    formed = case["init_network"][3]
    for row in rows:  # between the two: what the network must satisfy at every thermo step
        intact, broken, released, total = (row[c] for c in deck.NETWORK)
        assert intact + broken == total == formed, row
        assert row["c_red[1]"] == 2 * intact and row["c_red[2]"] == 2 * broken, row
        close(row["c_red[4]"], released, case["epsilon"], f"per-atom released, {row['Step']}")


@pytest.mark.parametrize("newton,nprocs", LAYOUTS)
@pytest.mark.parametrize("name", COMPARED)
def test_agrees_with_lj_cut(straight, name, newton, nprocs):
    """With the network intact lj/break is lj/cut: same energy, forces, virial, trajectory."""
    case = cases.load(name)
    model = Model(case)
    d, r = model.distances()
    # design: neighbours well inside b, the rest well beyond, so nothing breaks or bonds
    assert np.all(r[model.bond] < model.b[model.bond] - 0.01)
    assert np.all(r[~model.bond] > model.b[~model.bond] + 0.05)
    assert case["run_network"][1] == 0
    got = straight(name, newton=newton, nprocs=nprocs)[0]
    want = straight(name, style=case["compare_with"], newton=newton, nprocs=nprocs)[0]
    for g, w in zip(got, want):
        close(g.vdwl, w.vdwl, case["epsilon"], "energy")
        close(g.forces, w.forces, case["epsilon"], "forces")
        close(g.stress, w.stress, case["epsilon"], "virial")
    position = [np.column_stack([o.dump[c] for c in STATE[:3]]) for o in (got[1], want[1])]
    close(position[0], position[1], case["epsilon"], "positions after the run")
    # and the atoms did move: the run compared more than the start
    start = cases.system(case)["x"]
    assert np.max(np.abs(position[0] - start)) > 1e-4


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("name", NAMES)
def test_restart_round_trip(straight, tmp_path, name, nprocs):
    """``run K; write_restart`` + (new process) ``read_restart; run N-K``: the same end state.

    Undamped the reference is the run straight through (its thermo rows after ``K`` too:
    bond counts exactly); damped it is the split run, whose second setup evaluates damping
    with on-step velocities (every velocity-dependent pair style does). Cases that break
    bonds break some before and some after the restart.
    """
    case = cases.load(name)
    K, N = case["restart_step"], case["run_steps"]
    deck.write_system(case, tmp_path / "case.data")
    first = lammps(tmp_path, deck.head(case) + [f"run {K}", "write_restart state.restart"],
                   nprocs, "in.first")
    at_write = thermo_blocks(first.log)[-1][-1]
    assert at_write["Step"] == K
    if case["run_network"][1]:
        assert 0 < at_write["c_pr[2]"] < case["run_network"][1], "design: breaks on both sides"
    second = lammps(tmp_path, deck.head(case, source="state.restart")
                    + [f"run {N - K}", deck.dump_line("end.dump", columns=STATE)], nprocs,
                    "in.second")
    (end,) = observe(second, tmp_path, case, [-1], ["end.dump"])
    assert end.row["Step"] == N
    if "restart_vdwl" in case:
        check(end, case, "restart")
        return
    check(end, case, "run")
    (_, ref), _, ref_rows = straight(name, nprocs=nprocs)
    for column in STATE:
        close(end.dump[column], ref.dump[column], case["epsilon"], f"{column} at the end")
    want = {row["Step"]: row for row in ref_rows}
    rows = thermo_blocks(second.log)[-1]
    assert [row["Step"] for row in rows] == [s for s in want if s >= K]
    for row in rows:
        ref = want[row["Step"]]
        assert [row[c] for c in deck.NETWORK[:2]] == [ref[c] for c in deck.NETWORK[:2]], row
        close(row["PotEng"], ref["PotEng"], case["epsilon"], f"pe at step {row['Step']}")
        close(row["c_pr[3]"], ref["c_pr[3]"], case["epsilon"], f"released at {row['Step']}")


@pytest.mark.parametrize("name", NAMES)
def test_write_data_round_trip(straight, tmp_path, name):
    """``write_data`` keeps the coefficients to the last bit, not the bonds.

    ``read_data`` of the file written after the run and ``run 0``: a fresh network of
    every pair within ``b`` of those positions, nothing broken (``data_*``).
    """
    case = cases.load(name)
    where = straight(name)[1]
    text = (where / "final.data").read_text()
    rows = re.findall(r"^(\d+) (\d+) (\S+) (\S+) (\S+) gamma (\S+)$", text, re.M)
    want = cases.pair_coeffs(case)
    ntypes = len(case["types"])
    assert len(rows) == ntypes * (ntypes + 1) // 2
    for i, j, *values in rows:
        assert tuple(map(float, values)) == tuple(want[int(i), int(j)]), (i, j)
    (tmp_path / "final.data").write_text(text)
    result = lammps(tmp_path, deck.head(case, source="final.data", coeffs=False)
                    + ["run 0", deck.dump_line("data.dump")], 1, "in.data")
    (obs,) = observe(result, tmp_path, case, [-1], ["data.dump"])
    check(obs, case, "data")
    assert obs.network[1] == 0 == case["data_network"][1]


def in_process(make_lmp, tmp_path, case, steps):
    """A LAMMPS of this process that ran ``case`` for ``steps`` (1 rank, newton on)."""
    deck.write_system(case, tmp_path / "case.data")
    lmp = make_lmp()
    for line in deck.head(case, source=str(tmp_path / "case.data")) + [f"run {steps}"]:
        lmp.command(line)
    return lmp


@pytest.mark.parametrize("name", NAMES)
def test_single_against_compute_and_model(make_lmp, tmp_path, name):
    """``compute pair/local`` (``single()``) after the run, pair by pair, against the model.

    ``single()`` has each pair's bond state (bond, contact or nothing) as ``compute()``
    does, without damping; its energies sum to the pair energy.
    """
    from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY
    case = cases.load(name)
    lmp = in_process(make_lmp, tmp_path, case, case["run_steps"])
    lmp.command("compute pl all pair/local dist eng force")
    lmp.command("run 0")
    dist, eng, force = np.array(lmp.numpy.extract_compute("pl", LMP_STYLE_LOCAL,
                                                          LMP_TYPE_ARRAY)).reshape(-1, 3).T
    pe = lmp.get_thermo("pe")
    assert abs(eng.sum() - pe) <= 1e-12 * max(abs(pe), 1.0)

    model = Model(case)
    model.run(case["run_steps"])
    _, r = model.distances()
    listed = r < model.b  # pair/local lists the pairs within the cutoff, b
    contact = ~model.bond & (r < model.a)
    pi = bond_energy(r, model.D, model.a)
    want_eng = np.where(model.bond, pi - model.offset, np.where(contact, pi + model.D, 0.0))
    want_force = np.where(model.bond | contact, bond_force(r, model.D, model.a), 0.0)
    order, want = np.argsort(dist), np.argsort(r[listed])
    assert len(dist) == listed.sum()
    eps = case["epsilon"]
    close(dist[order], r[listed][want], eps, "pair distances")
    close(eng[order], want_eng[listed][want], eps, "single() energies")
    close(force[order], want_force[listed][want], eps, "single() forces")
    if not deck.damped(case):  # then the pair virial is single()'s alone: its trace is sum r f
        close((force * dist).sum(), sum(case["run_stress"][:3]), eps, "sum of r f(r)")
    if case["run_network"][1]:
        assert contact[listed].sum() > 0, "design: broken bonds become contacts"


@pytest.mark.parametrize("name", NAMES)
def test_extract(make_lmp, tmp_path, name):
    """``extract()`` gives D, a, b, gamma of every type pair, mixed ones too."""
    case = cases.load(name)
    lmp = in_process(make_lmp, tmp_path, case, 0)
    if not hasattr(lmp, "extract_pair"):
        pytest.skip("this LAMMPS Python module has no extract_pair (before 29 Aug 2024)")
    want = cases.pair_coeffs(case)
    n = len(case["types"]) + 1
    for k, key in enumerate(("D", "a", "b", "gamma")):
        got = np.array(lmp.extract_pair(key))[:n, :n]
        np.testing.assert_array_equal(got[1:, 1:], want[1:, 1:, k], err_msg=key)
