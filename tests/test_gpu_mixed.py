"""Mixed precision (``scripts/setup.sh gpu mixed``): break statistics, not trajectories.

In mixed precision the device computes pair distances and forces in single
precision (accumulating in double), so trajectories part from the double
ones within a few hundred steps of a hot lattice. What must agree is the
statistics of breaking: a 2D lattice heated far above its bond strength,
one run per seed, double against mixed on the same seeds; the mean number of
broken bonds must agree within three standard errors of the seed-to-seed
spread (both precisions' spreads combined).

And each break must be one decision for both ends of the bond: the two rows
of a bond across the periodic boundary see differently rounded images of the
partner, so their ends used to break in different steps.
"""

import subprocess
from pathlib import Path

import numpy as np
import pytest

from ljbreak.logio import log_text
from ljbreak_testlib import (HANG, LOAD_LINE, THERMO_EXACT, all_thermo_rows, child_env,
                             gpu_deck_head, hex_lattice_box, mpirun_prefix)

REPO = Path(__file__).resolve().parents[1]
MIXED = REPO / "build" / "lammps-gpu" / "mixed" / "lmp"
MIXED_PLUGIN = REPO / "build" / "gpu-mixed" / "ljbreakplugin.so"

pytestmark = [
    pytest.mark.flavor("gpu", reason="scripts/setup.sh gpu builds it"),
    # not a flavour: a second build of it, made only on request
    pytest.mark.skipif(not (MIXED.exists() and MIXED_PLUGIN.exists()),
                       reason="needs the mixed-precision build (scripts/setup.sh gpu mixed)"),
]

SEEDS = (11, 23, 37, 41, 53, 67)

HOT_LATTICE = hex_lattice_box(24, 14) + """
pair_style lj/break
pair_coeff 1 1 1.0 1.0
compute net all pair lj/break
thermo_style custom step pe c_net[1] c_net[2] c_net[3]
{thermo}
thermo 500
velocity all create 0.5 {seed} loop geom
fix 1 all nve
fix 2 all enforce2d
run 3000
"""


def broken_bonds(tmp_path, prec, seed):
    """Bonds broken after 3000 steps of the hot lattice on the device in precision ``prec``."""
    folder = tmp_path / f"{prec}-{seed}"
    folder.mkdir()
    (folder / "in.hot").write_text("\n".join([
        LOAD_LINE, gpu_deck_head(),
        HOT_LATTICE.replace("{thermo}", THERMO_EXACT).replace("{seed}", str(seed))]))
    env = {**child_env(), "LJBREAK_GPU_PREC": prec}
    proc = subprocess.run([str(REPO / "scripts" / "with-lammps"), "gpu", "lmp", "-in", "in.hot",
                           "-log", "log.lammps", "-nocite"], cwd=folder, capture_output=True,
                          text=True, timeout=HANG, stdin=subprocess.DEVNULL, env=env)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    assert f"{'Mixed' if prec == 'mixed' else 'Double'} Precision" in proc.stdout
    rows = all_thermo_rows(log_text(folder / "log.lammps"))
    return rows[-1]["c_net[2]"], rows[-1]["c_net[1]"] + rows[-1]["c_net[2]"], rows[-1]["PotEng"]


def test_break_statistics_agree(tmp_path):
    results = {prec: [broken_bonds(tmp_path, prec, seed) for seed in SEEDS]
               for prec in ("double", "mixed")}
    double = np.array([r[0] for r in results["double"]])
    mixed = np.array([r[0] for r in results["mixed"]])
    formed = {r[1] for prec in results for r in results[prec]}
    assert formed == {24 * 28 * 3}, "the intact lattice has three bonds per atom"
    assert double.min() > 100, "the lattice must break substantially"
    se = np.sqrt(double.var(ddof=1) / len(SEEDS) + mixed.var(ddof=1) / len(SEEDS))
    assert abs(mixed.mean() - double.mean()) <= 3 * se, (
        f"broken bonds: double {double.tolist()}, mixed {mixed.tolist()}, se {se:.3g}")
    # and the trajectories do part: mixed is not double in disguise
    assert all(m[2] != d[2] for m, d in zip(results["mixed"], results["double"]))


# Far from the origin (x ~ 16400, y ~ 16400) a coordinate's single-precision rounding is
# 2e-3, so the image x +- L of a ghost rounds differently on the two rows of a bond across
# the periodic boundary; the ranks split the box in x, so on 2 ranks those bonds are also
# bonds between ranks. Two ways of breaking: the lattice heated far above its bond strength,
# and pulled slowly in x (a bond's length then moves by less than the two rows' disagreement
# in a step). Thermo every step: each broken bond recorded by both ends, i.e. the per-atom
# broken counts sum to twice the broken bonds. Before the breaks were reconciled
# (commit 0ad6b18's plugin) each scene had steps with a bond broken at one end only, on 1
# and on 2 ranks alike: heated 630 and 1398, pulled 1550, 1551 and 1857 (PoCL 3.1).
TWO_SIDED = """
units lj
dimension 2
boundary p p p
atom_modify map array
processors * 1 1
lattice hex 1.1547005383792517
region box block 14200 14216 8200 8210 -0.5 0.5
create_box 1 box
create_atoms 1 box
mass 1 1.0
pair_style lj/break
pair_coeff 1 1 1.0 1.0
compute net all pair lj/break
compute dmg all lj/break/atom
compute ends all reduce sum c_dmg[2]
thermo_style custom step c_net[1] c_net[2] c_ends
{thermo}
thermo 1
velocity all create {temp} 5 loop geom
fix 1 all nve
fix 2 all enforce2d
{pull}
run {steps}
"""
SCENES = {"heated": dict(temp=0.5, pull="", steps=2000),
          "pulled": dict(temp=0.01, pull="fix 3 all deform 1 x erate 0.01 remap x", steps=2600)}


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("scene", sorted(SCENES))
def test_breaks_are_two_sided(tmp_path, scene, nprocs):
    deck = TWO_SIDED.replace("{thermo}", THERMO_EXACT)
    for key, value in SCENES[scene].items():
        deck = deck.replace("{" + key + "}", str(value))
    (tmp_path / "in.sym").write_text("\n".join([LOAD_LINE, gpu_deck_head(), deck]))
    env = {**child_env(), "LJBREAK_GPU_PREC": "mixed"}
    proc = subprocess.run([str(REPO / "scripts" / "with-lammps"), "gpu", *mpirun_prefix(nprocs),
                           "lmp", "-in", "in.sym", "-log", "log.lammps", "-nocite"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=HANG,
                          stdin=subprocess.DEVNULL, env=env)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    assert "Mixed Precision" in proc.stdout
    assert f"{nprocs} by 1 by 1 MPI processor grid" in proc.stdout
    rows = all_thermo_rows(log_text(tmp_path / "log.lammps"))
    assert len(rows) == SCENES[scene]["steps"] + 1
    one_sided = [int(r["Step"]) for r in rows if r["c_ends"] != 2 * r["c_net[2]"]]
    assert not one_sided, f"steps with bonds broken at one end only: {one_sided}"
    assert {r["c_net[1]"] + r["c_net[2]"] for r in rows} == {16 * 20 * 3}
    assert rows[-1]["c_net[2]"] > 100, "the lattice must break substantially"
