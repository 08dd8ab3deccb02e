"""The soil-layer deck in 3D, ``-var dimension 3`` (docs/sinkhole.md), on a tiny scene.

TINY3D is the smallest 3D scene that still breaks bonds in seconds: scale 0.3 (H = 3,
4 close-packed planes) in a 20 x 20 window, 1848 soil and 800 obstacle particles, the
default bonds (D = D_stack = 1: no stage 2a) under a gravity that breaks them over a disc
of diameter 14 (g = 0.45, a weight per bond of 1.8), removed at t = 5, run to t = 20 (the
centre breaks through: ~1800 bonds broken). The runs of this module, shared through
fixtures: ``full`` (1 rank, computes stage 1 into a fresh cache), ``np2`` (stage 2 from
that cache on 2 ranks) and a continuation of ``full`` cut back before the removal.

Expected values come from the scene's definition (the particle counts from W, H and a;
the removed disc from the obstacle dump's own positions; the weight N m g; the isostatic
coordination 2d = 6), never from the deck's own prints.
"""

import math

import numpy as np
import pytest

from ljbreak.dumpio import read_frames
from ljbreak.postprocess import summarize_run
from ljbreak.record import read_record
from ljbreak_sweeplib import killed_copy, soil_deck
from ljbreak_testlib import error_lines

A, W, H, GAP = 1.0, 20.0, 3.0, 14.0
TINY3D = {"dimension": "3", "scale": "0.3", "W": "20", "gap": "14", "g": "0.45", "t_remove": "5",
          "t_end": "20", "restart_dt": "2.5"}
PLANES = round(H / (A * math.sqrt(2 / 3)))                 # close-packed planes: 4
N = round(PLANES * round(W / A) ** 2 * 2 / math.sqrt(3))   # soil particles: 1848
N_OBSTACLE = 2 * round(W / A) ** 2                         # two square planes: 800
G = 0.45


def deck(outdir, nprocs=1, screen=False, **extra):
    p = soil_deck({**TINY3D, "outdir": outdir, **extra}, nprocs=nprocs,
                  args=[] if screen else ["-screen", "none"])
    return p.returncode, p.stdout + p.stderr


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache3d")


@pytest.fixture(scope="module")
def full(tmp_path_factory, cache):
    out = tmp_path_factory.mktemp("full") / "out"
    rc, output = deck(out, cache=cache)
    assert rc == 0, output[-3000:]
    return out


@pytest.fixture(scope="module")
def np2(tmp_path_factory, cache, full):
    out = tmp_path_factory.mktemp("np2") / "out"
    rc, output = deck(out, nprocs=2, cache=cache, screen=True)
    assert rc == 0, output[-3000:]
    return out


def test_the_3d_layer_is_made_as_defined(full, cache):
    rec = read_record(full)
    assert rec.given["dimension"] == "3" and rec.derived["N"] == N
    assert rec.last("packing")["N"] == N
    entry = rec.stage1
    assert "_d3_" in entry and entry.startswith(str(cache)), entry
    assert rec.completed
    frames = read_frames(full / "frames.lammpstrj", item="ATOMS")
    assert len(frames) == 41
    for f in frames:
        assert len(f.data) == N
    z = frames[0]["z"]
    # the layer fills the periodic window in z as in x, not a plane
    assert z.min() >= 0 and z.max() < W and np.ptp(z) > W - 2 * A
    assert np.ptp(frames[0]["x"]) > W - 2 * A
    (obst,) = read_frames(full / "obstacle.lammpstrj", item="ATOMS")
    assert len(obst.data) == N_OBSTACLE
    # the top plane at y = 0, the second a/sqrt(2) below
    assert np.allclose(sorted(set(np.round(obst["y"], 9))), [-A / math.sqrt(2), 0.0])


def test_the_disc_under_the_centre_is_removed(full):
    (obst,) = read_frames(full / "obstacle.lammpstrj", item="ATOMS")
    r = np.hypot(obst["x"] - W / 2, obst["z"] - W / 2)
    assert read_record(full).removed == int((r <= GAP / 2 + 1e-9).sum()) > 0


def test_the_3d_packing_carries_its_weight_and_is_3d(full):
    rec = read_record(full)
    net = rec.last("network")
    weight = N * 1.0 * G
    assert net["weight"] == pytest.approx(weight, rel=1e-9)
    assert net["reaction"] == pytest.approx(weight, rel=1e-3)
    # above the isostatic bound of a frictionless 3D packing (2d = 6), at most fcc's 12
    assert 6 < net["coordination"] <= 12
    density = rec.last("packing")["density"]
    assert 0.5 < density < 1


