"""Sweeps a user should not have to get right.

A sweep too big to mean (10^6 runs) is refused by its size before any work, and one that
is meant (``--max-runs``) plans in one pass over its runs; a variable both fixed and
varied is refused by name; a run that failed because of its machine (a full disk, a kill
from outside) is redone by the next sweep while one that failed by itself is not, and
``status`` says which; ``--scheduler slurm`` refusals write nothing; messages count right;
progress away from a terminal is plain lines; the deck's pre-check writes no file.

Stub decks (a ``shell sleep``) stand in for the soil layer where only the sweep is tested;
SLURM's commands are shell scripts on ``PATH`` (no scheduler runs here). Nothing here is
timed: a large sweep is checked by what it counts and writes.
"""

import io
import os
import shutil
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from ljbreak_testlib import HANG, child_env
from ljbreak_sweeplib import DECK, REPO, TINY, ljbreak, table_without_timing, wait_for

SET = [a for k, v in TINY.items() for a in ("--set", f"{k}={v}")]

#: A deck that only sleeps: the runs of a sweep of it are ok in a second or two.
STUB_DECK = """\
variable pause index 0
variable x index 0
variable seed index 1
variable outdir index /tmp
variable cache index /tmp
shell sleep ${pause}
"""


@pytest.fixture
def stub(tmp_path):
    deck = tmp_path / "stub.in"
    deck.write_text(STUB_DECK)
    return deck


def _error(p, *words):
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr[-3000:])
    assert "Traceback" not in p.stderr, p.stderr[-3000:]
    for w in words:
        assert w in p.stderr, p.stderr[-3000:]


