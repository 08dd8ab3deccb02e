"""A sweep of 20 runs killed at random (kill -9 of runners and of the sweep), continued until
every run ended.

Its table must end equal to an undisturbed sweep's, with nothing lost or
duplicated on the way. A runner killed while its sweep lives is recorded as
failed ("killed by signal 9"), by its environment (a kill from outside): the next
sweep process of the folder runs it again, without --retry-failed.
When and what to kill comes from a seeded generator: a new seed each time,
printed in every assertion message; LJBREAK_STRESS_SEED=N replays its choices
(the timing of the runs is the machine's). Runs only with the current build.
"""

import json
import os
import random
import signal
import subprocess
import sys
import time

import pytest

from ljbreak.record import read_record
from ljbreak_testlib import HANG, child_env
from ljbreak_sweeplib import (REPO, TINY, ljbreak, runner_processes, table_without_timing,
                              wait_for)

pytestmark = pytest.mark.flavor("current", reason="the sweep's kill-and-continue stress runs "
                                                   "once")


def sweep_args(*grid):
    """The TINY weak-preset problem over ``grid`` (NAME=V1,V2,...), two runs at a time."""
    return [*(a for k, v in TINY.items() if k != "t_end" for a in ("--set", f"{k}={v}")),
            "--set", "preset=weak", *(a for g in grid for a in ("--grid", g)),
            "-j", "2", "--no-report", "--no-progress"]


# 2 stage-1 packings (seed) x 10 lengths: runs of 1-3 s.
ARGS = sweep_args("seed=1,2", "t_end=" + ",".join(str(t) for t in range(30, 130, 10)))
KILLS = ["sweep"] * 4 + ["runner"] * 8     # in a random order, then the sweep may finish


@pytest.fixture(scope="module")
def undisturbed(tmp_path_factory):
    folder = tmp_path_factory.mktemp("undisturbed") / "sweep"
    p = ljbreak("sweep", folder, *ARGS)
    assert p.returncode == 0, p.stderr[-3000:]
    rows = table_without_timing(folder / "results.csv")
    assert len(rows) == 20 and all(r["status"] == "ok" for r in rows), rows
    return rows, _files(folder)


def _files(folder):
    return sorted(str(f.relative_to(folder)) for f in folder.rglob("*") if f.is_file())


def _state(pid):
    """A process's state letter (R, S, T, Z, ...), None once it is gone."""
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return None


def _kill_while_alive(pid):
    """kill -9 ``pid`` unless it has ended (True: killed).

    A runner may end between the look-up and the kill, and a kill of a process
    that has exited (not yet reaped) does nothing: stop it first, then kill it
    only if it stopped rather than ended.
    """
    try:
        os.kill(pid, signal.SIGSTOP)
    except ProcessLookupError:
        return False
    wait_for(lambda: _state(pid) in ("T", "t", "Z", None))
    if _state(pid) in ("Z", None):
        return False
    os.kill(pid, signal.SIGKILL)
    return True


def _start_sweep(folder, args, output):
    with open(output, "w") as out:
        return subprocess.Popen([sys.executable, "-m", "ljbreak", "sweep", str(folder), *args],
                                cwd=REPO, stdout=out, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=child_env())


