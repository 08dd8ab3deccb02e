"""The soil-layer deck, inputs/soil_layer.in (docs/soil_layer.md), at its small size.

``-var size small`` is the default problem at half the linear size (scale 0.5):
W = 100, H = 10 (12 rows, N = 1200 soil particles), gap = 30, g = 0.02,
t_remove = 20, t_end = 70. The runs of this module, shared through fixtures:

* ``strong``: the default bond energy (``-var preset strong``, D = 1 = D_stack),
  1 rank, started from the inputs folder; it computes stage 1 into a fresh cache.
* ``weak``: ``-var preset weak`` (D = 0.2), 1 rank, reusing that cache.
* ``strong_np2``: as ``strong`` on 2 MPI ranks, computing its own stage 1.
* ``staged``: ``-var stage 1`` into a new cache, then ``-var stage 2`` from it.
* ``formed_95``: as ``strong`` from its cache, the network formed with ``-var bond_form 0.95``.

Expected values come from the problem's definition (N from W, H and a; the
weight N m g; the isostatic coordination 2d), never from the deck's own prints.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from ljbreak_testlib import FLAVOR
from ljbreak.dumpio import read_frames
from ljbreak.logio import log_text, parse_log
from ljbreak.postprocess import CRACK_MIN, summarize_run
from ljbreak.potential import B_OVER_A
from ljbreak.record import read_record
from ljbreak_sweeplib import DECK, soil_deck

INPUTS = DECK.parent

#: The small problem (scale 0.5 of the default), as the deck derives it.
A, M = 1.0, 1.0
W, H, GAP, G = 100.0, 10.0, 30.0, 0.02
STACK_FACTOR = 10.0
T_REMOVE, T_END = 20.0, 70.0
ROWS = round(H / (A * math.sqrt(3) / 2))          # 12 rows of a triangular packing
N = ROWS * round(W / A)                            # 1200 soil particles
KE_REST = 1e-12
PRESET_D = {"weak": "0.2", "medium": "0.7", "strong": "1"}

#: Relative tolerance of "weight equals reaction" (the spec's 1e-3).
REACTION_RTOL = 1e-3


def run_lmp(args, nprocs=1, cwd=None, timeout=900, screen=False):
    """Run the deck; return (returncode, stdout + stderr)."""
    proc = soil_deck(args, nprocs=nprocs, cwd=cwd, timeout=timeout,
                     args=[] if screen else ["-screen", "none"])
    return proc.returncode, proc.stdout + proc.stderr


class Run:
    """A finished run folder: its log, thermo blocks, the deck's record and dumps."""

    def __init__(self, outdir, returncode, output):
        self.outdir = Path(outdir)
        self.returncode = returncode
        self.output = output
        self.log = log_text(self.outdir / "log.lammps")
        self.record = read_record(self.outdir)

    def blocks(self):
        """Thermo blocks of the runs that ended, as (header, rows as float arrays)."""
        return [(b.columns, b.data) for b in parse_log(self.log).blocks if b.complete]

    def stage2(self):
        """Stage-2 thermo rows as a dict of columns, t = 0 .. t_end.

        The row at t_remove comes twice: before the removal (end of the first run)
        and after it (setup of the second). Column "pre" marks the rows of the first
        run (the layer fully supported).
        """
        blocks = [(h, r) for h, r in self.blocks() if "v_sag" in h]
        assert len(blocks) == 2, "expected the runs before and after t_remove"
        header = blocks[0][0]
        rows = np.vstack([r for _, r in blocks])
        cols = {name: rows[:, k] for k, name in enumerate(header)}
        cols["pre"] = np.arange(len(rows)) < len(blocks[0][1])
        return cols

    def frames(self):
        """Frames of frames.lammpstrj (the soil): list of (step, array id type x y z ...)."""
        return [(f.step, f.data) for f in read_frames(self.outdir / "frames.lammpstrj", item="ATOMS")]

    def obstacle(self):
        """obstacle.lammpstrj, the obstacle at t = 0: array id type x y z."""
        (frame,) = read_frames(self.outdir / "obstacle.lammpstrj", item="ATOMS")
        return frame.data

    def bonds(self):
        """Frames of bonds.lammpstrj: list of (step, array index id1 id2 dist eng)."""
        return [(f.step, f.data) for f in read_frames(self.outdir / "bonds.lammpstrj", item="ENTRIES")]


