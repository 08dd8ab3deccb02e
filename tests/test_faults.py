"""Faults a user meets: damaged caches, truncated logs, hangs, a full disk, MPI launchers.

Each test injects the fault into a real run folder or sweep (the TINY
problem of ljbreak_sweeplib, seconds per run) and checks the named error,
that nothing already written is lost, and that no half-written file stays.
"""

import hashlib
import json
import math
import os
import re
import shutil
import subprocess
import threading

import pytest

from ljbreak.logio import log_text
from ljbreak.record import read_record
from ljbreak_testlib import FLAVOR, HANG, child_env, tmpfs
from ljbreak_sweeplib import DECK, TINY, ljbreak, soil_deck, table_without_timing, tiny_run

SET = [a for k, v in TINY.items() for a in ("--set", f"{k}={v}")]


def _lmp_tiny(outdir, cache, nprocs=1, **extra):
    """The TINY deck run as ``lmp -in`` (optionally under mpirun); the CompletedProcess."""
    return soil_deck({**TINY, "preset": "weak", "outdir": outdir, "cache": cache, **extra},
                     nprocs=nprocs, cwd=DECK.parent, deck=DECK.name)


@pytest.fixture(scope="module")
def cached(tmp_path_factory):
    """A cache folder holding the TINY problem's stage-1 restart and its checksum."""
    root = tmp_path_factory.mktemp("cache")
    p = _lmp_tiny(root / "first", root / "cache")
    assert p.returncode == 0, p.stdout[-2000:]
    (restart,) = (root / "cache").glob("stage1-*.restart")
    return restart


