"""Mixed precision (``scripts/setup.sh gpu mixed``): break statistics, not trajectories.

In mixed precision the device computes pair distances and forces in single
precision (accumulating in double), so trajectories part from the double
ones within a few hundred steps of a hot lattice. What must agree is the
statistics of breaking: a 2D lattice heated far above its bond strength,
one run per seed, double against mixed on the same seeds; the mean number of
broken bonds must agree within three standard errors of the seed-to-seed
spread (both precisions' spreads combined).
"""

import subprocess
from pathlib import Path

import numpy as np
import pytest

from ljbreak_testlib import (HANG, LOAD_LINE, THERMO_EXACT, all_thermo_rows, child_env,
                             gpu_deck_head, hex_lattice_box)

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
    rows = all_thermo_rows((folder / "log.lammps").read_text())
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