def test_nothing_breaks_before_the_removal_and_bonds_break_after(full):
    rec = read_record(full)
    assert rec.at_removal["broken"] == 0
    assert rec.result["broken"] > 0 and rec.result["intact"] > 0
    assert rec.result["sag"] > 0                   # the sag over the disc's axis


def test_two_ranks_break_as_many_bonds_as_one(full, np2):
    one, two = read_record(full), read_record(np2)
    assert not two.stage1_computed                 # the same packing, from the cache
    assert two.at_removal["intact"] == one.at_removal["intact"]
    assert two.removed == one.removed
    assert two.result["broken"] == one.result["broken"], (one.result, two.result)


def test_a_3d_run_resumed_before_the_removal_ends_with_the_same_table(tmp_path, full, cache):
    # restarts every 2.5 (steps 500, 1000, ...); t_remove is step 1000
    cut = killed_copy(full, tmp_path / "cut", 500)
    cont = tmp_path / "cont"
    rc, output = deck(cont, cache=cache, resume=cut)
    assert rc == 0, output[-3000:]
    rec = read_record(cont)
    assert rec.resumed["step"] == 500 and rec.removed == read_record(full).removed
    assert rec.result == read_record(full).result
    a, b = summarize_run(full, write=False), summarize_run(cont, write=False)
    for key in ("final_sag", "peak_sag", "broken_bonds", "fragments", "cracks", "longest_crack",
                "bowl_depth", "bowl_width", "crater_diameter", "crater_aspect"):
        assert a[key] == pytest.approx(b[key], rel=1e-6, abs=1e-9), key


def test_the_report_draws_the_3d_figures(tmp_path, full):
    """``ljbreak report`` on a 3D outdir: the bowl, the damage views, the settlement against
    time and the cut-away snapshot, each a PNG named in report.md."""
    import shutil

    from ljbreak.cli import main
    run = tmp_path / "run"
    shutil.copytree(full, run)
    assert main(["report", str(run), "--no-movie"]) == 0
    names = {"settlement.png", "damage-views.png", "settlement-time.png", "snapshot-3d.png"}
    drawn = {p.name: p for p in run.rglob("*.png")}
    assert names <= set(drawn), sorted(drawn)
    assert all(drawn[n].stat().st_size > 10_000 for n in names)
    report = (run / "report.md").read_text()
    assert all(n in report for n in names)


@pytest.mark.parametrize("extra, message", [
    ({"dimension": "4"}, "dimension = 4: must be an integer from 2 to 3"),
    ({"dimension": "1"}, "dimension = 1: must be an integer from 2 to 3"),
    ({"dimension": "2.5"}, "dimension = 2.5: must be an integer from 2 to 3, written with digits only"),
    ({"dimension": "three"}, "dimension = three: not a number"),
    ({"gap": "19"}, "gap = 19: the disc of diameter gap must be narrower than the window (W = 20)"),
    ({"damping": "20"}, "12 damping dt/m = 1.2 (12 neighbors in 3D) must stay below 1"),
])
def test_bad_3d_input_is_refused_by_name_before_anything_is_written(tmp_path, extra, message):
    out = tmp_path / "out"
    rc, output = deck(out, cache=tmp_path / "cache", screen=True, **extra)
    assert rc != 0
    assert any(message in line for line in error_lines(output)), error_lines(output) or output[-2000:]
    assert not out.exists() and not (tmp_path / "cache").exists()


def test_too_many_3d_particles_are_refused_with_their_number(tmp_path):
    w = 400
    n = round(PLANES * w ** 2 * 2 / math.sqrt(3)) + 2 * w ** 2
    assert n > 1_000_000
    rc, output = deck(tmp_path / "out", cache=tmp_path / "cache", W=w, stage="check", screen=True)
    assert rc != 0
    assert any(f"that is {n} particles in 3D" in line for line in error_lines(output)), output[-2000:]
    # the same window in 2D is (rows + 2) W particles, far below the limit
    rc2d, output2d = deck(tmp_path / "out", cache=tmp_path / "cache", W=w, stage="check",
                          dimension="2")
    assert rc2d == 0, output2d[-2000:]


def test_3d_stage_check_passes_with_t_end_auto(tmp_path):
    rc, output = deck(tmp_path / "out", cache=tmp_path / "cache", t_end="auto", stage="check",
                      screen=True)
    assert rc == 0 and "the parameters pass the checks" in output, output[-2000:]
    assert not (tmp_path / "out").exists()
