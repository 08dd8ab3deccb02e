"""``-var t_end auto`` (inputs/run2b.in): stage 2 ends when its outcome is settled.

Small scenes with a known answer, one rank, both builds. The strong layer spans the gap
and stops breaking: it ends by ``rest`` (no new broken bond and little kinetic energy over
three bending periods) well before ``t_max``, with the label of a fixed long t_end, and its
thermo rows are those of that fixed run up to its end. The weak layer over a wide gap
breaks through: it ends by ``fallen`` (the midspan past the floor) before ``t_max``, with
the particles that passed the floor frozen there and every frame whole in a box that never
changes. A tiny ``t_max`` caps a run that cannot settle in it; bad values are refused by
name with nothing written; a t_end far past the fall (whose pit used to be a free fall
deep: "Domain too large for neighbor bins") runs in a bounded box, what falls frozen at the
floor.
"""

import numpy as np
import pytest

from ljbreak.dumpio import read_frames, scan_dump
from ljbreak.logio import read_log
from ljbreak.postprocess import stage2_thermo, summarize_run
from ljbreak.record import read_record
from ljbreak_sweeplib import killed_copy, soil_deck
from ljbreak_testlib import error_lines

ERR = "ERROR: soil_layer.in: "
SMALL = {"size": "small", "dump_bonds": "yes"}
#: the weak layer over a wide gap: breaks through (falls 60 a by t = 102)
WIDE_WEAK = {**SMALL, "preset": "weak", "gap": "40"}


def run(tmp_path, name, nprocs=1, **variables):
    out = tmp_path / name
    p = soil_deck({**variables, "outdir": out, "cache": tmp_path / "cache"}, nprocs=nprocs, cwd=tmp_path)
    assert p.returncode == 0, (p.stdout + p.stderr)[-3000:]
    return out


def thermo(out, dt=0.005):
    return stage2_thermo(read_log(out / "log.lammps"), dt)


def test_strong_layer_ends_at_rest_with_the_label_of_a_long_run(tmp_path):
    auto = run(tmp_path, "auto", **SMALL, t_end="auto")
    rec = read_record(auto)
    ended = rec.ended
    assert ended["reason"] == "rest" and rec.ended_by == "rest", ended
    t_max = float(rec.given["t_max"])
    assert float(rec.given["t_remove"]) + float(rec.given["settle_window"]) <= ended["t"] < 0.7 * t_max
    assert ended["frozen"] == 0
    # the same scene to a fixed t_end past it, in the same box (the pit as auto made it) and
    # with the same output steps (a dump's computes change the last bits of what follows)
    long_t = ended["t"] + 60
    fixed = run(tmp_path, "fixed", **SMALL, t_end=f"{long_t:g}",
                **{k: rec.given[k] for k in ("pit", "dump_dt", "restart_dt")})
    assert read_record(fixed).ended_by == "t_end"
    a, f = summarize_run(auto, write=False), summarize_run(fixed, write=False)
    assert a["ended_by"] == "rest" and f["ended_by"] == "t_end"
    assert a["t_last"] == pytest.approx(ended["t"]) and f["t_last"] == pytest.approx(long_t)
    assert a["crack_outcome"] == f["crack_outcome"] and a["fragments"] == f["fragments"]
    assert a["broken_bonds"] == f["broken_bonds"]        # nothing broke after the end
    # auto's run is the fixed run's up to its end: the halt and its averages change nothing
    ta, tf = thermo(auto), thermo(fixed)
    n = len(ta["step"])
    for key in ("step", "kinetic", "potential", "intact", "broken", "sag"):
        assert np.array_equal(ta[key], tf[key][:n]), key