def _run(*args, env=None, timeout=HANG):
    """``python -m ljbreak ARGS`` with ``env`` over the children's environment."""
    return subprocess.run([sys.executable, "-m", "ljbreak", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, stdin=subprocess.DEVNULL, cwd=REPO,
                          env={**child_env(), **(env or {})})


# ----------------------------------------------------------------- 1. too big to mean
#: Six of the soil deck's variables, ten values each: 10^6 runs.
MILLION = [a for name, values in (("D", [f"0.{i}" for i in range(1, 10)] + ["1.0"]),
                                  ("gap", range(6, 16)), ("seed", range(1, 11)),
                                  ("t_end", range(30, 40)), ("t_remove", range(1, 11)),
                                  ("dump_dt", range(1, 11)))
           for a in ("--grid", f"{name}={','.join(map(str, values))}")]


@pytest.mark.python_only
def test_a_sweep_too_big_is_refused_by_its_size_before_any_work(tmp_path):
    out = tmp_path / "s"
    # (the timeout guards against the planning the refusal saves: minutes before it)
    _error(ljbreak("sweep", out, *MILLION, timeout=120), "the sweep has 1,000,000 runs",
           "10 D x 10 gap x 10 seed", "more than --max-runs 10,000", "give --max-runs 1000000")
    _error(ljbreak("sweep", out, *MILLION, "--max-runs", "999999", timeout=120),
           "more than --max-runs 999,999")
    spec = tmp_path / "s.toml"
    spec.write_text("max_runs = 5\n[grid]\nD = [0.1, 0.2, 0.3]\ngap = [10, 12]\n")
    _error(ljbreak("sweep", out, "--file", spec, timeout=120), "the sweep has 6 runs",
           "more than --max-runs 5")
    assert not out.exists()


class _Done:
    """A run's process that has ended ok at once (its summary written when it started)."""

    pid, returncode = 0, 0

    def poll(self):
        return 0


@pytest.mark.python_only
def test_a_large_sweep_is_planned_in_one_pass(tmp_path, stub, monkeypatch):
    """Counts, not times: the pre-check's cases, the manifest's bytes per run, and the work
    of scheduling and tabulating a sweep that all runs of one stage-1 group share."""
    from ljbreak import plan, processes
    from ljbreak.precheck import PER_VARIABLE, check_cases
    from ljbreak.sweep import Sweep, build_runs

    grid = {n: [str(v) for v in range(10)] for n in ("A", "B", "C", "D", "E")}
    runs = build_runs(grid, fixed={"size": "small"})
    assert len(runs) == 10 ** 5
    cases, unchecked = check_cases(runs)
    assert len(cases) == 1 + 5 * 9 and not unchecked          # each other value once
    seeds = build_runs({"seed": [str(s) for s in range(1, 10 ** 5 + 1)]})
    cases, unchecked = check_cases(seeds)
    assert len(cases) == 1 + PER_VARIABLE and unchecked == {"seed": 10 ** 5 - 1 - PER_VARIABLE}
    assert {"2", str(10 ** 5)} <= {c["seed"] for c in cases}  # the smallest and the largest

    # the manifest: one line per run, and short ones
    big = [plan.Run({"x": str(i), "seed": "1"}) for i in range(20000)]
    Sweep(tmp_path / "big", big, deck=stub).write_manifest()
    text = (tmp_path / "big" / "sweep.json").read_text()
    assert len(text.splitlines()) < len(big) + 40 and len(text) < 100 * len(big)
    assert [r.run_id for r in Sweep.open(tmp_path / "big").runs] == [r.run_id for r in big]

    # a sweep of one stage-1 group, 50 at a time: no comparison of runs, a few keys per run
    n, jobs = 1000, 50
    runs = [plan.Run({"x": str(i), "seed": "1"}) for i in range(n)]
    counts = {"eq": 0, "key": 0}
    eq, key = plan.Run.__eq__, Sweep.stage1_key

    def counted(name, f):
        def g(*a, **k):
            counts[name] += 1
            return f(*a, **k)
        return g

    def start(cmd, run_dir):
        (Path(run_dir) / "summary.json").write_text('{"status": "ok"}')
        return _Done()

    monkeypatch.setattr(plan.Run, "__eq__", counted("eq", eq))
    monkeypatch.setattr(Sweep, "stage1_key", counted("key", key))
    monkeypatch.setattr(processes, "start", start)
    sweep = Sweep(tmp_path / "s", runs, deck=stub, stage1_vars=("seed",))
    summaries = sweep.run(jobs=jobs, progress=False, stream=io.StringIO())
    assert [s["status"] for s in summaries] == ["ok"] * n
    assert counts["eq"] == 0 and counts["key"] <= 5 * n, counts
    assert len(table_without_timing(tmp_path / "s" / "results.csv")) == n


@pytest.mark.python_only
def test_a_slow_table_is_rewritten_seldom():
    """results.csv is rewritten after a run unless writing it would take more than a sixth of
    the time: a table that takes 1 s to write, runs ending every 0.1 s (a fake clock)."""
    from ljbreak.sweep import _TableWrites
    for cost, expected in ((1.0, range(2, 5)), (0.0, [100])):
        now, writes = [0.0], []
        def write():
            writes.append(now[0])
            now[0] += cost
        table = _TableWrites(write, clock=lambda: now[0])
        for _ in range(100):
            now[0] += 0.1
            table.due()
        assert len(writes) in expected, writes
        table.flush()
        assert not table.dirty


def test_sigterm_stops_a_large_sweep_at_once(tmp_path, stub):
    """12,000 runs (allowed with --max-runs): the first starts, and SIGTERM stops the sweep
    without a pass over the runs (nothing finished: the table is not rewritten)."""
    out = tmp_path / "s"
    proc = subprocess.Popen(
        [sys.executable, "-m", "ljbreak", "sweep", str(out), "--deck", str(stub), "--set",
         "pause=86400", "--grid", "x=" + ",".join(map(str, range(12000))), "--max-runs", "12000",
         "-j", "1", "--no-report", "--no-progress"], cwd=REPO, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL, env=child_env())
    try:
        assert wait_for(lambda: any(out.glob("runs/*/pgid")) or proc.poll() is not None)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=HANG)
    finally:
        proc.kill()
    assert proc.returncode == 130, err[-3000:]
    assert "planning a sweep of 12,000 runs" in err
    assert "interrupted: 0 of 12,000 runs ended" in err, err[-3000:]
    assert not (out / "results.csv").exists()
    assert len((out / "sweep.json").read_text().splitlines()) < 12000 + 40


