"""Stage 2 continued across a job's time limit: ``-var resume DIR`` (inputs/soil_layer.in).

A TINY run (ljbreak_sweeplib) with a restart every time unit is killed (SIGKILL, its
process group) once its first restart.<step> exists, and continued into a new outdir;
its t_end results must equal an uninterrupted run's to the printed digits. The
restart it continues from is the deck's rule (inputs/resume_point.sh, which
ljbreak.record.resume_point runs for Python): the deck's record and Python must name
the same one, and on folders made for it (restarts written whole, cut short, after the
last thermo row) the one the test made the newest whole. A second case continues after
the removal from a copy of a finished run cut back, with its newest restart half-written. What is bitwise equal
at t_end (final.restart) is printed, not asserted: read_restart's setup rebuilds the
neighbour lists, which changes the order of the force sums (tests/test_restart.py).
"""

import os
import shutil
import signal
from pathlib import Path

import numpy as np
import pytest

from ljbreak.logio import log_text
from ljbreak.record import resume_point, read_record
from ljbreak_testlib import new_lammps, pre_form_restart
from ljbreak_sweeplib import TINY, killed_copy, soil_deck, wait_for

VARS = {**TINY, "preset": "weak", "restart_dt": "1"}   # restarts at steps 200, 400, ...

def deck(outdir, cache, nprocs=1, popen=False, **extra):
    return soil_deck({**VARS, "outdir": outdir, "cache": cache, **extra}, nprocs=nprocs,
                     cwd=outdir.parent, popen=popen)


def _working_in(outdir):
    """Pids of the live processes whose command line names ``outdir`` (the run's ranks)."""
    pids = []
    for entry in Path("/proc").iterdir():
        try:
            words = (entry / "cmdline").read_bytes().split(b"\0")
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            continue
        if entry.name.isdigit() and state != "Z" and os.fsencode(outdir) in words:
            pids.append(int(entry.name))
    return pids


def kill_all(proc, outdir):
    """SIGKILL the run as a scheduler would: its launcher's process group, then every rank
    (Open MPI's mpirun starts its ranks in process groups of their own)."""
    os.killpg(proc.pid, signal.SIGKILL)
    for pid in _working_in(outdir):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert wait_for(lambda: not _working_in(outdir))


def result(outdir):
    """The deck's recorded numbers at t_end: intact, broken, broken fraction, sag, released."""
    found = read_record(outdir).result
    assert found is not None and len(found) == 5, found
    return found


def resumed_from(outdir):
    """The restart the continued run in ``outdir`` recorded that it continued from."""
    return Path(read_record(outdir).resumed["restart"])


def final_state(outdir):
    """Atom ids, positions and velocities in final.restart, by id (rank 0 holds all)."""
    lmp = new_lammps()
    lmp.command("atom_modify map array")
    lmp.command(f"read_restart {outdir / 'final.restart'}")
    n = lmp.extract_setting("nlocal")
    ids, x, v = (np.array(lmp.numpy.extract_atom(k)[:n]) for k in ("id", "x", "v"))
    lmp.close()
    order = np.argsort(ids)
    return ids[order], x[order], v[order]


def compare_final(full, cont):
    a, b = final_state(full), final_state(cont)
    assert np.array_equal(a[0], b[0])
    dx, dv = np.abs(a[1] - b[1]).max(), np.abs(a[2] - b[2]).max()
    print(f"final.restart, continued against uninterrupted: max |dx| = {dx:.3g}, "
          f"max |dv| = {dv:.3g} ({'bitwise equal' if dx == dv == 0 else 'not bitwise'})")
    assert dx < 1e-6 and dv < 1e-6


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("resume-cache")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory, cache):
    made = {}

    def get(nprocs):
        if nprocs not in made:
            out = tmp_path_factory.mktemp(f"full{nprocs}") / "out"
            p = deck(out, cache, nprocs)
            assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]
            made[nprocs] = out
        return made[nprocs]
    return get


@pytest.mark.parametrize("nprocs", [1, 2])
def test_killed_run_continues_to_the_same_result(tmp_path, cache, uninterrupted, nprocs):
    full = uninterrupted(nprocs)
    cut = tmp_path / "cut"
    # a restart every 10 steps (restart_dt may differ from the continued run's) keeps the cut
    # run going well past restart.200: in CI a 2-rank run once ended before the kill
    proc = deck(cut, cache, nprocs, popen=True, restart_dt="0.05")
    try:
        assert wait_for(lambda: (cut / "restart.200").is_file() or proc.poll() is not None)
        kill_all(proc, cut)
    finally:
        proc.wait()
    assert not (cut / "COMPLETED").exists(), "the run ended before it was killed"
    point = resume_point(cut)
    assert point is not None and point.name.startswith("restart.")
    cont = tmp_path / "cont"
    p = deck(cont, cache, nprocs, resume=cut)
    assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]
    assert resumed_from(cont) == point                  # the deck chose as Python says
    assert read_record(cont).completed and (cont / "COMPLETED").is_file()
    assert result(cont) == result(full)
    compare_final(full, cont)


def test_continues_after_the_removal_from_the_newest_whole_restart(tmp_path, cache, uninterrupted):
    full = uninterrupted(1)
    cut = killed_copy(full, tmp_path / "cut", 1600)
    # killed while writing restart.1600 (t = 8): half a file, and the log ends at t = 7.5
    data = (cut / "restart.1600").read_bytes()
    (cut / "restart.1600").write_bytes(data[:len(data) // 2])
    log = log_text(cut / "log.lammps").splitlines(keepends=True)
    end = next(k for k, s in enumerate(log) if s.split()[:1] == ["1600"])
    (cut / "log.lammps").write_text("".join(log[:end]))
    assert resume_point(cut) == cut / "restart.1400"
    cont = tmp_path / "cont"
    p = deck(cont, cache, resume=cut)
    assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]
    assert resumed_from(cont) == cut / "restart.1400" and read_record(cont).resumed["t"] == 7
    assert read_record(cont).removed is None            # the gap was gone at step 1400
    assert result(cont) == result(full)
    compare_final(full, cont)
    # continued again (it copied t0.restart): from its own restarts
    (cont / "COMPLETED").unlink()
    again = tmp_path / "again"
    p = deck(again, cache, resume=cont)
    assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]
    assert result(again) == result(full)