def test_weak_layer_falls_through_is_frozen_below_the_floor_and_ends(tmp_path):
    out = run(tmp_path, "weak", **WIDE_WEAK, t_end="auto")
    rec = read_record(out)
    ended, floor = rec.ended, rec.derived["floor"]
    assert ended["reason"] == "fallen", ended
    assert ended["t"] < 0.5 * float(rec.given["t_max"])
    assert ended["frozen"] > 0
    index = scan_dump(out / "frames.lammpstrj")          # raises if a frame lacks a particle
    assert index.n_atoms == rec.derived["N"]
    assert (index.bounds == index.bounds[0]).all()      # the box never changes
    y = read_frames(out / "frames.lammpstrj")[-1]["y"]
    assert y.min() > index.bounds[0][1][0]              # nothing reached the pit floor
    # the fragment that reached the floor froze whole: some of it below the floor
    assert 0 < (y < floor).sum() <= ended["frozen"]
    s = summarize_run(out, write=False)
    assert s["ended_by"] == "fallen" and s["crack_outcome"] == "broke-through"
    assert s["final_sag"] > float(rec.given["gap"])


@pytest.mark.parametrize("a", ["0.5", "0.41"])
def test_the_floor_goes_live_where_b_printed_rounds_above_the_pair_cutoff(tmp_path, a):
    """At a = 0.5 and 0.41, b = a (13/7)^(1/6) printed to 15 digits is one unit of the last
    place above lj/break's own cutoff, and compute coord/atom refused a cutoff of ${b} when the
    floor went live ("cutoff is longer than pairwise cutoff"): every run that fell died there
    (the size study at a = 0.5 with t_end auto). A tiny weak layer at that a, the same material
    (D_stack = m = a², dt ∝ a), falls through and ends by fallen."""
    assert float(f"{float(a) * (13 / 7) ** (1 / 6):.15g}") > float(a) * (13 / 7) ** (1 / 6)
    s = float(a)
    out = run(tmp_path, "fall", size="small", W="20", H="3", gap="12", a=a, m=f"{s * s:g}",
              D_stack=f"{s * s:g}", D=f"{0.08 * s * s:g}", dt=f"{0.005 * s:g}", ke_rest=f"{1e-12 * s * s:g}",
              t_remove="2", t_end="auto")
    ended = read_record(out).ended
    assert ended["reason"] == "fallen" and ended["frozen"] > 0, ended


def test_t_max_caps_a_run_that_cannot_settle(tmp_path):
    out = run(tmp_path, "cap", **SMALL, t_end="auto", t_max="40")
    ended = read_record(out).ended
    assert ended["reason"] == "t_max" and ended["t"] == pytest.approx(40)
    assert summarize_run(out, write=False)["t_last"] == pytest.approx(40)


@pytest.mark.parametrize("variables,message", [
    ({"t_max": "10"}, "t_max = 10: with t_end auto, the latest end must be later than "
                      "t_remove = 20"),
    ({"t_max": "abc"}, "t_max = abc: not a number"),
    ({"t_max": "1e8"}, "t_max = 1e8: that is 2e+10 steps of dt = 0.005"),
    ({"ke_settle": "0"}, "ke_settle = 0: the kinetic energy of the settled layer must be > 0"),
    ({"settle_window": "-1"}, "settle_window = -1: must be > 0"),
    ({"t_end": "Auto"}, "t_end = Auto: not a number"),
])
def test_bad_values_are_refused_by_name(tmp_path, variables, message):
    p = soil_deck({**SMALL, "t_end": "auto", **variables, "stage": "check",
                   "outdir": tmp_path / "out", "cache": tmp_path / "cache"}, cwd=tmp_path)
    assert p.returncode == 1, (p.stdout + p.stderr)[-3000:]
    found = error_lines(p.stdout)
    assert len(found) == 1 and found[0].startswith(ERR + message), found
    assert not (tmp_path / "out").exists() and not (tmp_path / "cache").exists()