# ----------------------------------------------------------------- 2. fixed and varied
@pytest.mark.python_only
def test_a_variable_both_fixed_and_varied_is_refused_by_name(tmp_path, stub):
    from ljbreak.errors import LJBreakInputError
    from ljbreak.plan import build_runs

    out = tmp_path / "s"
    _error(ljbreak("sweep", out, "--deck", stub, "--set", "x=1", "--grid", "x=2,3"),
           "x: both fixed (set, --set) and varied (grid, --grid)")
    spec = tmp_path / "s.toml"
    spec.write_text("[set]\nx = 1\nseed = 2\n[grid]\nseed = [3, 4]\n")
    _error(ljbreak("sweep", out, "--deck", stub, "--file", spec), "seed: both fixed")
    _error(ljbreak("sweep", out, "--deck", stub, "--file", spec, "--grid", "x=5,6"),
           "seed, x: both fixed", "drop them from one")
    assert not out.exists()
    with pytest.raises(LJBreakInputError, match="x: both fixed"):
        build_runs({"x": ["1"]}, fixed={"x": "2"})
    # a listed run's own value is its own: set is the default of the listed runs
    (listed,) = build_runs(runs=[{"x": "2"}], fixed={"x": "1", "seed": "3"})
    assert listed.vars == {"x": "2", "seed": "3"}


# ----------------------------------------------------------------- 3. whose failure
@pytest.mark.python_only
def test_environment_failures_are_told_from_the_runs_own(tmp_path):
    from ljbreak.processes import environment_cause

    rd = tmp_path / "run"
    rd.mkdir()
    assert environment_cause(-9, rd, []) == "killed by signal 9 (SIGKILL) from outside the run"
    assert environment_cause(137, rd, []).startswith("killed by signal 9")
    assert environment_cause(-15, rd, []).startswith("killed by signal 15")
    assert environment_cause(-11, rd, ["Segmentation fault"]) is None      # a crash: its own
    for text, name in (("cut: write error: No space left on device", "ENOSPC"),
                       ("OSError: [Errno 28] No space left on device: '/x'", "ENOSPC"),
                       ("ERROR: Cannot open file /x: Read-only file system", "EROFS"),
                       ("[Errno 122] Disk quota exceeded", "EDQUOT"),
                       ("ljbreak: error: /x: ... (errno 28, ENOSPC)", "ENOSPC")):
        assert environment_cause(1, rd, ["", text]).endswith(f"({name})"), text
    for text in ("ERROR: soil_layer.in: D = abc: not a number",
                 "ERROR: Cannot open file /data/none.txt: No such file or directory",
                 "ERROR: soil_layer.in: stage 1 did not come to rest: stack_tmax = 20"):
        assert environment_cause(1, rd, [text]) is None, text
    assert "vanished" in environment_cause(
        1, rd, [f"ERROR: Cannot open file {rd}/out/log.lammps: No such file or directory"])
    assert "vanished" in environment_cause(1, rd, [], vanished=True)


@pytest.mark.python_only
def test_status_says_whose_failure_and_a_rerun_redoes_the_environments(tmp_path, stub):
    from ljbreak.status import sweep_status
    from ljbreak.sweep import Sweep, build_runs, needs_running

    runs = build_runs({"x": ["1", "2", "3"]})
    sweep = Sweep(tmp_path / "s", runs, deck=stub)
    sweep.write_manifest()
    full, own, gone = runs
    sweep.run_dir(full).mkdir(parents=True)
    (sweep.run_dir(full) / "stdout.txt").write_text(
        "Traceback (most recent call last):\nOSError: [Errno 28] No space left on device: 'x'\n")
    sweep.run_dir(own).mkdir(parents=True)
    (sweep.run_dir(own) / "stdout.txt").write_text("ERROR: soil_layer.in: D = abc: not a number\n")
    s_full, s_own = sweep.record(full, 1, 1.0), sweep.record(own, 1, 1.0)
    s_gone = sweep.record(gone, 1, 1.0)         # its folder went while it ran
    assert (s_full["failure"], s_own["failure"], s_gone["failure"]) == \
        ("environment", "run", "environment")
    assert needs_running(s_full) and needs_running(s_gone) and not needs_running(s_own)
    assert needs_running(s_own, retry_failed=True)
    rows = {r["run_id"]: r for r in sweep_status(sweep.folder)}
    assert rows[full.run_id]["state"] == rows[own.run_id]["state"] == "failed"
    assert rows[full.run_id]["detail"].startswith(
        "environment: No space left on device (ENOSPC) (retried on the next run of the sweep)")
    assert rows[own.run_id]["detail"] == "run: ERROR: soil_layer.in: D = abc: not a number " \
                                          "(exit status 1)"
    assert rows[gone.run_id]["detail"].startswith("environment: its run folder vanished")