def test_a_restart_cut_after_its_thermo_row_is_not_resumed_from(tmp_path, cache, uninterrupted):
    """The log shows restart.1600 reached, yet the file lacks LAMMPS's end-of-file mark (a
    kill cut it; seen once in CI): the run continues from restart.1400, to the same result."""
    full = uninterrupted(1)
    cut = killed_copy(full, tmp_path / "cut", 1600)
    data = (cut / "restart.1600").read_bytes()
    (cut / "restart.1600").write_bytes(data[:-100])
    assert resume_point(cut) == cut / "restart.1400"
    cont = tmp_path / "cont"
    p = deck(cont, cache, resume=cut)
    assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]
    assert resumed_from(cont) == cut / "restart.1400"
    assert result(cont) == result(full)


def test_a_run_from_before_bond_form_continues(tmp_path, cache, uninterrupted):
    """A run stopped before the deck had bond_form: its parameter line lacks bond_form=1 and
    its lj/break restart files have no form record (as they were then). It continues with
    the default bond_form (1, the network it had) to the same result; -var bond_form 0.95
    is another run, refused (test_resume_bad_input)."""
    full = uninterrupted(1)
    cut = killed_copy(full, tmp_path / "cut", 1600)
    log = log_text(cut / "log.lammps")
    assert " bond_form=1 " in log                       # the parameter line's word
    (cut / "log.lammps").write_text(log.replace(" bond_form=1 ", " "))
    for restart in [cut / "t0.restart", *cut.glob("restart.*")]:
        restart.write_bytes(pre_form_restart(restart.read_bytes()))
    cont = tmp_path / "cont"
    p = deck(cont, cache, resume=cut)
    assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]
    assert resumed_from(cont) == cut / "restart.1600"
    assert result(cont) == result(full)


@pytest.mark.parametrize("case,words", [
    ("complete", "that run is complete (it holds COMPLETED): nothing to continue"),
    ("empty", "no t0.restart or log.lammps there"),
    ("no_restarts", "no restart.<step> there that its log shows whole"),
    ("same", "already holds a run"),
    ("other", "log line soil_layer: parameters: differs from this one in 1 value(s)"),
    ("other_form", "log line soil_layer: parameters: differs from this one in 1 value(s)"),
])
def test_resume_bad_input(tmp_path, cache, uninterrupted, case, words):
    full = uninterrupted(1)
    src = tmp_path / "src"
    if case == "complete":
        src = full
    elif case == "empty":
        src.mkdir()
    else:
        shutil.copytree(full, src)
        (src / "COMPLETED").unlink()
        if case == "no_restarts":
            for p in src.glob("restart.*"):
                p.unlink()
    out = src if case == "same" else tmp_path / "cont"
    before = sorted(p.name for p in src.iterdir())
    other = {"other": {"gap": 10}, "other_form": {"bond_form": 0.95}}.get(case, {})
    p = deck(out, cache, resume=src, **other)
    assert p.returncode != 0
    assert "ERROR: soil_layer.in:" in p.stdout + p.stderr and words in p.stdout + p.stderr, \
        (p.stdout + p.stderr)[-1500:]
    assert sorted(q.name for q in src.iterdir()) == before


# ------------------------------------------------------------------ the rule, on made folders
END = b"LammpS RestartT\0"     # LAMMPS's end-of-file mark of a whole restart file


def made_outdir(folder, last_row, restarts, complete=False, t0=True):
    """An outdir as the deck leaves it: a log whose thermo rows end at step ``last_row``,
    ``restarts`` (step to "whole" or "cut"), and t0.restart / COMPLETED."""
    folder.mkdir()
    rows = "".join(f"{s} 0.0 1.5\n" for s in range(0, last_row + 1, 100))
    (folder / "log.lammps").write_text(f"Per MPI rank memory\nStep Time v_sag\n{rows}")
    for step, state in restarts.items():
        (folder / f"restart.{step}").write_bytes(b"x" * 64 + (END if state == "whole" else b""))
    if t0:
        (folder / "t0.restart").write_bytes(b"x" + END)
    if complete:
        (folder / "COMPLETED").write_text("done\n")
    return folder


@pytest.mark.python_only
@pytest.mark.parametrize("last_row,restarts,extra,expected", [
    (1000, {200: "whole", 400: "whole"}, {}, 400),               # the newest, whole
    (1000, {200: "whole", 400: "cut"}, {}, 200),                 # the newest cut short
    (300, {200: "whole", 400: "whole"}, {}, 200),                # 400: after the last row
    (400, {200: "whole", 400: "whole"}, {}, 400),                # at the last row: shown
    (1000, {200: "cut"}, {}, None),                              # none whole
    (1000, {200: "whole"}, {"complete": True}, None),            # a complete run
    (1000, {200: "whole"}, {"t0": False}, None),                 # never reached stage 2b
])
def test_the_rule_picks_the_newest_restart_known_whole(tmp_path, last_row, restarts, extra, expected):
    out = made_outdir(tmp_path / "out", last_row, restarts, **extra)
    assert resume_point(out) == (None if expected is None else out / f"restart.{expected}")