def deck_run(tmp_path_factory, name, args, nprocs=1, cwd=None):
    outdir = tmp_path_factory.mktemp(name) / "out"
    rc, output = run_lmp({"size": "small", "outdir": outdir, **args}, nprocs=nprocs, cwd=cwd)
    run = Run(outdir, rc, output)
    assert rc == 0, output[-3000:] + run.log[-3000:]
    return run


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")


@pytest.fixture(scope="module")
def strong(tmp_path_factory, cache):
    """The default problem (strong bonds) at the small size, run from inputs/ like a user."""
    before = sorted(p.name for p in INPUTS.iterdir())
    run = deck_run(tmp_path_factory, "strong", {"preset": "strong", "cache": cache}, cwd=INPUTS)
    run.inputs_before, run.inputs_after = before, sorted(p.name for p in INPUTS.iterdir())
    return run


@pytest.fixture(scope="module")
def weak(tmp_path_factory, cache, strong):
    return deck_run(tmp_path_factory, "weak", {"preset": "weak", "cache": cache})


@pytest.fixture(scope="module")
def strong_np2(tmp_path_factory):
    cache2 = tmp_path_factory.mktemp("cache_np2")
    return deck_run(tmp_path_factory, "strong_np2", {"preset": "strong", "cache": cache2},
                    nprocs=2)


@pytest.fixture(scope="module")
def staged(tmp_path_factory):
    cache3 = tmp_path_factory.mktemp("cache_staged")
    first = deck_run(tmp_path_factory, "stage1", {"preset": "strong", "cache": cache3, "stage": 1})
    second = deck_run(tmp_path_factory, "stage2", {"preset": "strong", "cache": cache3, "stage": 2})
    return cache3, first, second


# ------------------------------------------------------------------ stage 1

def test_stage1_reaches_rest(strong):
    """Both parts of stacking end by the kinetic-energy criterion, not by the time limit."""
    halts = [l for l in strong.log.splitlines() if l.startswith("Fix halt condition")]
    assert len(halts) == 2, halts
    for part in ("1a", "1b"):
        ke = strong.record.rest(part)["ke"]
        assert 0 <= ke < KE_REST
    # stage 2 starts static: the kinetic energy at t = 0 is that of a packing at rest
    s2 = strong.stage2()
    assert s2["KinEng"][0] / N < 10 * KE_REST


def test_weight_equals_obstacle_reaction(strong, weak):
    """At rest the obstacle carries the whole layer: -sum(fy on the obstacle) = N m g."""
    checks = [("1a", strong.record.rest("1a"), N * M * G * STACK_FACTOR),
              ("1b", strong.record.rest("1b"), N * M * G),
              ("t = 0", strong.record.last("network"), N * M * G),
              ("t_remove", strong.record.at_removal, N * M * G),
              ("2a", weak.record.rest("2a"), N * M * G),
              ("t_remove, weak", weak.record.at_removal, N * M * G)]
    for when, event, weight in checks:
        assert event["reaction"] == pytest.approx(weight, rel=REACTION_RTOL), when
    # and at every thermo step of stage 2 before t_remove (c_fobs = sum of fy = -reaction)
    for run in (strong, weak):
        s2 = run.stage2()
        before = s2["pre"]
        np.testing.assert_allclose(-s2["c_fobs"][before], N * M * G, rtol=REACTION_RTOL)


def test_no_particle_lost(strong, weak, strong_np2):
    """Every frame of every run holds all N soil particles, and the runs completed."""
    for run in (strong, weak, strong_np2):
        assert "Lost atoms" not in run.log
        assert (run.outdir / "COMPLETED").is_file()
        for step, data in run.frames():
            assert np.count_nonzero(data[:, 1] == 1) == N, step