def test_a_full_disk_is_retried_by_a_plain_rerun_and_a_bad_run_is_not(tmp_path):
    """The stage-1 cache cannot be written (``cut`` fails: No space left on device): that run
    failed by its environment, and the same command, with space again, redoes it; a run that
    failed by itself (stage 1 not at rest in time) stays failed until --retry-failed."""
    shims = tmp_path / "shims"
    shims.mkdir()
    (shims / "cut").write_text("#!/bin/sh\ncat > /dev/null\n"
                               "echo 'cut: write error: No space left on device' >&2\nexit 1\n")
    (shims / "cut").chmod(0o755)
    out = tmp_path / "s"
    args = ["sweep", out, *SET, "--run", "name=bad stack_tmax=20", "--run", "name=full",
            "-j", "1", "--no-report", "--no-progress"]
    p = _run(*args, env={"PATH": f"{shims}:{os.environ['PATH']}"})
    assert p.returncode == 1, p.stderr[-3000:]
    rows = {r["name"]: r for r in table_without_timing(out / "results.csv")}
    assert [rows[n]["status"] for n in ("bad", "full")] == ["failed", "failed"], rows
    assert "failed (environment: retried on the next run of the sweep): full-" in p.stderr
    status = ljbreak("status", out).stdout
    assert "(environment: No space left on device (ENOSPC) (retried on the next run" in status
    assert "(run: ERROR: soil_layer.in: stack_tmax = 20" in status, status
    bad = next(out.glob("runs/bad-*/summary.json"))
    kept = bad.stat().st_mtime_ns
    p = ljbreak(*args)                                   # space again: the same command
    assert p.returncode == 1, p.stderr[-3000:]
    rows = {r["name"]: r for r in table_without_timing(out / "results.csv")}
    assert [rows[n]["status"] for n in ("bad", "full")] == ["failed", "ok"], rows
    assert bad.stat().st_mtime_ns == kept                # not redone
    assert ljbreak("status", out).stdout.splitlines()[-1] == "1 ok, 1 failed of 2 runs"


# ----------------------------------------------------------------- 4. SLURM refusals
def _fake_slurm(folder, sinfo="debug*", max_array=1001):
    """sbatch (refuses, as a cluster without a default partition does), sinfo, squeue and
    scontrol as scripts in ``folder``; the PATH with them first."""
    folder.mkdir(exist_ok=True)
    tools = {"sbatch": "echo 'sbatch: error: Batch job submission failed: No partition "
                       "specified or system default partition' >&2; exit 1",
             "sinfo": f"printf '%s\\n' {sinfo}", "squeue": "exit 0",
             "scontrol": f"echo 'MaxArraySize            = {max_array}'"}
    for name, body in tools.items():
        (folder / name).write_text(f"#!/bin/sh\n{body}\n")
        (folder / name).chmod(0o755)
    return {"PATH": f"{folder}:{os.environ['PATH']}"}


def test_slurm_refusals_write_nothing(tmp_path, stub):
    out = tmp_path / "s"
    sweep = ["sweep", out, "--deck", stub, "--grid", "x=1,2,3", "--scheduler", "slurm"]
    bin_ = tmp_path / "bin"
    _error(_run(*sweep, env=_fake_slurm(bin_, sinfo="debug gpu")),
           "this cluster has no default partition (sinfo lists: debug, gpu): give --partition")
    _error(_run(*sweep, env=_fake_slurm(bin_, max_array=2)), "the sweep has 3 runs",
           "MaxArraySize (2)")
    # what only sbatch itself refuses: nothing of the new sweep stays either
    _error(_run(*sweep, env=_fake_slurm(bin_)), "--parsable failed", "No partition specified",
           "nothing was submitted")
    _error(_run(*sweep, "--time", "soon", env=_fake_slurm(bin_)), "not a SLURM time limit")
    _error(_run(*sweep, "--resubmit", "60", env=_fake_slurm(bin_)), "needs --time")
    assert not out.exists()
    assert ljbreak("status", out).returncode == 2
    # an empty folder the user made (the current folder, say) stays, emptied of the sweep's
    mine = tmp_path / "mine"
    mine.mkdir()
    _error(_run("sweep", mine, *sweep[2:], env=_fake_slurm(bin_)), "nothing was submitted",
           f"what it wrote in {mine} removed")
    assert mine.is_dir() and not any(mine.iterdir())