def _summary(run_dir):
    try:
        return json.loads((run_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None


def _check_table(folder, expected, killed, finished, why):
    """What the table says so far: every run once, in order; finished ones as undisturbed.

    ``finished``: ``{run folder: summary.json's mtime}`` of the runs seen finished
    and ok so far, which no continued sweep may redo; updated.
    """
    for run_dir, mtime in finished.items():
        assert (run_dir / "summary.json").stat().st_mtime_ns == mtime, \
            f"{run_dir.name}: finished, but redone\n{why()}"
    for run_dir in (folder / "runs").glob("*"):
        if (_summary(run_dir) or {}).get("status") == "ok":
            finished.setdefault(run_dir, (run_dir / "summary.json").stat().st_mtime_ns)
    if not (folder / "results.csv").is_file():
        return
    rows = table_without_timing(folder / "results.csv")
    assert [r["run_id"] for r in rows] == [r["run_id"] for r in expected], why()
    for got, want in zip(rows, expected):
        if got["status"] == "ok":
            assert got == want, why()
        elif got["status"] == "failed":
            assert got["run_id"] in killed, f"{got}\n{why()}"
        else:
            assert got["status"] == "pending", f"{got}\n{why()}"
    assert {p.name for p in (folder / "runs").iterdir()} <= {r["run_id"] for r in expected}, why()


def test_sweep_killed_at_random_continues_to_the_undisturbed_table(tmp_path, undisturbed):
    undisturbed, undisturbed_files = undisturbed
    seed = int(os.environ.get("LJBREAK_STRESS_SEED") or random.SystemRandom().randrange(2**32))
    rng = random.Random(seed)
    log = [f"stress seed {seed} (LJBREAK_STRESS_SEED={seed} replays these choices):"]

    def why():
        return "\n".join(log)

    folder = tmp_path / "sweep"
    killed = set()           # runs whose runner was killed -9 while the sweep lived
    killed_now = set()       # ... while the last sweep process lived (the others it redid)
    finished = {}            # runs seen finished and ok: never redone
    kills = rng.sample(KILLS, len(KILLS))
    start = time.time()
    for round_ in range(KILLS.count("sweep") + 1):      # each kill of the sweep ends one
        output = tmp_path / f"sweep-{round_}.txt"
        sweep = _start_sweep(folder, ARGS, output)
        killed_now = set()
        log.append(f"{time.time() - start:6.1f} s: sweep {round_} started")
        while kills and sweep.poll() is None:
            if kills[0] == "sweep":
                time.sleep(rng.uniform(0.5, 4.0))
                if sweep.poll() is not None:
                    break
                kills.pop(0)
                running = len(runner_processes(folder, parent=sweep.pid))
                sweep.kill()
                log.append(f"{time.time() - start:6.1f} s: kill -9 sweep {sweep.pid} "
                           f"({running} runner(s) running)")
                break
            # a runner, at a random moment of its life (they take 1-3 s)
            assert wait_for(lambda: runner_processes(folder, parent=sweep.pid)
                             or sweep.poll() is not None, HANG), why()
            time.sleep(rng.uniform(0.0, 1.5))
            runners = runner_processes(folder, parent=sweep.pid)
            if not runners:
                continue
            pid = rng.choice(sorted(runners))
            run_dir = runners[pid]
            if not _kill_while_alive(pid):      # it ended meanwhile
                continue
            kills.pop(0)
            log.append(f"{time.time() - start:6.1f} s: kill -9 runner {pid} of {run_dir.name}")
            # the living sweep records it at once as failed, with the signal (a runner killed
            # while it exits may have written its own ok summary first: wait for the sweep's)
            assert wait_for(lambda: _state(pid) is None), why()
            assert wait_for(lambda: "exit_code" in (_summary(run_dir) or {})), why()
            s = _summary(run_dir)
            assert s["status"] == "failed" and "killed by signal 9" in s["reason"], \
                f"{s}\n{why()}"
            assert s["failure"] == "environment", f"{s}\n{why()}"
            killed.add(run_dir.name)
            killed_now.add(run_dir.name)
        try:
            rc = sweep.wait(timeout=HANG)
        except subprocess.TimeoutExpired:
            sweep.kill()
            sweep.wait()
            pytest.fail(f"sweep {round_} hung for {HANG} s:\n{output.read_text()[-2000:]}\n{why()}")
        log.append(f"{time.time() - start:6.1f} s: sweep {round_} exit status {rc}")
        _check_table(folder, undisturbed, killed, finished, why)
        if rc != -signal.SIGKILL:
            break
    else:
        pytest.fail(f"the last sweep process did not end by itself\n{why()}")

    # done: what the last sweep process saw killed is failed (a later sweep process redid
    # what its predecessors saw killed), the rest is as undisturbed
    text = output.read_text()
    assert rc == (1 if killed_now else 0), f"{text[-2000:]}\n{why()}"
    rows = table_without_timing(folder / "results.csv")
    assert {r["run_id"] for r in rows if r["status"] != "ok"} == killed_now, why()
    assert all("killed by signal 9" in r["reason"] for r in rows if r["status"] != "ok"), why()

    p = ljbreak("sweep", folder, *ARGS)          # the same command: it redoes them
    assert p.returncode == 0, f"{p.stderr[-3000:]}\n{why()}"
    assert table_without_timing(folder / "results.csv") == undisturbed, why()
    _check_table(folder, undisturbed, set(), finished, why)     # redid only the failed ones
    files = _files(folder)           # no leftovers (*.tmp, *.partial, an attempt's files)
    assert files == undisturbed_files, \
        f"{set(files) ^ set(undisturbed_files)} in one sweep folder only\n{why()}"
    assert wait_for(lambda: not runner_processes(folder)), why()
    print(why())


def test_after_a_killed_stage1_run_the_next_computes_it_alone(tmp_path):
    """One run at a time computes a packing, also after the first one died (found by the
    stress: a failed run used to seed its group, and the rest computed stage 1 side by side)."""
    folder = tmp_path / "sweep"
    sweep = _start_sweep(folder, sweep_args("t_end=30,40,50"), tmp_path / "sweep.txt")
    assert wait_for(lambda: runner_processes(folder, parent=sweep.pid)
                     or sweep.poll() is not None, HANG), "no runner started"
    (pid, first), = runner_processes(folder, parent=sweep.pid).items()   # it runs alone
    os.kill(pid, signal.SIGKILL)
    assert not list((folder / "stage1-cache").glob("*.restart")), "killed after its stage 1"
    assert sweep.wait(timeout=HANG) == 1
    others = [d for d in (folder / "runs").iterdir() if d != first]
    assert [_summary(d)["status"] for d in others] == ["ok", "ok"]
    computed = [d.name for d in others if read_record(d / "out").stage1_computed]
    assert len(computed) == 1, f"stage 1 computed by {computed}"