def test_dense_packing(strong, record_property):
    """Mean soil-soil coordination of the stacked packing exceeds the isostatic 2d = 4.

    A rigid packing of frictionless disks in d = 2 needs on average at least 2d = 4
    contacts per particle (N d degrees of freedom against z N / 2 contact constraints);
    a loose or chain-like pile has fewer. A perfect triangular layer of n rows on a base
    has 6 - 4/n soil-soil bonds per particle (two surface rows with 4), the upper bound.
    Counted: intact soil-soil bonds of the network formed at t = 0, from the bond dump
    (pairs within b with negative energy), also checked against the deck's own count.
    """
    step, bonds = strong.bonds()[0]
    _, atoms = strong.frames()[0]
    assert step == 0
    atoms = np.vstack([atoms[:, :5], strong.obstacle()])
    types = dict(zip(atoms[:, 0].astype(int), atoms[:, 1].astype(int)))
    intact = bonds[bonds[:, 4] < 0]
    soil_soil = sum(types[int(i)] == 1 and types[int(j)] == 1 for i, j in intact[:, 1:3])
    z = 2 * soil_soil / N
    record_property("mean_coordination_soil_soil", z)
    print(f"mean soil-soil coordination at t = 0: {z:.4f} ({FLAVOR})")
    assert z > 4.0
    assert z <= 6 - 4 / ROWS + 1e-12
    deck_z = strong.record.last("network")["coordination"]
    assert deck_z == pytest.approx(z, abs=1e-4)


# ------------------------------------------------------------------ stage 2

def test_nothing_breaks_before_t_remove(strong, weak):
    for run in (strong, weak):
        s2 = run.stage2()
        before = s2["pre"]
        assert s2["Time"][before][-1] == T_REMOVE
        assert np.all(s2["c_net[2]"][before] == 0)
        assert np.all(s2["c_net[1]"][before] == s2["c_net[1]"][0])
        assert np.all(np.abs(s2["v_sag"][before]) < 1e-5)


