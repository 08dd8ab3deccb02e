"""Force-style tests as data: every case of ``tests/force_styles/*.yaml`` through one driver.

Like LAMMPS's ``unittest/force-styles``: a case file holds the input (atoms from a lattice
spec and a seed, coefficients, run length) and reference numbers that
``force_styles/generate.py`` computes with an independent numpy model of the physics
(``test_references_match_model`` keeps them from drifting away from it). Each case is run
as ``lmp`` decks built by ``force_styles.deck`` and checked against its references by
``force_styles/driver.py`` (which ``test_gpu_force_styles.py`` runs on ``lj/break/gpu``):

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

import numpy as np
import pytest

from force_styles import cases, deck
from force_styles.driver import (STATE, close, init_and_run, restart_round_trip, straight_runs,
                                  write_data_round_trip)
from force_styles.generate import Model, references
from ljbreak.potential import bond_energy, bond_force

NAMES = cases.names()
COMPARED = [n for n in NAMES if cases.load(n).get("compare_with")]
LAYOUTS = [pytest.param(newton, nprocs, id=f"newton-{newton}-{nprocs}rank")
           for nprocs in (1, 2) for newton in ("on", "off")]


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """Cached runs of a case straight through (:func:`force_styles.driver.straight_runs`)."""
    return straight_runs(tmp_path_factory)


@pytest.mark.python_only
@pytest.mark.parametrize("name", NAMES)
def test_references_match_model(name):
    """The references in the file are what the generator's model gives today.

    Within a tenth of the case's ``epsilon``, measured as the driver measures (relative to
    the largest entry): the model's sums round differently with the numpy version (numpy
    2.4.6 moves the damped and hot cases, hundreds of steps, by up to 0.07 epsilon from
    the files' numbers, 1.9e-12 absolute in one released energy), and a drift that small
    cannot hide a LAMMPS error the driver's ``epsilon`` would catch.
    """
    case = cases.load(name)
    for key, want in references(case).items():
        close(case[key], want, case["epsilon"] / 10, key)


@pytest.mark.parametrize("newton,nprocs", LAYOUTS)
@pytest.mark.parametrize("name", NAMES)
def test_init_and_run(straight, name, newton, nprocs):
    """First setup and the state after the run equal the model's, in every layout."""
    init_and_run(straight, name, newton, nprocs)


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
    """``run K; write_restart`` + (new process) ``read_restart; run N-K``: the same end state
    (:func:`force_styles.driver.restart_round_trip`)."""
    restart_round_trip(straight, tmp_path, name, nprocs)


@pytest.mark.parametrize("name", NAMES)
def test_write_data_round_trip(straight, tmp_path, name):
    """``write_data`` keeps the coefficients to the last bit, not the bonds
    (:func:`force_styles.driver.write_data_round_trip`)."""
    write_data_round_trip(straight, tmp_path, name)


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
