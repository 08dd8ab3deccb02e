"""Stage 1 of inputs/soil_layer.in on its own step dt_stack (issue 12, section 3).

Stage 1 only has to deliver a packing at rest, so it runs at dt_stack (0.4 of the stage-1
bound, at most 0.02: 4x the stage-2 step) instead of dt. At the small size (W = 100, H = 10,
12 rows, N = 1200, g = 0.02), for two jitter seeds, the cheaper packing is checked against
what a packing must be: both stacking parts end by the kinetic-energy criterion; the
obstacle carries the whole weight N m g (stack_factor N m g in 1a); the relative density is
below 1 (a perfect triangular packing) and the soil-soil coordination of the lj/break
network above the isostatic 2d = 4 and at most 6 - 4/nrows; and against the packing of the
old step (dt_stack = dt = 0.005) of the same seeds: mean density and coordination within
2.5 seed-to-seed standard deviations as measured by bench/stage1.py (density sd 0.011,
coordination sd 0.08, small size, 3 seeds; docs/savings.md). The cache contract: the key
names dt_stack and not dt (a run that differs only in dt reuses the packing), the SHA-256
lies beside the restart, a 2-rank run computes the same packing, bad dt_stack values stop
with their message before anything is written.
"""

import hashlib
import math
import re
from pathlib import Path

import pytest

from ljbreak_testlib import new_lammps
from ljbreak_sweeplib import soil_deck

W, H, G, M, STACK_FACTOR, KE_REST = 100, 10, 0.02, 1.0, 10, 1e-12
ROWS = round(H / (math.sqrt(3) / 2))
N = ROWS * W
SEEDS = (2718281, 1618033)
#: 2.5 seed-to-seed standard deviations (bench/stage1.py, small size, 3 seeds)
DENSITY_TOL, COORDINATION_TOL = 2.5 * 0.011, 2.5 * 0.08


def run_deck(variables, nprocs=1):
    p = soil_deck({"size": "small", **variables}, nprocs=nprocs)
    return p.returncode, p.stdout + p.stderr


class Packing:
    def __init__(self, folder, variables, nprocs=1):
        self.cache = folder / "cache"
        rc, self.output = run_deck({"stage": 1, "outdir": folder / "out", "cache": self.cache, **variables},
                                   nprocs)
        assert rc == 0, self.output[-2000:]
        self.log = (folder / "out" / "log.lammps").read_text()
        self.restart = next(self.cache.glob("stage1-*.restart"))

    def value(self, prefix, key):
        m = re.search(rf"^{re.escape(prefix)}.*?{re.escape(key)} = ([-0-9.eE+]+)", self.log, re.M)
        assert m, prefix
        return float(m.group(1))

    def summary(self):
        return [l for l in self.log.splitlines() if re.match(r"soil_layer: stage 1(a|b| packing)", l)]

    def coordination(self):
        """Soil-soil bonds per soil particle of the lj/break network on this packing."""
        lmp = new_lammps()
        for c in [f"read_restart {self.restart}", "group soil type 1", "group obstacle type 2",
                  "neigh_modify exclude type 2 2", "pair_style lj/break", "pair_coeff * * 1.0 1.0",
                  "compute dmg all lj/break/atom", "compute zs soil reduce sum c_dmg[1]",
                  "compute zo obstacle reduce sum c_dmg[1]", "thermo_style custom step c_zs c_zo",
                  "run 0"]:
            lmp.command(c)
        z = (lmp.extract_compute("zs", 0, 0) - lmp.extract_compute("zo", 0, 0)) / N
        lmp.close()
        return z


@pytest.fixture(scope="module")
def packings(tmp_path_factory):
    """Shipped dt_stack and the old step, for each seed."""
    out = {}
    for seed in SEEDS:
        for name, extra in (("new", {}), ("old", {"dt_stack": 0.005})):
            out[name, seed] = Packing(tmp_path_factory.mktemp(f"{name}{seed}"), {"seed": seed, **extra})
    return out


@pytest.mark.parametrize("seed", SEEDS)
def test_stacking_ends_at_rest(packings, seed):
    p = packings["new", seed]
    assert "time step dt_stack = 0.02 (stage 2: dt = 0.005)" in p.log
    assert len(re.findall(r"^Fix halt condition", p.log, re.M)) == 2
    for part in ("1a", "1b"):
        assert 0 <= p.value(f"soil_layer: stage {part} at rest", "KE/N") < KE_REST


