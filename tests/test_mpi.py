"""Rank count, processor grid and newton setting do not change the physics.

A notched 2D strip is pulled apart at constant velocity until a crack runs
from the notch (over a hundred bonds break, many of them across subdomain
boundaries). Eight runs: 1 rank, 2 ranks, 4 ranks as 4x1 and as 2x2, each
with newton pair on and off. They must agree on the bond counts at every
thermo step exactly, and on the final positions to within round-off.
"""

import numpy as np
import pytest

from ljbreak_testlib import (THERMO_EXACT, read_dump, run_deck, tension_commands, tension_specimen,
                             write_data)

SPEC = tension_specimen("2d-strip")
PULL = 0.1  # grip speed, each way
NSTEPS, THERMO_EVERY = 2000, 20

# name: (ranks, processors grid, newton)
CONFIGS = {
    "1-on": (1, None, "on"),
    "1-off": (1, None, "off"),
    "2-on": (2, "2 1 1", "on"),
    "2-off": (2, "2 1 1", "off"),
    "4x1-on": (4, "4 1 1", "on"),
    "4x1-off": (4, "4 1 1", "off"),
    "2x2-on": (4, "2 2 1", "on"),
    "2x2-off": (4, "2 2 1", "off"),
}
REFERENCE = "1-on"

# Positions differ between layouts only through the order in which pair
# forces are summed (neighbour lists and ghost sets differ; newton off
# computes boundary pairs on both ranks). That round-off, ~1e-16 per step,
# grows through the dynamics and each break. Measured over this run: at most
# 1.0e-13 between any two of the eight layouts, on both builds (the first
# break is at step 700, 164 bonds are broken at the end; pulling half as
# fast over 4000 steps gave 3.2e-13). 1e-10 leaves a margin of 1000 for
# other compilers and loads, and is far below what one break decided in a
# different step causes: the force jump |f(b)| = 2.7 D/a moves an atom by
# ~|f(b)| dt^2 = 7e-5 in the next step alone.
POSITION_TOL = 1e-10


def strip_deck(procs, newton):
    """Deck of the strip fracture run, on the grid ``procs`` with ``newton``."""
    return "\n".join([
        "units lj",
        "dimension 2",
        f"boundary {SPEC['boundary']}",
        "atom_style atomic",
        f"newton {newton}",
        f"processors {procs}" if procs else "",
        "read_data strip.data",
        "pair_style lj/break",
        "pair_coeff * * 1.0 1.0 gamma 0.5",
        tension_commands(SPEC, PULL, gamma=0.5),
        "compute p all pair lj/break",
        "thermo_style custom step c_p[1] c_p[2] c_p[3] c_p[4]",
        THERMO_EXACT,
        f"thermo {THERMO_EVERY}",
        "timestep 0.005",
        f"run {NSTEPS}",
        "write_dump all custom final.dump id x y z modify sort id format float %.17g",
    ])


@pytest.fixture(scope="module")
def strip_runs(tmp_path_factory):
    """Run every configuration once; name -> (thermo rows, final dump columns)."""
    runs = {}
    for name, (nprocs, procs, newton) in CONFIGS.items():
        path = tmp_path_factory.mktemp(f"strip-{name}")
        write_data(path / "strip.data", SPEC["x"], SPEC["lo"], SPEC["hi"], types=SPEC["types"],
                   ntypes=3)
        result = run_deck(path, strip_deck(procs, newton), nprocs=nprocs)
        assert result.returncode == 0, f"{name}: {result.output[-2000:]}"
        runs[name] = (result.thermo(), read_dump(path / "final.dump"))
    return runs


def test_reference_run_fractures(strip_runs):
    """Design check: the run starts intact; the crack starts late and breaks over 100 bonds."""
    rows, _ = strip_runs[REFERENCE]
    assert [row["Step"] for row in rows] == list(range(0, NSTEPS + 1, THERMO_EVERY))
    broken = np.array([row["c_p[2]"] for row in rows])
    assert broken[0] == 0 and broken[-1] >= 100
    assert np.count_nonzero(broken == 0) > 20  # loading phase before the first break
    assert np.count_nonzero(np.diff(broken)) > 20  # the crack grows over many rows
    assert all(row["c_p[1]"] + row["c_p[2]"] == row["c_p[4]"] for row in rows)


@pytest.mark.parametrize("name", [n for n in CONFIGS if n != REFERENCE])
def test_counts_identical_every_thermo_step(strip_runs, name):
    """Intact, broken, formed bonds agree exactly at every thermo step; released energy nearly."""
    ref, got = strip_runs[REFERENCE][0], strip_runs[name][0]
    assert [row["Step"] for row in got] == [row["Step"] for row in ref]
    for column in ("c_p[1]", "c_p[2]", "c_p[4]"):
        assert [row[column] for row in got] == [row[column] for row in ref], column
    np.testing.assert_allclose([row["c_p[3]"] for row in got], [row["c_p[3]"] for row in ref],
                               rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("name", [n for n in CONFIGS if n != REFERENCE])
def test_final_positions_agree(strip_runs, name):
    """Final positions by atom ID agree within POSITION_TOL (round-off of summation order)."""
    ref, got = strip_runs[REFERENCE][1], strip_runs[name][1]
    np.testing.assert_array_equal(got["id"], ref["id"])
    spread = max(np.max(np.abs(got[k] - ref[k])) for k in ("x", "y"))
    assert spread < POSITION_TOL, f"max |dx| = {spread:.3g}"