def test_sag_grows_after_removal(strong, weak):
    for run in (strong, weak):
        s2 = run.stage2()
        sag = s2["v_sag"]
        after = ~s2["pre"]
        n = np.count_nonzero(after)
        early = sag[after][: n // 4].mean()
        late = sag[after][-n // 4:].mean()
        assert late > early + 0.5 * A
        assert sag[-1] > 1.0 * A


def test_energy_budget_conserved(strong):
    """E' = KE + PE - released stays constant in each part of stage 2 (NVE, no damping)."""
    s2 = strong.stage2()
    e = s2["v_ebud"]
    before, after = e[s2["pre"]], e[~s2["pre"]]
    scale = N * M * G * H          # potential energy of the layer's weight over its height
    assert np.ptp(before) < 1e-4 * scale        # measured: 0 to the printed digits
    assert np.ptp(after) < 1e-3 * scale         # measured: 1.2e-4 (fracture, velocity Verlet)


def bridged(atoms, bonds, a=A):
    """Whether intact bonds still join the two supports across the gap column.

    The column is the gap widened by 3a on each side; its atoms right and left of
    the gap edges (by more than a) sit on the remaining supports. A path of intact
    bonds inside the column between the two sides means no crack runs all the way
    through the layer at the gap: it spans the gap. Returns (bridged, intact bonds
    crossing the midline x = W/2).
    """
    xm, glo, ghi = W / 2, W / 2 - GAP / 2, W / 2 + GAP / 2
    ids = atoms[:, 0].astype(int)
    soil = atoms[:, 1] == 1
    x = dict(zip(ids, atoms[:, 2]))
    col = {i for i, s in zip(ids, soil) if s and glo - 3 * a <= x[i] <= ghi + 3 * a}
    parent = {i: i for i in col}

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    crossing = 0
    for i, j, eng in zip(bonds[:, 1].astype(int), bonds[:, 2].astype(int), bonds[:, 4]):
        if eng >= 0 or i not in col or j not in col:
            continue
        parent[find(i)] = find(j)
        crossing += (x[i] - xm) * (x[j] - xm) < 0
    left = {find(i) for i in col if x[i] < glo - a}
    right = {find(i) for i in col if x[i] > ghi + a}
    return bool(left & right), crossing


def test_weak_set_breaks_through(weak, record_property):
    """Weak bonds: breaking goes on after t_remove, the centre falls into the gap."""
    s2 = weak.stage2()
    broken = s2["c_net[2]"]
    assert np.all(np.diff(broken) >= 0)                  # irreversible
    after = ~s2["pre"]
    n = np.count_nonzero(after)
    assert broken[after][-1] > broken[after][n // 4] > 0  # still growing after the first quarter
    fraction = weak.record.result["broken_fraction"]
    sag = s2["v_sag"][-1]
    record_property("weak_broken_fraction", fraction)
    record_property("weak_sag", sag)
    assert sag > H                                      # fallen by more than its thickness
    (_, atoms), (_, bonds) = weak.frames()[-1], weak.bonds()[-1]
    spans, _ = bridged(atoms, bonds)
    assert not spans

def test_cracks_and_energies_of_the_weak_run(weak):
    """On the deck's weak run (which breaks through): every bond the plugin counts as broken
    is a broken soil-soil or soil-obstacle bond of the dumped network (nothing breaks before
    t_remove, so none is one to a removed particle), and the energies from the removal to
    t_end balance: work of gravity = kinetic + pair-energy change - energy released."""
    s = summarize_run(weak.outdir, write=False)
    assert s["broken_soil"] + s["broken_support"] == s["broken_bonds"] > 0
    assert s["longest_crack"] >= CRACK_MIN * s["layer_thickness"]
    assert s["crack_outcome"] == "broke-through" and s["any_bond_broken"] == "yes"
    balance = s["kinetic_end"] + s["elastic_change"] - s["released_after_removal"]
    # positions in the dump are single precision: the drop of the mean height to ~1e-6 relative
    assert s["work_gravity"] == pytest.approx(balance, rel=1e-3, abs=0.05)
    assert s["fracture_work"] == pytest.approx((6 / 13) ** 2 * 0.2 * s["broken_bonds"], rel=1e-12)


def test_strong_set_stays_connected(strong, record_property):
    """Strong bonds: at every frame after t_remove the layer still spans the gap."""
    s2 = strong.stage2()
    fraction = strong.record.result["broken_fraction"]
    record_property("strong_broken_fraction", fraction)
    record_property("strong_sag", s2["v_sag"][-1])
    assert 0 < s2["v_sag"][-1] < H / 2
    assert fraction < 0.05
    for (step, atoms), (bstep, bonds) in zip(strong.frames(), strong.bonds()):
        assert step == bstep
        spans, crossing = bridged(atoms, bonds)
        assert spans, step
        assert crossing >= ROWS // 2, step


def test_preset_bond_energies(strong, weak):
    """The presets set D (the record's parameters report it as the deck resolved it)."""
    for run, name in ((strong, "strong"), (weak, "weak")):
        assert run.record.given["preset"] == name and run.record.given["D"] == PRESET_D[name]


# ------------------------------------------------------------------ ranks, reuse, outputs

def test_one_and_two_ranks_agree(strong, strong_np2, record_property):
    """1 and 2 ranks: identical bond counts up to t_remove; late sag within tolerance.

    Up to t_remove the layer rests: nothing breaks on either rank count and the
    network formed from the packing is the same. After the opening, fracture is
    chaotic (a crack's path depends on round-off, which differs with the
    decomposition), so only ensemble-level quantities are compared: the mean sag
    over the last quarter of the run within 10 % (+ 0.1 a), and the final broken
    fraction within 0.02.
    """
    one, two = strong.stage2(), strong_np2.stage2()
    before1, before2 = one["pre"], two["pre"]
    np.testing.assert_array_equal(one["c_net[2]"][before1], two["c_net[2]"][before2])
    np.testing.assert_array_equal(one["c_net[1]"][before1], two["c_net[1]"][before2])
    n = np.count_nonzero(~one["pre"])
    late1, late2 = one["v_sag"][-n // 4:].mean(), two["v_sag"][-n // 4:].mean()
    record_property("late_sag_1rank", late1)
    record_property("late_sag_2ranks", late2)
    assert abs(late1 - late2) <= 0.1 * abs(late1) + 0.1 * A
    f1 = strong.record.result["broken_fraction"]
    f2 = strong_np2.record.result["broken_fraction"]
    assert abs(f1 - f2) <= 0.02


def test_stage2_from_cache_equals_uninterrupted_run(strong, staged):
    """stage 1 alone, then stage 2 from its restart, gives the uninterrupted run's result.

    Stage 2 always starts from the stage-1 restart file (the deck re-reads it even
    right after computing it), so the results agree to the last bit.
    """
    cache3, first, second = staged
    assert first.record.stage1_computed and not second.record.stage1_computed
    assert first.record.stage1 == second.record.stage1
    restarts = list(Path(cache3).glob("stage1-*.restart"))
    assert len(restarts) == 1
    assert not list(Path(cache3).glob("*.partial"))
    assert first.record.completed and first.record.given["stage"] == "1"
    assert first.record.result is None and (first.outdir / "COMPLETED").is_file()
    for name in ("frames.lammpstrj", "bonds.lammpstrj", "final.restart"):
        assert (strong.outdir / name).read_bytes() == (second.outdir / name).read_bytes(), name
    assert strong.stage2()["v_sag"].tolist() == second.stage2()["v_sag"].tolist()


def test_outputs_and_marker(strong):
    """Everything goes to outdir; the record holds the result; the marker is written last."""
    assert strong.inputs_before == strong.inputs_after        # nothing new in inputs/
    for name in ("log.lammps", "frames.lammpstrj", "obstacle.lammpstrj", "bonds.lammpstrj", "t0.restart",
                 "t_remove.restart", "final.restart", "record.jsonl", "COMPLETED"):
        assert (strong.outdir / name).is_file(), name
    rec = strong.record
    assert rec.completed and rec.given["preset"] == "strong"
    assert set(rec.result) == {"intact", "broken", "broken_fraction", "sag", "released"}
    assert rec.restarts == [str(strong.outdir / f) for f in ("t0.restart", "t_remove.restart",
                                                             "final.restart")]
    # (but the log, which LAMMPS ends with its wall time at exit, after the deck's last line)
    newest = max(p.stat().st_mtime_ns for p in strong.outdir.iterdir() if p.name != "log.lammps")
    assert (strong.outdir / "COMPLETED").stat().st_mtime_ns == newest
    frames = strong.frames()
    assert 30 <= len(frames) <= 60
    s2 = strong.stage2()
    assert np.allclose(np.diff(s2["Time"][s2["Time"] < T_REMOVE]), 0.5)


def test_rerun_into_finished_outdir_refuses(strong):
    log_before = log_text(strong.outdir / "log.lammps")
    rc, output = run_lmp({"size": "small", "outdir": strong.outdir,
                          "cache": strong.outdir.parent}, screen=True)
    assert rc != 0
    assert f"ERROR: soil_layer.in: outdir = {strong.outdir} already holds a run" in output
    assert log_text(strong.outdir / "log.lammps") == log_before


# ------------------------------------------------------------------ removal with drag

@pytest.fixture(scope="module")
def removals(tmp_path_factory, cache, strong):
    """The strong layer over a gap of 18, its centre removed at once, without and with a
    drag of about 2 m omega of the span's first bending mode (period ~20 here)."""
    common = {"preset": "strong", "cache": cache, "gap": 18}
    return (deck_run(tmp_path_factory, "instant", common),
            deck_run(tmp_path_factory, "dragged", {**common, "removal_drag": 0.6}))


def test_drag_removes_the_dynamic_overshoot(removals):
    """Suddenly unsupported, an undamped elastic span swings past its static sag (up to twice
    it); with the drag it creeps to that sag and stays (its peak is its final sag), and the
    undamped run's first swing exceeds 1.5 times it. The drag acts from t_remove on only."""
    instant, dragged = removals
    sag = [run.stage2() for run in removals]
    for s2 in sag:
        assert s2["c_net[2]"][-1] == 0                     # the strong layer stays intact
    np.testing.assert_array_equal(sag[0]["v_sag"][sag[0]["pre"]], sag[1]["v_sag"][sag[1]["pre"]])
    after = ~sag[1]["pre"]
    static = sag[1]["v_sag"][-1]
    assert sag[1]["v_sag"][after].max() <= 1.02 * static
    assert sag[0]["v_sag"][~sag[0]["pre"]].max() > 1.5 * static > 0
    assert "removal_drag=0.6" in dragged.log


# ------------------------------------------------------------------ the network's formation

@pytest.fixture(scope="module")
def formed_95(tmp_path_factory, cache, strong):
    """The strong run's packing (the same cache), its network formed with -var bond_form 0.95."""
    return deck_run(tmp_path_factory, "form95", {"preset": "strong", "cache": cache,
                                                 "bond_form": 0.95})


def test_bond_form_leaves_the_pairs_near_b_out(strong, formed_95):
    """The t = 0 network of the same packing: every pair within b by default, only those
    closer than 0.95 b with -var bond_form 0.95. Read from the bond dump at t = 0 (every pair
    within b with its distance and energy, energy < 0 for a bond): below F b bonds, above it
    (beyond a) energy 0, neither bond nor contact; so fewer bonds, and the deck's count says
    so. (The packing's longest pair is about 0.975 b: bond_form 0.98 would leave none out.)"""
    b = A * B_OVER_A
    assert np.array_equal(strong.frames()[0][1], formed_95.frames()[0][1])
    intact = {}
    for run, form in ((strong, 1.0), (formed_95, 0.95)):
        step, bonds = run.bonds()[0]
        assert step == 0
        r, e = bonds[:, 3], bonds[:, 4]
        clear = np.abs(r - form * b) > 1e-5        # the dump's 6 digits decide these
        assert np.all(e[clear & (r < form * b)] < 0)
        assert np.all(e[clear & (r > form * b)] == 0)
        intact[form] = np.count_nonzero(e < 0)
        assert run.stage2()["c_net[1]"][0] == intact[form]
        assert run.record.last("network")["intact"] == intact[form]
    _, bonds = strong.bonds()[0]
    r = bonds[:, 3]
    near_b = np.count_nonzero(r >= 0.95 * b)
    assert near_b >= 5                              # design: the packing has such pairs
    assert abs(intact[1.0] - intact[0.95] - near_b) <= np.count_nonzero(np.abs(r - 0.95 * b) <= 1e-5)
    assert intact[0.95] < intact[1.0]
    assert "bond_form=0.95" in formed_95.log and "bond_form=1 " in strong.log


# ------------------------------------------------------------------ bad inputs

BAD = [
    ({"D": 0}, "D = 0"),
    ({"D": -1}, "D = -1"),
    ({"a": 0}, "a = 0"),
    ({"gap": 100}, "gap = 100"),
    ({"gap": 150}, "gap = 150"),
    ({"gap": 0}, "gap = 0"),
    ({"H": 2.5}, "H = 2.5"),
    ({"dt": 0.1}, "dt = 0.1"),
    ({"g": 0}, "g = 0"),
    ({"t_end": 10}, "t_end = 10"),
    ({"seed": 0}, "seed = 0"),
    ({"preset": "brittle"}, "preset = brittle"),
    ({"size": "huge"}, "size = huge"),
    ({"stage": 3}, "stage = 3"),
    ({"stage": 2}, "stage = 2: no stage-1 restart"),
    ({"removal_drag": -1}, "removal_drag = -1"),
    ({"bond_form": 1.5}, "bond_form = 1.5: must be in (0, 1]"),
]


@pytest.mark.parametrize("args,message", BAD, ids=[m.split(":")[0].replace(" ", "") for _, m in BAD])
def test_bad_input_stops_before_writing(tmp_path, args, message):
    outdir, cache = tmp_path / "out", tmp_path / "cache"
    rc, output = run_lmp({"size": "small", "outdir": outdir, "cache": cache, **args},
                         cwd=tmp_path, screen=True)
    assert rc == 1, output[-2000:]
    assert f"ERROR: soil_layer.in: {message}" in output
    assert not outdir.exists() and not cache.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_dt_warning(tmp_path):
    """dt above 0.1 of the stability bound warns (then this run stops at stage = 2)."""
    rc, output = run_lmp({"size": "small", "outdir": tmp_path / "out", "cache": tmp_path / "c",
                          "dt": 0.02, "stage": 2}, screen=True)
    assert rc == 1
    assert "WARNING: soil_layer.in: dt = 0.02 is more than 0.1 of the stability bound" in output
    assert "ERROR: soil_layer.in: stage = 2: no stage-1 restart" in output


def test_stage1_time_limit_leaves_no_complete_folder(tmp_path):
    """A stage that cannot reach rest in stack_tmax stops; the folder has no marker."""
    outdir, cache = tmp_path / "out", tmp_path / "cache"
    rc, output = run_lmp({"size": "small", "outdir": outdir, "cache": cache, "stack_tmax": 20},
                         screen=True)
    assert rc == 1
    assert "ERROR: soil_layer.in: stack_tmax = 20: stage 1a" in output
    assert (outdir / "log.lammps").is_file()
    assert not (outdir / "COMPLETED").exists()
    assert not list(cache.glob("*.restart"))