@pytest.mark.parametrize("seed", SEEDS)
def test_obstacle_carries_the_weight(packings, seed):
    p = packings["new", seed]
    for part, weight in (("1a", N * M * G * STACK_FACTOR), ("1b", N * M * G)):
        assert p.value(f"soil_layer: stage {part} at rest", "obstacle reaction") == pytest.approx(weight, rel=1e-4)


@pytest.mark.parametrize("seed", SEEDS)
def test_packing_is_dense(packings, seed):
    p = packings["new", seed]
    density = p.value("soil_layer: stage 1 packing", "N h a/(W y_max)")
    assert 0 < density < 1
    z = p.coordination()
    assert 4 < z <= 6 - 4 / ROWS


def test_packing_as_good_as_the_old_step(packings):
    """Mean density and coordination of the dt_stack packings within the seed spread of dt's."""
    def mean(name, fn):
        return sum(fn(packings[name, s]) for s in SEEDS) / len(SEEDS)

    def density(p):
        return p.value("soil_layer: stage 1 packing", "N h a/(W y_max)")

    assert mean("new", density) == pytest.approx(mean("old", density), abs=DENSITY_TOL)
    assert mean("new", Packing.coordination) == pytest.approx(mean("old", Packing.coordination),
                                                              abs=COORDINATION_TOL)
    # and it is cheaper: fewer stacking steps for every seed
    steps = {k: sum(int(s) for s in re.findall(r"for (\d+) steps", p.log)) for k, p in packings.items()}
    for seed in SEEDS:
        assert steps["new", seed] < steps["old", seed] / 2


def test_cache_key_has_dt_stack_not_dt(packings, tmp_path):
    p = packings["new", SEEDS[0]]
    assert "_dts0.02_" in p.restart.name and "_dt0.005" not in p.restart.name
    digest = hashlib.sha256(p.restart.read_bytes()).hexdigest()
    assert Path(f"{p.restart}.sha256").read_text().split()[0] == digest
    # another stage-2 step: the same packing
    rc, output = run_deck({"stage": 1, "seed": SEEDS[0], "dt": 0.004, "outdir": tmp_path / "o",
                           "cache": p.cache})
    assert rc == 0 and "exists already, nothing to do" in output
    # a stiffer stage-2 bond (D > D_stack): still the same packing (stage 1 bonds at D_stack)
    rc, output = run_deck({"stage": 1, "seed": SEEDS[0], "D": 1.4, "outdir": tmp_path / "o2",
                           "cache": p.cache})
    assert rc == 0 and "exists already, nothing to do" in output
    assert packings["old", SEEDS[0]].restart.name != p.restart.name


def test_two_ranks_compute_the_same_packing(packings, tmp_path):
    two = Packing(tmp_path, {"seed": SEEDS[0]}, nprocs=2)
    assert two.summary() == packings["new", SEEDS[0]].summary()


@pytest.mark.parametrize("value, message", [
    ("0", "dt_stack = 0: the stage-1 time step must be > 0"),
    ("-0.01", "dt_stack = -0.01: the stage-1 time step must be > 0"),
    ("0.06", "dt_stack = 0.06: the stage-1 time step must be > 0 and below the stage-1 bound 0.0523"),
    ("1,5", "dt_stack = 1,5: not a number"),
])
def test_bad_dt_stack_stops_before_writing(tmp_path, value, message):
    rc, output = run_deck({"dt_stack": value, "outdir": tmp_path / "o", "cache": tmp_path / "c"})
    assert rc == 1
    assert f"ERROR: soil_layer.in: {message}" in output
    assert not (tmp_path / "o").exists() and not (tmp_path / "c").exists()


def test_fine_particles_are_created_in_one_plane(tmp_path):
    """At a = 0.5 the 2D box's z range [-0.5, 0.5) holds two lattice planes; LAMMPS 2021 filled
    both, which doubled the obstacle. One plane: obstacle_rows x W/a obstacle particles."""
    rc, output = run_deck({"stage": 1, "a": 0.5, "outdir": tmp_path / "o", "cache": tmp_path / "c"})
    assert rc == 0, output[-2000:]
    log = (tmp_path / "o" / "log.lammps").read_text()
    assert re.findall(r"^ *Created (\d+) atoms", log, re.M)[0] == str(2 * round(W / 0.5))