# ----------------------------------------------------------------- 5. and 6. what it says
def test_a_one_run_sweep_counts_right(tmp_path, stub):
    out = tmp_path / "s"
    p = ljbreak("sweep", out, "--deck", stub, "--set", "x=1", "-j", "2", "--no-report")
    assert p.returncode == 0, p.stderr[-3000:]
    assert "planning a sweep of 1 run\n" in p.stderr
    assert f"starting sweep of 1 run in {out} (1 at a time, 1 rank each)" in p.stderr
    assert "(s)" not in p.stderr, p.stderr
    assert ljbreak("status", out).stdout.splitlines()[-1] == "1 ok of 1 run"


@pytest.mark.python_only
def test_check_counts_frames_right(tmp_path):
    dump = tmp_path / "one.lammpstrj"
    dump.write_text("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp pp\n"
                    "0 1\n0 1\n0 1\nITEM: ATOMS id type x y\n1 1 0.5 0.5\n")
    p = ljbreak("check", dump)
    assert p.returncode == 0 and f"{dump}: dump, 1 frame, step 0, 1 atom" in p.stdout, p


def test_progress_away_from_a_terminal_is_plain_lines(tmp_path, stub):
    """A progress bar redirected to a file is one long line of carriage returns: away from a
    terminal the sweep prints one line per run that ended instead."""
    out = tmp_path / "s"
    p = ljbreak("sweep", out, "--deck", stub, "--grid", "x=1,2", "-j", "1", "--no-report")
    assert p.returncode == 0, p.stderr[-3000:]
    assert "\r" not in p.stderr, repr(p.stderr[-2000:])
    lines = [line for line in p.stderr.splitlines() if line.startswith("[sweep] ")]
    assert [line.split("; ")[1] for line in lines] == [
        "1 of 2 runs ended, 0 failed, 0 running", "2 of 2 runs ended, 0 failed, 0 running"]
    assert all(": ok; " in line for line in lines), lines


@pytest.mark.python_only
def test_quiet_progress_says_where_a_sweep_stands_now_and_then():
    from ljbreak.sweep import _Progress, _Queue, _State

    stream = io.StringIO()
    shown = _Progress(3, 1, 0, stream, progress=True)
    state = _State(_Queue([], lambda r: r), set(), 0)
    shown.tick(state)
    assert stream.getvalue() == ""                 # not yet a minute
    shown.last -= _Progress.EVERY
    shown.tick(state)
    assert stream.getvalue() == "[sweep] 3 of 3 runs ended, 0 failed, 0 running\n"


# ----------------------------------------------------------------- 7. the pre-check
def _files(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def test_the_pre_check_writes_no_file(tmp_path, monkeypatch):
    """``stage check`` runs the deck with -log none and no run folder: nothing is left in
    the current folder, the deck's folder or anywhere else under them."""
    from ljbreak.errors import LJBreakInputError
    from ljbreak.plan import build_runs
    from ljbreak.precheck import check_values

    shutil.copytree(DECK.parent, tmp_path / "deck", ignore=shutil.ignore_patterns("sweeps"))
    deck = tmp_path / "deck" / DECK.name
    here = tmp_path / "here"
    here.mkdir()
    before = _files(tmp_path)
    cmd = [sys.executable, "-m", "ljbreak.runner", "--check", "--deck", str(deck),
           "--var", "stage", "check", "--var", "size", "small"]
    p = subprocess.run(cmd, cwd=here, capture_output=True, text=True, timeout=HANG,
                       env=child_env(), stdin=subprocess.DEVNULL)
    assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]
    p = subprocess.run([*cmd, "--var", "size", "huge"], cwd=here, capture_output=True, text=True,
                       timeout=HANG, env=child_env(), stdin=subprocess.DEVNULL)
    assert p.returncode != 0 and "size = huge" in p.stdout, (p.stdout + p.stderr)[-2000:]
    monkeypatch.chdir(here)
    check_values(deck, build_runs({"D": ["0.5", "1"]}, fixed={"size": "small"}))
    with pytest.raises(LJBreakInputError, match="gap = 0.5"):
        check_values(deck, build_runs({"gap": ["12", "0.5"]}, fixed={"size": "small"}))
    assert _files(tmp_path) == before


