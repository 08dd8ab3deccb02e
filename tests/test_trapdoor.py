"""``-var removal_time T``: the gap's obstacle lowered as a trapdoor instead of removed at once
(inputs/trapdoor.in), on the small layer at gap 18, D = 0.4, where the sudden removal breaks
15 bonds by t = 90.

Known answers: the trapdoor holds the particles that the removal deleted; a slow one
(2 a in 200) carries the layer, which can sag no further than the trapdoor has gone until
it comes free, and breaks less than the sudden removal; one that outruns the layer at once
(2 a in 0.05) is the sudden removal, to the sag's last digits that matter; a run stopped
during the descent resumes lowering it; two ranks create and lower it as one; bad values
are refused by name with nothing written.
"""

import numpy as np
import pytest

from ljbreak.logio import read_log
from ljbreak.postprocess import stage2_thermo
from ljbreak.record import read_record
from ljbreak_sweeplib import killed_copy, soil_deck
from ljbreak_testlib import error_lines

SCENE = {"size": "small", "gap": "18", "D": "0.4", "dump_bonds": "no"}


def run(tmp_path, name, nprocs=1, **variables):
    out = tmp_path / name
    p = soil_deck({**SCENE, **variables, "outdir": out, "cache": tmp_path / "cache"}, nprocs=nprocs,
                  cwd=tmp_path)
    assert p.returncode == 0, (p.stdout + p.stderr)[-3000:]
    return out


def thermo(out):
    return stage2_thermo(read_log(out / "log.lammps"), 0.005)


def at(th, key, t):
    return th[key][np.argmin(np.abs(th["time"] - t))]


def test_a_slow_trapdoor_carries_the_layer_and_breaks_less(tmp_path):
    slow = run(tmp_path, "slow", removal_time="200", t_end="300")
    sudden = run(tmp_path, "sudden", t_end="90")
    rec = read_record(slow)
    door = rec.last("trapdoor")
    assert door["particles"] == rec.removed == 36 and door["speed"] == pytest.approx(0.01)
    assert rec.last("trapdoor_removed")["t"] == pytest.approx(220)
    th = thermo(slow)
    during = (th["time"] >= 20) & (th["time"] <= 220)
    # the layer rests on the trapdoor: no lower than it has gone (to the contact's give)
    assert np.all(th["sag"][during] <= 0.01 * (th["time"][during] - 20) + 0.02)
    assert at(th, "sag", 60) > 0.3                      # and it did follow it down
    assert read_record(sudden).result["broken"] == 15
    assert rec.result["broken"] < 15


def test_a_trapdoor_faster_than_the_layer_is_the_sudden_removal(tmp_path):
    fast = thermo(run(tmp_path, "fast", removal_time="0.05", t_end="45"))
    sudden = thermo(run(tmp_path, "sudden", t_end="45"))
    for t in (25, 30, 40, 45):
        assert at(fast, "sag", t) == pytest.approx(at(sudden, "sag", t), rel=0.02), t
        assert at(fast, "broken", t) == at(sudden, "broken", t), t


def test_a_run_stopped_during_the_descent_resumes_lowering_it(tmp_path):
    full = run(tmp_path, "full", removal_time="60", t_end="100", restart_dt="30")
    cut = killed_copy(full, tmp_path / "cut", 6000)     # restart.6000: t = 30, the trapdoor 1/6 down
    cont = run(tmp_path, "cont", removal_time="60", t_end="100", restart_dt="30", resume=cut)
    a, b = read_record(full), read_record(cont)
    assert b.resumed["step"] == 6000 and b.last("trapdoor") is None     # not created again
    assert b.last("trapdoor_removed")["t"] == pytest.approx(80)
    assert b.last("trapdoor_removed")["sag"] == pytest.approx(a.last("trapdoor_removed")["sag"], rel=1e-6)
    assert b.result == a.result


def test_two_ranks_lower_it_as_one(tmp_path):
    one = read_record(run(tmp_path, "one", removal_time="20", t_end="60"))
    two = read_record(run(tmp_path, "two", nprocs=2, removal_time="20", t_end="60"))
    assert two.last("trapdoor")["particles"] == one.last("trapdoor")["particles"] == 36
    assert two.last("trapdoor_removed")["sag"] == pytest.approx(one.last("trapdoor_removed")["sag"], rel=1e-6)
    assert two.result["broken"] == one.result["broken"]


@pytest.mark.parametrize("variables,message", [
    ({"removal_time": "-1"}, "removal_time = -1: must be >= 0 (0: the sudden removal)"),
    ({"removal_time": "abc"}, "removal_time = abc: not a number"),
    ({"removal_time": "5", "trapdoor_travel": "0"}, "trapdoor_travel = 0: must be > 0"),
    ({"removal_time": "60"}, "removal_time = 60: the trapdoor descends until t_remove + removal_time = 80, "
                             "which must come before the end of stage 2, t = 70"),
    ({"removal_time": "5", "trapdoor_travel": "40"}, "trapdoor_travel = 40: the trapdoor must stay a above "
                                                     "the pit floor, pit = 27 below the obstacle"),
])
def test_bad_values_are_refused_by_name(tmp_path, variables, message):
    p = soil_deck({**SCENE, **variables, "stage": "check", "outdir": tmp_path / "out",
                   "cache": tmp_path / "cache"}, cwd=tmp_path)
    assert p.returncode == 1, (p.stdout + p.stderr)[-3000:]
    found = error_lines(p.stdout)
    assert len(found) == 1 and found[0] == "ERROR: soil_layer.in: " + message, found
    assert not (tmp_path / "out").exists() and not (tmp_path / "cache").exists()
