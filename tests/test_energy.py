"""Energy bookkeeping: KE + PE - c_ID[3] is conserved in NVE, also while bonds break.

A break removes the bond energy Pi(r) from PE and adds -Pi(r) to the
released energy c_ID[3], so E = KE + PE - c_ID[3] is continuous. What is
left is discretisation error. The force jumps from f(b) (~ -2.7 D/a) to 0
at a break, and velocity Verlet integrates that jump with a first-order
error of about |f(b)| v_r dt / 2 per break (v_r: the pair's separation
speed), always of the same sign; so the drift of E is proportional to dt
and to the number of breaks. Without breaks the usual second-order error
remains.
"""

import numpy as np
import pytest

from ljbreak_testlib import global_vector

CASES = [pytest.param(2, True, id="2d-periodic"), pytest.param(3, False, id="3d-free")]


def hot_lattice(make_lmp, dim, periodic, temperature, dt, gamma=0.0):
    """A lattice at spacing a = 1 with random velocities, NVE, every nearest pair bonded.

    2D: hex lattice 20 x 12 cells (480 atoms). 3D: fcc 4 x 4 x 4 cells
    (256 atoms periodic; 365 in the free cluster, which has shrink-wrapped
    boundaries and so keeps the atoms on the upper faces). Total momentum
    is zero.
    """
    if dim == 2:
        lattice, region = "hex 1.1547005383792515", "0 20 0 12 -0.5 0.5"
        boundary = "p p p" if periodic else "s s p"
    else:
        lattice, region = "fcc 1.4142135623730951", "0 4 0 4 0 4"
        boundary = "p p p" if periodic else "s s s"
    lmp = make_lmp()
    lmp.commands_string("\n".join([
        "units lj",
        f"dimension {dim}",
        f"boundary {boundary}",
        "atom_style atomic",
        f"lattice {lattice}",
        f"region box block {region}",
        "create_box 1 box",
        "create_atoms 1 box",
        "mass 1 1.0",
        "pair_style lj/break",
        f"pair_coeff 1 1 1.0 1.0 gamma {gamma}" if gamma else "pair_coeff 1 1 1.0 1.0",
        "comm_modify vel yes" if gamma else "",
        "neighbor 0.3 bin",
        "neigh_modify every 1 delay 0 check yes",
        # zero total momentum; a free cluster also gets zero angular momentum
        f"velocity all create {temperature} 4928459 mom yes rot {'no' if periodic else 'yes'}"
        " dist gaussian",
        "fix nve all nve",
        "fix 2d all enforce2d" if dim == 2 else "",
        "compute p all pair lj/break",
        # total momentum: a conserved quantity of pairwise forces
        *[f"variable p{c} equal vcm(all,{c})*mass(all)" for c in "xyz"],
        "thermo_style custom step ke pe",
        "thermo_modify norm no",
        f"timestep {dt}",
        "run 0",
    ]))
    return lmp


def energy_series(lmp, steps, every):
    """Run ``steps`` steps; after every ``every`` steps (and at the start) record the state.

    Returns
    -------
    dict of str to numpy.ndarray
        ``E`` (KE + PE - released), ``released``, ``broken``, ``p`` (total
        momentum, one row per record).
    """
    out = {"E": [], "released": [], "broken": [], "p": []}
    for k in range(steps // every + 1):
        if k:
            lmp.command(f"run {every}")
        c = global_vector(lmp, "p")
        out["E"].append(lmp.get_thermo("ke") + lmp.get_thermo("pe") - c[2])
        out["released"].append(c[2])
        out["broken"].append(c[1])
        out["p"].append([lmp.extract_variable(f"p{c}") for c in "xyz"])
    return {key: np.array(value) for key, value in out.items()}


@pytest.mark.parametrize("dim,periodic", CASES)
def test_energy_with_breaking_conserved_to_first_order_in_dt(make_lmp, dim, periodic):
    """Hot lattice (T = 1): 2.5-4 breaks per atom in t = 5; the drift of E halves with dt.

    Measured (both cases, dt = 0.005, 0.0025, 0.00125): drift per break
    ~0.0083, 0.0041, 0.0021 (2D) and ~0.0071, 0.0035, 0.0017 (3D), i.e.
    ~1.6 dt, positive, with successive ratios 0.49-0.50. Asserted: positive
    drift, ratio < 0.6 for each halving, drift per break below
    |f(b)| v_r dt / 2 with v_r = 2.5 (3.4 dt; mean v_r measured ~1.2), and
    the drift is below 2% of the released energy, which E must subtract.
    """
    drifts = []
    for dt in (0.005, 0.0025, 0.00125):
        steps = int(round(5.0 / dt))
        lmp = hot_lattice(make_lmp, dim, periodic, 1.0, dt)
        s = energy_series(lmp, steps, steps // 10)
        breaks = s["broken"][-1]
        assert breaks > 2.0 * lmp.get_natoms()  # design: many bonds break
        drift = s["E"][-1] - s["E"][0]
        assert drift > 0
        assert drift / breaks < 3.4 * dt
        assert drift < 0.02 * s["released"][-1]
        drifts.append(drift)
    assert drifts[1] < 0.6 * drifts[0]
    assert drifts[2] < 0.6 * drifts[1]


@pytest.mark.parametrize("dim,periodic", CASES)
def test_intact_lattice_energy_drift_is_tiny(make_lmp, dim, periodic):
    """Cold lattice (T = 0.01): nothing breaks, E drifts by ~1e-5 per atom, second order in dt.

    Measured over t = 5: |drift| per atom 7e-6 (2D), 1.0e-5 (3D) at
    dt = 0.005 and 4 times less at dt = 0.0025. Asserted: below 1e-4 per
    atom (E is about -3 per atom in 2D, -4.7 in 3D), and ratio < 0.35 for
    the halving.
    """
    devs = []
    for dt in (0.005, 0.0025):
        lmp = hot_lattice(make_lmp, dim, periodic, 0.01, dt)
        steps = int(round(5.0 / dt))
        s = energy_series(lmp, steps, steps // 20)
        assert np.all(s["broken"] == 0) and np.all(s["released"] == 0)
        dev = np.max(np.abs(s["E"] - s["E"][0])) / lmp.get_natoms()
        assert dev < 1e-4
        devs.append(dev)
    assert devs[1] < 0.35 * devs[0]


@pytest.mark.parametrize("dim,periodic", CASES)
def test_damping_dissipates_energy_and_keeps_momentum_zero(make_lmp, dim, periodic):
    """gamma = 0.5 on a hot lattice: E decreases between every two thermo rows, p stays 0.

    Rows every 20 steps over 1000 steps; several hundred bonds break
    meanwhile, and their first-order energy error (~0.008 each, see above)
    must not outweigh the dissipation (measured: E falls by at least 0.38
    between rows). The damping force -gamma (v_ij . e_ij) e_ij is equal and
    opposite on the two atoms: the total momentum stays at its initial
    round-off (measured <= 2e-13).
    """
    lmp = hot_lattice(make_lmp, dim, periodic, 1.0, 0.005, gamma=0.5)
    s = energy_series(lmp, 1000, 20)
    assert s["broken"][-1] > 100
    assert np.all(np.diff(s["E"]) < 0), np.diff(s["E"]).max()
    assert s["E"][-1] < s["E"][0] - 0.3 * lmp.get_natoms()  # design: damping matters
    assert np.max(np.abs(s["p"])) < 1e-10