def _damaged_cache(cached, tmp_path, how):
    cache = tmp_path / "cache"
    shutil.copytree(cached.parent, cache)
    restart = cache / cached.name
    data = bytearray(restart.read_bytes())
    if how == "flipped":      # 64 bytes in the middle, same size
        mid = len(data) // 2
        data[mid:mid + 64] = bytes(b ^ 0xFF for b in data[mid:mid + 64])
        restart.write_bytes(data)
    elif how == "truncated":
        restart.write_bytes(data[: len(data) // 2])
    elif how == "no checksum":
        (cache / (cached.name + ".sha256")).unlink()
    return cache, restart


@pytest.mark.parametrize("how", ["flipped", "truncated", "no checksum"])
@pytest.mark.parametrize("nprocs", [1, 2])
def test_damaged_cache_entry_is_named_and_replaced(cached, tmp_path, how, nprocs):
    """A bad entry blocks no run: it is named, not read, computed again and replaced."""
    cache, restart = _damaged_cache(cached, tmp_path, how)
    p = _lmp_tiny(tmp_path / "out", cache, nprocs=nprocs)
    assert p.returncode == 0, p.stdout[-2000:]
    warnings = [line for line in p.stdout.splitlines() if line.startswith("WARNING: soil_layer")]
    assert len(warnings) == 1 and warnings[0].startswith(
        f"WARNING: soil_layer.in: cache: {restart} "
        + ("is damaged" if how != "no checksum" else "has no checksum file")), warnings
    assert read_record(tmp_path / "out").stage1_computed
    assert_cache_invariant(cache)
    assert not (tmp_path / "out" / ".stage1.sha256").exists()


@pytest.mark.parametrize("how", ["flipped", "no checksum"])
def test_damaged_cache_entry_stops_stage_2_by_name(cached, tmp_path, how):
    """Stage 2 alone cannot recompute the packing: it stops, naming the entry, and
    deletes nothing; a stage-1 run replaces the entry."""
    cache, restart = _damaged_cache(cached, tmp_path, how)
    before = restart.read_bytes()
    p = _lmp_tiny(tmp_path / "out", cache, stage=2)
    assert p.returncode == 1
    errors = [line for line in p.stdout.splitlines() if line.startswith("ERROR")]
    assert errors and errors[0].startswith(f"ERROR: soil_layer.in: cache: {restart}"), errors
    assert "stage = 2 cannot recompute it" in errors[0]
    assert restart.read_bytes() == before
    p = _lmp_tiny(tmp_path / "s1", cache, stage=1)
    assert p.returncode == 0 and read_record(tmp_path / "s1").stage1_computed, p.stdout[-2000:]
    assert_cache_invariant(cache)


def test_damaged_cache_entry_does_not_fail_a_sweep(tmp_path):
    out = tmp_path / "sweep"
    args = ["sweep", out, *SET, "--set", "preset=weak", "--no-report", "--no-progress"]
    p = ljbreak(*args)
    assert p.returncode == 0, p.stderr[-2000:]
    (restart,) = (out / "stage1-cache").glob("*.restart")
    data = bytearray(restart.read_bytes())
    data[len(data) // 2] ^= 0xFF
    restart.write_bytes(data)
    (summary,) = out.glob("runs/*/summary.json")
    summary.unlink()                                  # the run is redone on resume
    p = ljbreak(*args, "--run-timeout", str(HANG // 2))     # a guard against a hang
    assert p.returncode == 0, p.stderr[-2000:]
    (row,) = table_without_timing(out / "results.csv")
    assert row["status"] == "ok"
    assert_cache_invariant(out / "stage1-cache")


HANG_DECK = """\
variable pause index 86400
variable outdir index /tmp
variable cache index /tmp
shell sleep ${pause}
"""


def test_a_hanging_run_times_out_and_the_sweep_goes_on(tmp_path):
    deck = tmp_path / "hang.in"
    deck.write_text(HANG_DECK)
    out = tmp_path / "s"
    # the run that sleeps a day ends only by the timeout (else ljbreak's HANG guard fails the
    # test); 60 s for the run that does nothing (2.3 s on Debian's LAMMPS beside two busy
    # loops on these 2 cores, 4 s seen on a loaded machine), to be over before the timeout
    p = ljbreak("sweep", out, "--deck", deck, "--grid", "pause=86400,0", "--run-timeout", "60",
                "--no-report", "--no-progress", "-j", "1")
    assert p.returncode == 1, p.stderr[-2000:]
    rows = table_without_timing(out / "results.csv")
    assert [r["status"] for r in rows] == ["failed", "ok"]
    assert "timed out" in rows[0]["reason"] and "--run-timeout" in rows[0]["reason"]


# ---------------------------------------------------------------- truncated logs and dumps
def _copy(run, tmp_path):
    rd = tmp_path / "run"
    shutil.copytree(run, rd)
    return rd


def _cut_between_runs(text):
    """The log cut right before its last run (the one after the gap's removal, to t_end):
    complete blocks up to t_remove, a run short of t_end."""
    return text[: text.rindex("Per MPI rank memory")]


@pytest.mark.parametrize("fraction", [None, 0.75, 0.9])
def test_truncated_log_is_refused_and_the_summary_kept(tiny_weak_run, tmp_path, fraction):
    rd = _copy(tiny_weak_run, tmp_path)
    log = rd / "out" / "log.lammps"
    text = log_text(log)
    log.write_text(_cut_between_runs(text) if fraction is None else text[: int(len(text) * fraction)])
    before = (rd / "summary.json").read_bytes()
    p = ljbreak("analyse", rd)
    assert p.returncode == 2, p.stdout[-2000:]
    assert str(log) in p.stderr and ("truncated" in p.stderr or "before t_end" in p.stderr)
    assert (rd / "summary.json").read_bytes() == before
    p = ljbreak("check", log)
    assert p.returncode == 2 and "truncated" in p.stderr, p.stderr


def test_dump_shorter_than_the_log_is_refused(tiny_weak_run, tmp_path):
    rd = _copy(tiny_weak_run, tmp_path)
    frames = rd / "out" / "frames.lammpstrj"
    text = frames.read_text()
    frames.write_text(text[: text.rindex("ITEM: TIMESTEP", 0, len(text) // 2)])  # whole frames
    before = (rd / "summary.json").read_bytes()
    p = ljbreak("analyse", rd)
    assert p.returncode == 2 and "the last frame is at t =" in p.stderr, p.stderr[-2000:]
    assert (rd / "summary.json").read_bytes() == before


def test_check_names_the_decks_lammps_version(tiny_weak_run):
    p = ljbreak("check", tiny_weak_run / "out" / "log.lammps")
    assert p.returncode == 0, p.stderr
    version = str(json.loads((tiny_weak_run / "runner.json").read_text())["lammps_version"])
    assert f"LAMMPS {version}," in p.stdout and "None" not in p.stdout


# ---------------------------------------------------------------- what analyse is given
def test_analyse_says_what_a_folder_is(tiny_weak_run, tmp_path):
    p = ljbreak("analyse", tmp_path / "missing")
    assert p.returncode == 2 and "no such folder" in p.stderr
    (tmp_path / "empty").mkdir()
    p = ljbreak("analyse", tmp_path / "empty")
    assert p.returncode == 2 and "is not a run folder" in p.stderr
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "sweep.json").write_text("{}")
    p = ljbreak("analyse", sweep)
    assert p.returncode == 2 and "is a sweep folder" in p.stderr and "ljbreak report" in p.stderr


def test_a_hand_run_deck_folder_is_analysable(tiny_weak_run, tmp_path):
    """The deck's outdir alone (no runner.json): the same numbers as the sweep run's."""
    outdir = tmp_path / "by-hand"
    shutil.copytree(tiny_weak_run / "out", outdir)
    p = ljbreak("analyse", outdir)
    assert p.returncode == 0, p.stderr[-2000:]
    mine = json.loads((outdir / "summary.json").read_text())
    theirs = json.loads((tiny_weak_run / "summary.json").read_text())
    for key in ("t_end", "final_sag", "peak_sag", "broken_bonds", "broken_fraction", "fragments",
                "first_break_time", "crack_outcome", "any_bond_broken", "N", "D", "a", "gap"):
        assert mine[key] == theirs[key], key
    assert mine["H"] == pytest.approx(theirs["H"], rel=1e-5)    # the log prints it with %.6g
    # the version from the log's "lj/break v... (git ...)" line, as the sweep's from the library
    assert mine["plugin_version"] == theirs["plugin_version"] != "unknown"


# ---------------------------------------------------------------- damaged files read back
def test_damaged_summary_is_redone_and_damaged_manifest_named(tmp_path):
    out = tmp_path / "s"
    p = ljbreak("sweep", out, *SET, "--set", "preset=weak", "--no-report", "--no-progress")
    assert p.returncode == 0, p.stderr[-2000:]
    expected = table_without_timing(out / "results.csv")
    (summary,) = out.glob("runs/*/summary.json")
    summary.write_text('{"status": "ok", "final_')            # cut by a crash
    p = ljbreak("sweep", out, *SET, "--set", "preset=weak", "--no-report", "--no-progress")
    assert p.returncode == 0, p.stderr[-2000:]
    assert json.loads(summary.read_text())["status"] == "ok"
    assert table_without_timing(out / "results.csv") == expected
    (out / "sweep.json").write_text("{not json")
    p = ljbreak("sweep", out, *SET, "--set", "preset=weak", "--no-report")
    assert p.returncode == 2 and f"{out / 'sweep.json'}: damaged" in p.stderr
    assert "Traceback" not in p.stderr
    (out / "results.csv").write_text("garbage\n1\n")
    p = ljbreak("report", out)
    assert p.returncode == 2 and "Traceback" not in p.stderr


# ---------------------------------------------------------------- sweep values
@pytest.mark.parametrize("args, words", [
    (["presets", "{out}", "--size", "huge"], ["size = huge"]),
    (["sweep", "{out}", *SET, "--grid", "D=abc,1"], ["D=abc", "ERROR"]),
    (["sweep", "{out}", *(a for k, v in TINY.items() if k != "gap" for a in ("--set", f"{k}={v}")),
      "--grid", "gap=12,0.5"], ["gap=0.5", "gap = 0.5"]),
    (["sweep", "{out}", *SET, "--np", "0"], ["--np", "'0'"]),
    (["sweep", "{out}", *SET, "-j", "0"], ["-j/--jobs", "'0'"]),
    (["sweep", "{out}", *SET, "-j", "-3"], ["-j/--jobs", "'-3'"]),
    (["sweep", "{out}", *SET, "--run-timeout", "soon"], ["--run-timeout", "'soon'"]),
], ids=["size-huge", "D-abc", "gap-too-small", "np-0", "j-0", "j-negative", "timeout-word"])
def test_bad_sweep_values_exit_2_before_anything_is_written(tmp_path, args, words):
    out = tmp_path / "never"
    p = ljbreak(*[a.format(out=out) for a in args])
    assert p.returncode == 2, (p.stdout + p.stderr)[-2000:]
    for w in words:
        assert w in p.stderr, p.stderr
    assert not out.exists()


@pytest.mark.parametrize("text", ["", "# nothing\n", "jobs = 2\n", "[grid]\n"])
def test_empty_sweep_file_runs_nothing(tmp_path, text):
    spec = tmp_path / "s.toml"
    spec.write_text(text)
    p = ljbreak("sweep", tmp_path / "never", "--file", spec)
    assert p.returncode == 2 and "defines no runs" in p.stderr, p.stderr
    assert not (tmp_path / "never").exists()


def test_toml_boolean_where_a_number_belongs(tmp_path):
    spec = tmp_path / "s.toml"
    spec.write_text('[set]\nsize = "small"\n[grid]\nD = [0.5, true]\n')
    p = ljbreak("sweep", tmp_path / "never", "--file", spec)
    assert p.returncode == 2 and "D=yes" in p.stderr, p.stderr
    assert not (tmp_path / "never").exists()


def test_documented_variables_are_the_ones_a_sweep_takes():
    from ljbreak.deckvars import check_names, deck_variables
    from ljbreak.scenario import RESERVED
    names = [n for n in deck_variables(DECK) if n not in RESERVED]
    assert "scale" in names
    check_names(names, DECK, reserved=RESERVED)     # raises for any it would refuse
    p = ljbreak("variables")
    lines = {line.split()[0]: line for line in p.stdout.splitlines()}
    assert all("set by the sweep" in lines[n] for n in RESERVED)
    assert "scale" in lines


# ---------------------------------------------------------------- MPI
def test_two_rank_sweep_of_the_soil_deck_writes_summaries(tmp_path):
    out = tmp_path / "np2"
    p = ljbreak("sweep", out, *SET, "--grid", "preset=weak,strong", "--np", "2", "-j", "1",
                "--no-report", "--no-progress")
    assert p.returncode == 0, p.stderr[-3000:]
    rows = table_without_timing(out / "results.csv")
    assert [r["status"] for r in rows] == ["ok", "ok"], rows
    for r in rows:
        rd = out / "runs" / r["run_id"]
        summary = json.loads((rd / "summary.json").read_text())
        runner = json.loads((rd / "runner.json").read_text())
        assert runner["ranks"] == 2 and summary["status"] == "ok"
        assert read_record(rd / "out").result["broken"] == summary["broken_bonds"]


def test_runner_alone_under_mpirun_writes_its_summary(tmp_path):
    rd = tiny_run(tmp_path / "run", nprocs=2)
    assert json.loads((rd / "summary.json").read_text())["status"] == "ok"


def test_launcher_adds_what_each_mpi_needs():
    from ljbreak import mpirun
    real = mpirun.real_mpirun()
    flavor = mpirun.flavor_of(real)
    assert flavor == ("openmpi" if FLAVOR == "debian" else "mpich")
    env = {"PATH": os.environ["PATH"]}
    few, few_env = mpirun.launch_plan(["-np", "2", "x"], real, env=env, ncores=2)
    many, many_env = mpirun.launch_plan(["-np", "4", "--oversubscribe", "x"], real, env=env,
                                        ncores=2)
    if flavor == "openmpi":
        assert few == [real, "-np", "2", "x"]
        assert many == [real, "-np", "4", "--oversubscribe", "x"]
        assert mpirun.launch_plan(["-np", "4", "x"], real, env=env, ncores=2)[0][1] == "--oversubscribe"
    else:
        assert few == [real, "-np", "2", "x"] and many == [real, "-np", "4", "x"]
        assert not set(mpirun.MPICH_YIELD) & set(few_env)
        assert mpirun.MPICH_YIELD.items() <= many_env.items()
        mine = mpirun.launch_plan(["-np", "4", "x"], real, ncores=2,
                                  env={**env, "MPIR_CVAR_POLLS_BEFORE_YIELD": "7"})[1]
        assert mine["MPIR_CVAR_POLLS_BEFORE_YIELD"] == "7"      # the user's own setting wins


def test_more_ranks_than_cores_runs_on_either_mpi():
    """mpirun -np N > cores through scripts/bin/mpirun, with --oversubscribe or without."""
    from ljbreak.mpirun import cores
    n = cores() + 2
    shim = str(DECK.parents[1] / "scripts" / "bin" / "mpirun")
    env = {k: v for k, v in child_env().items() if not k.startswith("MPIR_CVAR")}
    for extra in ([], ["--oversubscribe"]):
        p = subprocess.run([shim, "-np", str(n), *extra, "lmp", "-log", "none", "-nocite"],
                           input="units lj\nregion b block 0 4 0 4 0 4\ncreate_box 1 b\n",
                           capture_output=True, text=True, timeout=HANG, env=env)
        assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]
        grid = re.search(r"(\d+) by (\d+) by (\d+) MPI processor grid", p.stdout)
        assert grid and math.prod(map(int, grid.groups())) == n, p.stdout[-2000:]


# ---------------------------------------------------------------- a full disk
@pytest.fixture
def small_disk(tmp_path):
    """A 4 MiB tmpfs (root only; skipped where mounting is not allowed)."""
    with tmpfs(tmp_path / "disk", "size=4m") as mnt:
        yield mnt


def _fill(disk):
    """Write ``disk/filler`` until the file system is full."""
    with open(disk / "filler", "wb") as f:
        try:
            while True:
                f.write(b"\0" * 65536)
                f.flush()
        except OSError:
            pass


def _fill_when(flag, disk, stop):
    """Fill ``disk`` as soon as ``flag()`` is true (a thread), unless ``stop`` is set first."""
    def fill():
        while not flag():
            if stop.wait(0.02):
                return
        _fill(disk)
    t = threading.Thread(target=fill, daemon=True)
    t.start()
    return t


def test_full_disk_during_a_sweep(small_disk):
    out = small_disk / "s"
    args = ["sweep", out, *SET, "--grid", "preset=weak,strong", "-j", "1", "--no-report",
            "--no-progress", "--set", "dump_bonds=no", "--set", "restart_dt=0"]
    stop = threading.Event()
    filler = _fill_when(lambda: any(out.glob("runs/*/summary.json")), small_disk, stop)
    p = ljbreak(*args)
    stop.set()
    filler.join()
    assert p.returncode == 4, (p.stdout + p.stderr)[-3000:]
    assert "Traceback" not in p.stderr, p.stderr[-3000:]
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith(f"ljbreak: error: {out}") and "errno 28, ENOSPC" in last, last
    assert not list(small_disk.rglob("*.tmp")), list(small_disk.rglob("*.tmp"))
    # with space again, the same command resumes and finishes: a run the full disk failed
    # is redone without --retry-failed (a failure of its environment, not of itself)
    (small_disk / "filler").unlink()
    p = ljbreak(*args)
    assert p.returncode == 0, p.stderr[-3000:]
    assert [r["status"] for r in table_without_timing(out / "results.csv")] == ["ok", "ok"]


# ---------------------------------------------------------------- the stage-1 cache invariant
def assert_cache_invariant(cache):
    """Every entry of the cache has its checksum beside it, and the checksum matches."""
    for entry in cache.glob("stage1-*.restart"):
        sums = entry.with_name(entry.name + ".sha256")
        assert sums.is_file(), f"{entry} without its checksum"
        assert sums.read_text().strip() == hashlib.sha256(entry.read_bytes()).hexdigest(), entry


#: Programs on the deck's shell line that writes an entry, replaced by a failing copy:
#: ``$REAL`` is the real program. The last mv is the one that moves the restart into place.
SHIMS = {
    "checksum fails": ("sha256sum", "exit 1"),
    "checksum is garbage": ("sha256sum", "cat > /dev/null; echo not-a-checksum"),
    "write fails": ("cut", "cat > /dev/null; echo 'cut: write error: No space left on device' >&2; exit 1"),
    "last mv fails": ("mv", 'case "$2" in *.restart) exit 1 ;; esac; exec "$REAL" "$@"'),
    "killed before the last mv": ("mv", 'case "$2" in *.restart) kill -9 "$(ps -o ppid= -p "$PPID" | tr -d " ")"; exit 137 ;; esac; exec "$REAL" "$@"'),
}


@pytest.mark.parametrize("fault", list(SHIMS))
def test_no_cache_entry_without_its_checksum(tmp_path, fault):
    """Whatever step of writing the entry fails, the cache holds no entry without its
    matching checksum, the run does not exit 0, and the next run computes the entry."""
    program, body = SHIMS[fault]
    shims = tmp_path / "shims"
    shims.mkdir()
    shim = shims / program
    shim.write_text(f'#!/bin/sh\nREAL={shutil.which(program)}\n{body}\n')
    shim.chmod(0o755)
    cache = tmp_path / "cache"
    p = soil_deck({**TINY, "preset": "weak", "outdir": tmp_path / "out", "cache": cache},
                  cwd=tmp_path, timeout=120, env={"PATH": f"{shims}:{os.environ['PATH']}"})
    assert p.returncode != 0, p.stdout[-2000:]
    if not fault.startswith("killed"):
        assert "ERROR: soil_layer.in: cache: could not checksum the stage-1 restart" in p.stdout
    assert cache.is_dir() and not list(cache.glob("*.restart")), sorted(cache.iterdir())
    assert_cache_invariant(cache)
    again = _lmp_tiny(tmp_path / "again", cache)
    assert again.returncode == 0, again.stdout[-2000:]
    assert read_record(tmp_path / "again").stage1_computed
    assert len(list(cache.glob("*.restart"))) == 1
    assert_cache_invariant(cache)


def test_full_cache_disk_adds_no_entry(small_disk, tmp_path):
    """The cache on a full file system: the entry cannot be written whole, so none appears."""
    cache = small_disk / "cache"
    cache.mkdir()
    _fill(small_disk)
    p = _lmp_tiny(tmp_path / "out", cache)
    assert p.returncode != 0, p.stdout[-2000:]
    assert not list(cache.glob("*.restart")), sorted(cache.iterdir())
    assert_cache_invariant(cache)


def test_sweep_folder_with_a_space_is_refused_before_anything_is_written(tmp_path):
    out = tmp_path / "my sweep"
    p = ljbreak("sweep", out, *SET, "--set", "preset=weak", "--no-report", "--no-progress")
    assert p.returncode == 2, p.stderr[-2000:]
    assert f"ERROR: soil_layer.in: outdir = {out}/runs/" in p.stderr, p.stderr[-2000:]
    assert "holds a space" in p.stderr
    assert not out.exists()


def test_missing_parent_folders_are_created(tmp_path):
    """-var outdir DIR/runs/weak with runs/ absent: both builds create it (2021's own
    shell mkdir makes no parents), and the cache's parents too."""
    out, cache = tmp_path / "runs" / "weak", tmp_path / "shared" / "s1" / "cache"
    p = _lmp_tiny(out, cache, stage=1)
    assert p.returncode == 0, p.stdout[-2000:]
    assert (out / "COMPLETED").is_file() and len(list(cache.glob("*.restart"))) == 1


def test_a_failed_run_does_not_block_its_retry(tmp_path):
    """A run that failed after opening its log (here: stage 1 not at rest in time) leaves
    log.lammps but no COMPLETED; the same command again runs, warning that it replaces it."""
    out = tmp_path / "out"
    p = _lmp_tiny(out, tmp_path / "cache", stack_tmax=5)
    assert p.returncode == 1 and (out / "log.lammps").is_file(), p.stdout[-2000:]
    assert not (out / "COMPLETED").exists()
    p = _lmp_tiny(out, tmp_path / "cache")
    assert p.returncode == 0, p.stdout[-2000:]
    assert f"WARNING: soil_layer.in: outdir = {out} held the log of a run that did not " \
           "complete; this run replaces it" in p.stdout
    assert (out / "COMPLETED").is_file()
