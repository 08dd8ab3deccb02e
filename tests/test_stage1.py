"""Stage 1 of inputs/soil_layer.in on its own step dt_stack.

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

from ljbreak.logio import log_text, timings
from ljbreak.record import read_record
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
        self.log = log_text(folder / "out" / "log.lammps")
        self.record = read_record(folder / "out")
        self.restart = next(self.cache.glob("stage1-*.restart"))

    def rest(self, part):
        """The record's settle-to-rest event of stacking part ``part`` (1a or 1b)."""
        found = self.record.rest(part)
        assert found, self.record.events
        return found

    @property
    def density(self):
        """The packing's density relative to a perfect one, N h a/(W y_max)."""
        return self.record.last("packing")["density"]

    def summary(self):
        """What the record says of the stacking: both parts at rest, and the packing."""
        return [self.rest("1a"), self.rest("1b"), self.record.last("packing")]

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
    assert float(p.record.given["dt_stack"]) == 0.02 and float(p.record.given["dt"]) == 0.005
    assert len(re.findall(r"^Fix halt condition", p.log, re.M)) == 2
    for part in ("1a", "1b"):
        assert 0 <= p.rest(part)["ke"] < KE_REST


@pytest.mark.parametrize("seed", SEEDS)
def test_obstacle_carries_the_weight(packings, seed):
    p = packings["new", seed]
    for part, weight in (("1a", N * M * G * STACK_FACTOR), ("1b", N * M * G)):
        assert p.rest(part)["reaction"] == pytest.approx(weight, rel=1e-4)


@pytest.mark.parametrize("seed", SEEDS)
def test_packing_is_dense(packings, seed):
    p = packings["new", seed]
    assert 0 < p.density < 1
    z = p.coordination()
    assert 4 < z <= 6 - 4 / ROWS


def test_packing_as_good_as_the_old_step(packings):
    """Mean density and coordination of the dt_stack packings within the seed spread of dt's."""
    def mean(name, fn):
        return sum(fn(packings[name, s]) for s in SEEDS) / len(SEEDS)

    def density(p):
        return p.density

    assert mean("new", density) == pytest.approx(mean("old", density), abs=DENSITY_TOL)
    assert mean("new", Packing.coordination) == pytest.approx(mean("old", Packing.coordination),
                                                              abs=COORDINATION_TOL)
    # and it is cheaper: fewer stacking steps for every seed
    steps = {k: sum(t.steps for t in timings(p.log)) for k, p in packings.items()}
    for seed in SEEDS:
        assert steps["new", seed] < steps["old", seed] / 2


def reused(outdir, restart):
    """The stage-1 run in ``outdir`` found ``restart`` in the cache and computed nothing."""
    rec = read_record(outdir)
    return rec.completed and rec.stage1 == str(restart) and not rec.stage1_computed


def test_cache_key_has_dt_stack_not_dt(packings, tmp_path):
    p = packings["new", SEEDS[0]]
    assert "_dts0.02_" in p.restart.name and "_dt0.005" not in p.restart.name
    digest = hashlib.sha256(p.restart.read_bytes()).hexdigest()
    assert Path(f"{p.restart}.sha256").read_text().split()[0] == digest
    # another stage-2 step: the same packing
    rc, output = run_deck({"stage": 1, "seed": SEEDS[0], "dt": 0.004, "outdir": tmp_path / "o",
                           "cache": p.cache})
    assert rc == 0 and reused(tmp_path / "o", p.restart), output[-2000:]
    # a stiffer stage-2 bond (D > D_stack): still the same packing (stage 1 bonds at D_stack)
    rc, output = run_deck({"stage": 1, "seed": SEEDS[0], "D": 1.4, "outdir": tmp_path / "o2",
                           "cache": p.cache})
    assert rc == 0 and reused(tmp_path / "o2", p.restart), output[-2000:]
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
    log = log_text(tmp_path / "o" / "log.lammps")
    assert re.findall(r"^ *Created (\d+) atoms", log, re.M)[0] == str(2 * round(W / 0.5))