def test_sigterm_while_checking_kills_the_checks(tmp_path):
    """SIGTERM while the deck checks the values: exit 130 at once, no check left running."""
    out = tmp_path / "s"
    values = ",".join(f"0.{i}" for i in range(1, 10))
    proc = subprocess.Popen([sys.executable, "-m", "ljbreak", "sweep", str(out), *SET,
                             "--grid", f"D={values}", "--grid", "seed=1,2,3,4"], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL, env=child_env())
    try:
        seen = []      # the checks the predicate saw (a second look may fall between two)

        def started():
            seen[:] = _checks(proc.pid)
            return bool(seen) or proc.poll() is not None
        assert wait_for(started)
        checks = list(seen)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=HANG)
    finally:
        proc.kill()
    assert checks and proc.returncode == 130, err[-3000:]
    assert "interrupted before any run started" in err
    assert wait_for(lambda: not any(_alive(pid) for pid in checks), timeout=30)
    assert not out.exists()


def _alive(pid):
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def _checks(parent):
    """Pids of the ``ljbreak.runner --check`` processes whose parent is ``parent``."""
    found = []
    for entry in Path("/proc").iterdir():
        try:
            words = (entry / "cmdline").read_bytes().split(b"\0")
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if ppid == parent and b"--check" in words and b"ljbreak.runner" in words:
            found.append(int(entry.name))
    return found



# ----------------------------------------------------------------- the pre-check's folders
@pytest.mark.python_only
def test_every_pre_check_case_checks_the_sweeps_own_folders(tmp_path, monkeypatch):
    """The deck tests that outdir and cache can be made and written: every case must be
    given the folders the runs will write, not a made-up path a user cannot write."""
    from ljbreak import precheck
    from ljbreak.plan import build_runs
    seen = []
    monkeypatch.setattr(precheck, "_check_one",
                        lambda checks, deck, case, timeout, paths=None: seen.append(paths))
    runs = build_runs({"D": ["0.2", "0.7", "1"], "gap": ["20", "30"]}, [], {"size": "small"})
    precheck.check_values(DECK, runs, folder=tmp_path / "s")
    assert len(seen) == 4
    assert all(p == {"outdir": str(tmp_path / "s" / "runs" / runs[0].run_id / "out"),
                     "cache": str(tmp_path / "s" / "stage1-cache")} for p in seen), seen


@pytest.mark.skipif(os.geteuid() != 0 or not shutil.which("setpriv"),
                    reason="runs the pre-check as the user nobody: needs root and setpriv")
def test_a_user_who_cannot_write_to_the_root_folder_can_sweep(tmp_path):
    """As a user without write access to / (anyone but root), a grid's pre-check passes."""
    home = Path(tempfile.mkdtemp(prefix="ljbreak-nobody-", dir="/tmp"))
    try:
        home.chmod(0o777)
        code = ("import sys; from ljbreak import precheck; from ljbreak.plan import build_runs; "
                "precheck.check_values(sys.argv[1], build_runs({'D': ['0.2', '0.7']}, [], "
                "{'size': 'small'}), folder=sys.argv[2]); print('checked')")
        p = subprocess.run(["setpriv", "--reuid=nobody", "--regid=nogroup", "--clear-groups",
                            sys.executable, "-c", code, str(DECK), str(home / "sweep")],
                           env={**child_env(), "HOME": str(home)}, cwd=home,
                           capture_output=True, text=True, timeout=HANG)
        assert p.returncode == 0 and "checked" in p.stdout, p.stderr[-2000:]
        assert not (home / "sweep").exists()
    finally:
        shutil.rmtree(home, ignore_errors=True)