def test_a_t_end_far_past_the_fall_stays_in_its_box(tmp_path):
    # t_end 1e5 passes the checks (its pit was a free fall by then: 1e8 deep, refused or,
    # given, "Domain too large for neighbor bins"); the default pit now stops at
    # 10 (gap + 2 H) + 2 a
    p = soil_deck({**SMALL, "t_end": "1e5", "stage": "check", "outdir": tmp_path / "c",
                   "cache": tmp_path / "cache"}, cwd=tmp_path)
    assert p.returncode == 0 and "pass the checks" in p.stdout, p.stdout[-3000:]
    # run to a t_end whose free fall (1446 a) is past that cap (602 a): what falls through
    # freezes at the floor, the box is the capped one
    out = run(tmp_path, "long", **WIDE_WEAK, t_end="400", dump_dt="20")
    rec = read_record(out)
    assert float(rec.given["pit"]) == pytest.approx(10 * (40 + 2 * 10) + 2)
    ended = rec.ended
    assert ended["reason"] == "t_end" and ended["t"] == pytest.approx(400) and ended["frozen"] > 0
    index = scan_dump(out / "frames.lammpstrj")
    assert (index.bounds == index.bounds[0]).all()
    frames = read_frames(out / "frames.lammpstrj")
    y = frames[-1]["y"]
    assert y.min() > index.bounds[0][1][0] and 0 < (y < rec.derived["floor"]).sum() <= ended["frozen"]
    # the frozen ones stay where they stopped (no rebound out of the box)
    still = (frames[-1]["x"] == frames[-2]["x"]) & (y == frames[-2]["y"])
    assert still.sum() >= ended["frozen"]
    assert y.max() < index.bounds[0][1][1]


def test_resumed_runs_end_as_the_runs_they_continue(tmp_path):
    """Resumed from a restart after the floor went live, the weak layer ends by fallen at the
    same frame with the broken bonds of the run it continues (to the impact's chaos); resumed before its end, the strong layer ends by
    rest with the same label, no earlier (its settle window begins anew at the restart)."""
    weak = run(tmp_path, "weak", **WIDE_WEAK, t_end="auto", restart_dt="100.5")
    ended = read_record(weak).ended
    assert ended["reason"] == "fallen" and ended["t"] > 100.5, ended    # restart.20100 after the floor
    cut = killed_copy(weak, tmp_path / "weak_cut", 20100)
    cont = run(tmp_path, "weak_cont", **WIDE_WEAK, t_end="auto", restart_dt="100.5", resume=cut)
    rec = read_record(cont)
    assert rec.resumed["step"] == 20100
    assert rec.ended["reason"] == "fallen" and rec.ended["t"] == ended["t"], rec.ended
    # read_restart's setup rebuilds the neighbor lists (the last bits of the force sums move,
    # test_stage2_resume), and a fragment's impact on the floor amplifies them: 275 against 273
    # broken bonds was seen
    full = read_record(weak).result["broken"]
    assert abs(rec.result["broken"] - full) <= 0.02 * full, (rec.result, full)
    assert rec.ended["frozen"] > 0

    strong = run(tmp_path, "strong", **SMALL, t_end="auto")
    ended = read_record(strong).ended
    assert ended["reason"] == "rest", ended
    steps = sorted(int(p.suffix[1:]) for p in strong.glob("restart.*") if p.suffix[1:].isdigit())
    before = max(s for s in steps if s * 0.005 < ended["t"] and s * 0.005 > 20)
    cut = killed_copy(strong, tmp_path / "strong_cut", before)
    cont = run(tmp_path, "strong_cont", **SMALL, t_end="auto", resume=cut)
    rec = read_record(cont)
    assert rec.ended["reason"] == "rest" and rec.ended["t"] >= ended["t"], (rec.ended, ended)
    a, b = summarize_run(strong, write=False), summarize_run(cont, write=False)
    assert a["crack_outcome"] == b["crack_outcome"] and a["broken_bonds"] == b["broken_bonds"]


def test_two_ranks_end_as_one(tmp_path):
    """The halts, the armed floor and the dynamic groups on 2 ranks: the weak layer falls,
    is frozen and ends at the frame and with the broken bonds of 1 rank (the decomposition
    moves the last bits; the impact may amplify them, as a restart's do)."""
    one = read_record(run(tmp_path, "one", **WIDE_WEAK, t_end="auto"))
    two = read_record(run(tmp_path, "two", nprocs=2, **WIDE_WEAK, t_end="auto"))
    assert two.ended["reason"] == one.ended["reason"] == "fallen"
    assert two.ended["t"] == one.ended["t"] and two.ended["frozen"] > 0
    assert abs(two.result["broken"] - one.result["broken"]) <= 0.02 * one.result["broken"]
