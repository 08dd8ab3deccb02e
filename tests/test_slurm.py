"""Sweeps on a real SLURM (tests/slurm_cluster.py: munged, slurmctld, slurmd on this machine).

One small sweep of the TINY problem, 4 runs in 2 stage-1 groups: a group's first
run fails at run time (stack_tmax = 20 passes the deck's checks, stage 1 does not
settle in time), one run is cancelled with scancel while it runs; the sweep submitted again
(continued) runs only the cancelled run, one with --retry-failed only the failed one; the table
then equals a local sweep's of the same runs. Then docs/cluster.md's chain of
jobs across a time limit. These run on the current build only (CI time); a 2-rank
task under SLURM and the bad-input tests run on both.
"""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from ljbreak.logio import last_error
from ljbreak.record import read_record
from ljbreak_testlib import FLAVOR, HANG, child_env
from ljbreak.parts import whole_restart
from ljbreak_sweeplib import (DECK, REPO, TINY, assert_same_run_table, runner_processes,
                              table_without_timing, wait_for)
from slurm_cluster import ClusterError, SlurmCluster
from test_stage2_resume import result

SET = [a for k, v in TINY.items() for a in ("--set", f"{k}={v}")]
# order matters: weakA and badB are their groups' first runs, so they compute stage 1
RUNS = {"weakA": "preset=weak", "longA": "preset=weak t_end=100",
        "badB": "stack_tmax=20 seed=12345", "weakB": "preset=weak seed=12345"}
SWEEP = [*SET, *[a for n, v in RUNS.items() for a in ("--run", f"name={n} {v}")], "--no-progress"]


def ljbreak(*args, env=None, timeout=HANG):
    return subprocess.run([sys.executable, "-m", "ljbreak", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, stdin=subprocess.DEVNULL, cwd=REPO,
                          env=env or child_env())


#: The long SLURM tests run on one build (CI time); each build runs its ranks under SLURM.
current_only = pytest.mark.flavor("current", reason="CI time")


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = SlurmCluster(tmp_path_factory.mktemp("slurm"))
    try:
        c.start()
    except ClusterError as err:
        c.stop()
        if os.environ.get("CI"):
            pytest.fail(f"SLURM did not start (CI must run these tests): {err}")
        pytest.skip(f"SLURM did not start: {err}")
    yield c
    c.stop()


def _ids(folder):
    runs = json.loads((folder / "sweep.json").read_text())["runs"]
    return {r["name"]: r["run_id"] for r in runs}


def _summary(folder, run_id):
    path = folder / "runs" / run_id / "summary.json"
    return json.loads(path.read_text()) if path.is_file() else None


def _wait_idle(cluster):
    """Until every job has ended, by squeue's answer: one that fails (it can time out on a
    busy machine) is no answer, not an empty queue, and a completing job has not ended."""
    assert wait_for(cluster.idle), (cluster.squeue(states="all"), cluster.logs())


def _task_lines(folder, run_id, notes=False):
    """The outcome lines of every task that worked on ``run_id`` (``notes``: also the lines
    that say how a task starts it: the part it continues, its restart_dt)."""
    lines = []
    for task_output in sorted((folder / "slurm" / "logs").glob("*.out")):
        lines += [s for s in task_output.read_text().splitlines()
                  if s.startswith(f"[slurm] {run_id}: ") and not s.startswith(f"[slurm] {run_id}: /")
                  and (notes or not re.match(r"\[slurm\] \S+: (continuing|restart_dt:) ", s))]
    return lines


def _status(folder, env):
    p = ljbreak("status", folder, env=env)
    assert p.returncode == 0, p.stderr
    return {line.split()[0]: line for line in p.stdout.splitlines()[:-1]}, p.stdout


@current_only
def test_sweep_on_slurm_fails_cancels_resumes(cluster, tmp_path):
    env = cluster.env(child_env())
    out = tmp_path / "sweep"
    p = ljbreak("sweep", out, *SWEEP, "--scheduler", "slurm", "--time", "10", "--partition",
                "debug", env=env)
    assert p.returncode == 0, p.stderr
    assert "2 runs that compute a stage-1 packing first" in p.stderr, p.stderr
    ids = _ids(out)
    jobs = json.loads((out / "slurm" / "jobs.json").read_text())
    assert sorted(jobs) == sorted(ids.values())
    first = jobs[ids["weakA"]]["job"].split("_")[0]
    assert jobs[ids["badB"]]["job"] == f"{first}_2"            # the stage-1 array: runs 0 and 2
    second = jobs[ids["longA"]]["job"].split("_")[0]
    assert second != first and jobs[ids["weakB"]]["job"] == f"{second}_3"

    # at once: a local sweep in the folder refuses; status names the jobs of the runs not
    # finished yet (a loaded machine may be slower than the runs: weakA ok, badB failed)
    local_here = ljbreak("sweep", out, *SWEEP, "--no-report", env=env)
    assert local_here.returncode == 2 and "queued or running on SLURM" in local_here.stderr
    states, text = _status(out, env)
    assert all(re.search(rf"  (queued|running)  .*\(job {jobs[rid]['job']} [A-Z]+\)$|  ok  ",
                         states[rid]) for rid in ids.values() if rid != ids["badB"]), text
    assert re.search(rf"  (queued|running)  .*\(job {jobs[ids['badB']]['job']} [A-Z]+\)$"
                     r"|  failed  .*stack_tmax = 20", states[ids["badB"]]), text
    assert re.search(r"\d+ (queued|running)", text.splitlines()[-1]), text
    # submitted again at once: everything is queued, running or finished, nothing goes twice
    again = ljbreak("sweep", out, *SWEEP, "--scheduler", "slurm", "--time", "10", env=env)
    assert again.returncode == 0 and "0 runs submitted" in again.stderr, again.stderr
    assert json.loads((out / "slurm" / "jobs.json").read_text()) == jobs

    # cancel longA while its LAMMPS runs
    long_dir = out / "runs" / ids["longA"]
    job = jobs[ids["longA"]]["job"]
    assert wait_for(lambda: f"{job}|RUNNING" in (cluster.squeue() or [])
                    and (long_dir / "out" / "log.lammps").is_file()), cluster.squeue()
    subprocess.run(["scancel", job], env=env, check=True)
    _wait_idle(cluster)
    states, text = _status(out, env)
    assert _summary(out, ids["longA"]) is None
    assert "unfinished" in states[ids["longA"]] and "CANCELLED" in states[ids["longA"]], text
    assert "failed" in states[ids["badB"]] and "stack_tmax = 20" in states[ids["badB"]], text
    assert all(" ok " in states[ids[n]] for n in ("weakA", "weakB")), text
    assert text.splitlines()[-1] == "2 ok, 1 failed, 1 unfinished of 4 runs"
    # stage 1 computed once per group: by weakA, and (badB failing) by weakB alone
    records = {n: read_record(out / "runs" / rid / "out") for n, rid in ids.items()}
    computing = [n for n, rec in records.items() if rec.stage1_computed]
    assert computing == ["weakA", "weakB"], computing
    # badB computed it too, and failed in it: its log's error is stage 1's, no packing recorded
    assert records["badB"].stage1 is None, records["badB"].events
    assert "stage 1a not at rest" in (last_error(out / "runs" / ids["badB"] / "out" / "log.lammps") or "")
    assert records["longA"].stage1 and not records["longA"].stage1_computed
    assert len(list((out / "stage1-cache").glob("*.restart"))) == 2

    # continue the sweep: only the cancelled run; then --retry-failed: only the failed one
    kept = {n: (out / "runs" / rid / "summary.json").stat().st_mtime_ns for n, rid in ids.items()
            if n != "longA"}
    p = ljbreak("sweep", out, *SWEEP, "--scheduler", "slurm", "--time", "10", env=env)
    assert p.returncode == 0 and "1 run submitted" in p.stderr, p.stderr
    _wait_idle(cluster)
    assert _summary(out, ids["longA"])["status"] == "ok"
    # its task chose restart_dt from --time 10 and the finished runs' speed
    assert re.search(r" --var restart_dt \S+ ", (long_dir / "command.txt").read_text())
    assert any(" restart_dt: " in line and "per time limit" in line
               for line in _task_lines(out, ids["longA"], notes=True))
    p = ljbreak("sweep", out, *SWEEP, "--scheduler", "slurm", "--time", "10", "--retry-failed",
                env=env)
    assert p.returncode == 0 and "1 run submitted" in p.stderr, p.stderr
    _wait_idle(cluster)
    now = {n: (out / "runs" / ids[n] / "summary.json").stat().st_mtime_ns for n in kept}
    assert [now[n] == kept[n] for n in ("weakA", "badB", "weakB")] == [True, False, True]
    # badB now reuses the packing that weakB computed: stack_tmax only limits stage 1
    assert _summary(out, ids["badB"])["status"] == "ok"
    # every run ran once, badB twice (asked for), longA once after its cancelled attempt
    outcomes = {n: _task_lines(out, rid) for n, rid in ids.items()}
    assert [len(outcomes[n]) for n in RUNS] == [1, 2, 2, 1], outcomes
    assert "stopped by signal" in outcomes["longA"][0] and outcomes["longA"][1].endswith(": ok")

    # the same table as a local sweep of the same runs, also retried; status as for it
    local = tmp_path / "local"
    p = ljbreak("sweep", local, *SWEEP, "-j", "2", "--no-report")
    assert p.returncode == 1, p.stderr[-2000:]
    _, text = _status(local, env)
    assert text.splitlines()[-1] == "3 ok, 1 failed of 4 runs"
    p = ljbreak("sweep", local, *SWEEP, "--no-report", "--retry-failed")
    assert p.returncode == 0, p.stderr[-2000:]
    assert table_without_timing(out / "results.csv") == table_without_timing(local / "results.csv")
    p = ljbreak("report", out, "--no-movie", env=env)
    assert p.returncode == 0, p.stderr[-2000:]
    assert (out / "report.html").is_file()


# ----------------------------------------------------------------- time limits and continuation
#: Two runs with a restart every time unit, one per stage-1 group, so that both compute stage 1
#: in the first array, side by side: "cont" is stopped in stage 2 once its first restart is
#: whole (t = 1 of 200, as test_chain_of_jobs_continues_across_a_job_end), "hold" is held in
#: stage 1.
CONTINUED = {"cont": "preset=weak t_end=200 restart_dt=1",
             "hold": "preset=weak t_end=60 restart_dt=1 seed=12345"}
CONTINUED_SWEEP = [*SET, *[a for n, v in CONTINUED.items() for a in ("--run", f"name={n} {v}")],
                   "--no-progress"]


def holding_env(cluster, folder):
    """The cluster's environment with a ``sha256sum`` on PATH that holds the run named hold in
    stage 1 (its packing being checksummed for the cache) while ``folder/HOLD`` exists, and
    then fails: a task stopped there is certainly in stage 1, and leaves no cache entry."""
    shims = folder / "shims"
    shims.mkdir()
    (shims / "sha256sum").write_text(
        f'#!/bin/sh\ncase "$LJB_TMP" in */runs/hold-*)\n'
        f'  if [ -e {folder}/HOLD ]; then touch {folder}/HELD\n'
        f'    while [ -e {folder}/HOLD ]; do sleep 0.1; done; exit 1; fi ;;\nesac\n'
        f'exec {shutil.which("sha256sum")} "$@"\n')
    (shims / "sha256sum").chmod(0o755)
    (folder / "HOLD").touch()
    env = cluster.env(child_env())
    return {**env, "PATH": f"{shims}:{env['PATH']}"}


def _whole_restart_in(out, name):
    """A wait condition: run ``name``'s running attempt has a whole restart to continue."""
    return whole_restart(out / "runs" / _ids(out)[name] / "out") is not None


def _job_state(cluster, job):
    return next((line.split("|")[1] for line in cluster.squeue(states="all") or []
                 if line.startswith(f"{job}|")), None)


def _time_out(cluster, env, jobs):
    """Give running ``jobs`` a time limit of one minute, already run or soon; wait for TIMEOUT.

    SLURM's limits are whole minutes; it stops a job at its limit within half a minute."""
    for job in jobs:
        subprocess.run(["scontrol", "update", f"JobId={job}", "TimeLimit=1"], env=env, check=True)
    assert wait_for(lambda: all(_job_state(cluster, j) == "TIMEOUT" for j in jobs)), \
        (cluster.squeue(states="all"), cluster.logs())


def _local_table(tmp_path, sweep):
    local = tmp_path / "local"
    p = ljbreak("sweep", local, *sweep, "--no-report")
    assert p.returncode == 0, p.stderr[-2000:]
    return table_without_timing(local / "results.csv")


@current_only
def test_time_limit_in_stage_1_and_2_then_the_next_submission_continues(cluster, tmp_path):
    """A task stopped by its time limit in stage 2 is continued from its last whole restart by
    the next submission; one stopped in stage 1 computes stage 1 again. The run held in
    stage 1 is held by a shim; the one in stage 2 is stopped (SIGSTOP) once it has a whole
    restart, so that the limit finds it there however fast the machine is."""
    out = tmp_path / "sweep"
    env = holding_env(cluster, tmp_path)
    p = ljbreak("sweep", out, *CONTINUED_SWEEP, "--scheduler", "slurm", "--time", "10", env=env)
    assert p.returncode == 0, p.stderr
    ids, jobs = _ids(out), json.loads((out / "slurm" / "jobs.json").read_text())
    assert wait_for(lambda: _whole_restart_in(out, "cont")), cluster.squeue()
    pids = [pid for pid, rd in runner_processes(out).items() if rd.name == ids["cont"]]
    assert pids, "no runner of cont"
    for pid in pids:
        os.kill(pid, signal.SIGSTOP)
    assert wait_for((tmp_path / "HELD").exists), cluster.squeue()
    _time_out(cluster, env, [jobs[ids["cont"]]["job"], jobs[ids["hold"]]["job"]])
    (tmp_path / "HOLD").unlink()                     # (the held shim exits: no cache entry)
    _wait_idle(cluster)
    states, text = _status(out, env)
    assert re.search(r"unfinished .*TIMEOUT; resumes from restart\.\d+ \(1 part so far\)\)$",
                     states[ids["cont"]]), text
    assert " unfinished " in states[ids["hold"]], text
    assert states[ids["hold"]].endswith(f"(job {jobs[ids['hold']]['job']} TIMEOUT)"), text
    assert len(list((out / "stage1-cache").glob("*.restart"))) == 1
    assert not (out / "runs" / ids["hold"] / "out" / "t0.restart").exists()

    p = ljbreak("sweep", out, *CONTINUED_SWEEP, "--scheduler", "slurm", "--time", "10", env=env)
    assert p.returncode == 0 and "2 runs submitted" in p.stderr, p.stderr
    _wait_idle(cluster)
    cont, hold = (out / "runs" / ids[n] for n in ("cont", "hold"))
    assert [_summary(out, ids[n])["parts"] for n in ("cont", "hold")] == [2, 1]
    assert Path(read_record(cont / "out").resumed["from"]) == cont / "part-1"
    assert read_record(hold / "out").stage1_computed
    lines = _task_lines(out, ids["cont"], notes=True)
    # (the stopped task's own last line, if SLURM's SIGKILL let it write it, then the next's)
    assert re.fullmatch(rf"\[slurm\] {ids['cont']}: resuming part-1 from its restart\.\d+ \(part 2\)",
                        lines[-2]) and lines[-1].endswith(": ok") and len(lines) <= 3, lines
    assert _status(out, env)[1].splitlines()[-1] == "2 ok of 2 runs"
    assert_same_run_table(table_without_timing(out / "results.csv"), _local_table(tmp_path, CONTINUED_SWEEP))
    p = ljbreak("report", out, "--no-movie", env=env)
    assert p.returncode == 0 and (out / "report.html").is_file(), p.stderr[-2000:]


@current_only
def test_resubmit_continues_a_run_before_its_time_limit(cluster, tmp_path):
    """--resubmit: SLURM's warning signal (here sent at once with scancel --signal=USR1
    --batch, as --signal=B:USR1@S sends it S seconds before the limit) makes a task in
    stage 2 stop its run and submit the task that continues it; one in stage 1, which has no
    new restart, is left to the next submission."""
    out = tmp_path / "sweep"
    env = holding_env(cluster, tmp_path)
    p = ljbreak("sweep", out, *CONTINUED_SWEEP, "--scheduler", "slurm", "--time", "10",
                "--resubmit", "60", env=env)
    assert p.returncode == 0, p.stderr
    ids, jobs = _ids(out), json.loads((out / "slurm" / "jobs.json").read_text())
    assert jobs[ids["cont"]]["options"]["resubmit"] == 60 and "--resubmit" in jobs[ids["cont"]]["task_args"]
    for name, ready in (("cont", lambda: _whole_restart_in(out, "cont")),
                        ("hold", (tmp_path / "HELD").exists)):
        assert wait_for(ready), cluster.squeue()
        subprocess.run(["scancel", "--signal=USR1", "--batch", jobs[ids[name]]["job"]], env=env,
                       check=True)
    assert wait_for(lambda: _task_lines(out, ids["hold"])), cluster.squeue()
    (tmp_path / "HOLD").unlink()
    _wait_idle(cluster)
    successor = json.loads((out / "slurm" / "jobs.json").read_text())[ids["cont"]]["job"]
    assert successor != jobs[ids["cont"]]["job"]
    lines = _task_lines(out, ids["cont"])
    assert lines[0] == f"[slurm] {ids['cont']}: stopped before the time limit; job {successor} resumes it", lines
    assert lines[-1].endswith(": ok") and _summary(out, ids["cont"])["parts"] == 2, lines
    assert "not resubmitted, left unfinished" in _task_lines(out, ids["hold"])[0]
    assert _summary(out, ids["hold"]) is None
    p = ljbreak("sweep", out, *CONTINUED_SWEEP, "--scheduler", "slurm", "--time", "10",
                "--resubmit", "60", env=env)
    assert p.returncode == 0 and "1 run submitted" in p.stderr, p.stderr
    _wait_idle(cluster)
    assert_same_run_table(table_without_timing(out / "results.csv"), _local_table(tmp_path, CONTINUED_SWEEP))


def test_throttle_account_and_a_job_gone_from_the_queue(cluster, tmp_path):
    """-j J is the arrays' %J; --account reaches sbatch (this cluster has no accounting
    database, and sbatch takes any account then); a run whose job the scheduler no longer
    knows (squeue forgets ended jobs after MinJobAge, and there is no sacct) is unfinished,
    and submitted again. The jobs are held (--sbatch --hold): none needs to run."""
    env = cluster.env(child_env())
    out = tmp_path / "sweep"
    sweep = [*SET, *[a for n in ("a", "b", "c") for a in ("--run", f"name={n} preset=weak")]]
    p = ljbreak("sweep", out, *sweep, "--scheduler", "slurm", "-j", "1", "--account", "proj123",
                "--sbatch=--hold", env=env)
    assert p.returncode == 0, p.stderr
    jobs = json.loads((out / "slurm" / "jobs.json").read_text())
    runs = sorted({j["job"].split("_")[0] for j in jobs.values()})
    assert len(runs) == 2                              # the stage-1 array and the rest
    for job in runs:
        show = subprocess.run(["scontrol", "show", "job", job], env=env, capture_output=True,
                              text=True, check=True).stdout
        assert "ArrayTaskThrottle=1" in show and "Account=proj123" in show, show
    subprocess.run(["scancel", *runs], env=env, check=True)
    _wait_idle(cluster)
    gone = next(iter(jobs))
    jobs[gone]["job"] = "999999_0"
    (out / "slurm" / "jobs.json").write_text(json.dumps(jobs))
    states, text = _status(out, env)
    assert states[gone].endswith("(job 999999_0 not known to the scheduler)"), text
    assert all(states[r].endswith("CANCELLED)") for r in jobs if r != gone), text
    p = ljbreak("sweep", out, *sweep, "--scheduler", "slurm", "--sbatch=--hold", env=env)
    assert p.returncode == 0 and "3 runs submitted" in p.stderr, p.stderr
    subprocess.run(["scancel", "-u", "root"], env=env, check=True)
    _wait_idle(cluster)


def chain_script():
    """docs/cluster.md's soil_layer_chain.sh, its #SBATCH resources set for one core here (and
    a time limit no part reaches on a loaded machine: the test cancels part 1 itself)."""
    text = (REPO / "docs" / "cluster.md").read_text()
    script = re.search(r"```bash\n(#!/bin/bash\n# soil_layer_chain\.sh.*?)```", text, re.S).group(1)
    return re.sub(r"(?m)^#SBATCH .*$", "#SBATCH --job-name=soil-chain --ntasks=1 --time=60", script)


@current_only
def test_chain_of_jobs_continues_across_a_job_end(cluster, tmp_path):
    env = cluster.env(child_env())
    (tmp_path / "soil_layer_chain.sh").write_text(chain_script())
    run = tmp_path / "chain"
    variables = [a for k, v in {**TINY, "preset": "weak", "t_end": "200", "restart_dt": "1"}.items()
                 for a in ("-var", k, v)]
    env.update(DECK=str(DECK), RUN=str(run), VARS=" ".join(variables))
    full = tmp_path / "full"
    p = subprocess.run(["lmp", "-in", DECK, *variables, "-var", "outdir", full, "-var", "cache",
                        tmp_path / "cache", "-log", "none", "-nocite"], capture_output=True,
                       text=True, env=env, cwd=tmp_path, timeout=HANG)
    assert p.returncode == 0, p.stdout[-2000:]
    first = subprocess.run(["sbatch", "--parsable", "soil_layer_chain.sh"], capture_output=True,
                           text=True, env=env, cwd=tmp_path, check=True).stdout.strip()
    # the first job ends after its first restart, as at its time limit (SIGTERM, then SIGKILL)
    assert wait_for(lambda: (run / "part-1" / "restart.200").is_file()), cluster.squeue()
    subprocess.run(["scancel", first], env=env, check=True)
    _wait_idle(cluster)
    assert not (run / "part-1" / "COMPLETED").exists()
    resumed = read_record(run / "part-2").resumed
    assert Path(resumed["from"]) == run / "part-1", resumed
    assert Path(resumed["restart"]).parent == run / "part-1", resumed
    assert Path(resumed["restart"]).name.startswith("restart."), resumed
    assert (run / "part-2" / "COMPLETED").is_file() and not (run / "part-3").exists()
    assert result(run / "part-2") == result(full)


def test_task_runs_its_ranks(cluster, tmp_path):
    # auto: srun --mpi=pmix for Debian's Open MPI, MPICH's own mpirun for the wheel (under
    # srun --mpi=pmi2 it failed in MPI_Init in 5 of 10 tries here); t = 4 only: 2 ranks of
    # TINY take ~25 s with the suite's MPICH yield settings
    env = cluster.env(child_env())
    out = tmp_path / "sweep"
    p = ljbreak("sweep", out, *SET, "--run", "name=w preset=weak t_end=4", "--np", "2",
                "--scheduler", "slurm", env=env)
    assert p.returncode == 0, p.stderr
    _wait_idle(cluster)
    rid = _ids(out)["w"]
    assert _summary(out, rid)["status"] == "ok", (out / "runs" / rid / "stdout.txt").read_text()
    assert json.loads((out / "runs" / rid / "runner.json").read_text())["ranks"] == 2
    command = (out / "runs" / rid / "command.txt").read_text().split()
    assert command[:3] == (["srun", "--ntasks=2", "--mpi=pmix"] if FLAVOR == "debian"
                           else [sys.executable, "-m", "ljbreak.mpirun"])


def test_unknown_partition(cluster, tmp_path):
    out = tmp_path / "s"
    p = ljbreak("sweep", out, *SET, "--scheduler", "slurm", "--partition", "gpu-huge",
                env=cluster.env(child_env()))
    assert p.returncode == 2, p.stderr
    assert "--partition 'gpu-huge': no such partition (sinfo lists: debug)" in p.stderr
    assert not out.exists()


# ----------------------------------------------------------------- bad input, no cluster
@pytest.mark.parametrize("text", ["", "abc", "1:2:3:4", "1-", "-5", "1-2:3:4:5", "10m", "1.5"])
def test_time_limit_that_cannot_parse(tmp_path, text):
    out = tmp_path / "s"
    _fake_sbatch(tmp_path)
    p = ljbreak("sweep", out, *SET, "--scheduler", "slurm", "--time", text,
                env={**child_env(), "PATH": f"{tmp_path}:{os.environ['PATH']}"})
    assert p.returncode == 2, p.stderr
    assert f"--time {text!r}: not a SLURM time limit" in p.stderr and "Traceback" not in p.stderr
    assert not out.exists()


@pytest.mark.parametrize("args, message", [
    (["--resubmit"], "--resubmit 300: needs --time (SLURM sends its warning signal only"),
    (["--resubmit", "600", "--time", "10:00"],
     "--resubmit 600: SLURM signals a task that many seconds before its time limit, which must "
     "be longer (--time 10:00: 600 s)")], ids=["no-time", "too-long"])
def test_resubmit_needs_a_longer_time_limit(tmp_path, args, message):
    out = tmp_path / "s"
    _fake_sbatch(tmp_path)
    p = ljbreak("sweep", out, *SET, "--scheduler", "slurm", *args,
                env={**child_env(), "PATH": f"{tmp_path}:{os.environ['PATH']}"})
    assert p.returncode == 2 and message in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert not out.exists()


def _fake_sbatch(folder):
    """An ``sbatch`` on PATH that fails if called: the time is refused before it is."""
    path = folder / "sbatch"
    path.write_text("#!/bin/sh\necho called >&2\nexit 99\n")
    path.chmod(0o755)


class _Timed:
    """A sweep for :func:`ljbreak.slurm.restart_choice`: one run completed in ``wall`` s to
    t_last = 50 with dt = 0.005 (None: none completed)."""

    def __init__(self, folder, wall):
        from ljbreak.plan import Run
        self.runs = [Run(name="ok", vars={}, run_id="ok-1")]
        self.folder, self.wall = folder, wall
        (folder / "ok-1").mkdir(parents=True, exist_ok=True)
        # the deck's variables as runner.json records them (ljbreak.runparams reads them)
        variables = {"dt": "0.005", "a": "1", "D": "1", "m": "1", "b": "1.2", "Wb": "30",
                     "Heff": "3.46", "N": "150", "gap": "12", "xmid": "15", "t_remove": "2",
                     "t_end": "50", "dump_dt": "1", "g": "0.01"}
        (folder / "ok-1" / "runner.json").write_text(json.dumps({"variables": variables}))

    def summary(self, run):
        return None if self.wall is None else {"status": "ok", "wall_time": self.wall,
                                               "t_last": 50.0, "layer_thickness": 3.46}

    def run_dir(self, run):
        return self.folder / run.run_id


@pytest.mark.python_only
def test_restart_dt_from_the_time_limit(tmp_path):
    from ljbreak.plan import Run
    from ljbreak.slurm import restart_choice

    def choice(wall, limit, **given):
        return restart_choice(_Timed(tmp_path / f"{wall}-{limit}-{len(given)}", wall),
                              Run(name="r", vars=given, run_id="r-1"), limit)
    assert choice(None, 600) == (None, "no run of this sweep has completed yet to time: the deck's "
                                       "t_end/4 until one has")
    # 2 s per time unit: a quarter of 600 s is 75 time units
    value, note = choice(100.0, 600)
    assert value == 75 and note.startswith("75 (a restart every ~150 s at the slowest"), note
    assert choice(100.0, 600, restart_dt="50") == (None, None)     # the run's own, it fits
    value, note = choice(100.0, 600, restart_dt="400")
    assert value is None and "r: restart_dt = 400 takes about 800 s here" in note \
        and "not less than the time limit (600 s)" in note, note
    value, note = choice(100.0, 600, restart_dt="0")
    assert value is None and "restart_dt = 0 writes no restarts" in note, note
    value, note = choice(1e7, 60)        # 2e5 s per time unit: not even dt fits
    assert value == 0.005 and "not less than the time limit (60 s)" in note, note


def test_time_limit_formats():
    from ljbreak.slurm import parse_time
    # MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS (sbatch(1), --time)
    assert [parse_time(t) for t in ("30", "30:15", "2:00:00", "1-12", "1-2:30", "1-02:03:04")] == \
        [30 * 60, 30 * 60 + 15, 2 * 3600, 36 * 3600, 26 * 3600 + 30 * 60, 86400 + 7384]


def test_slurm_options_without_the_scheduler(tmp_path):
    p = ljbreak("sweep", tmp_path / "s", *SET, "--partition", "debug", "--time", "10")
    assert p.returncode == 2 and "--partition, --time: only with --scheduler slurm" in p.stderr
    assert not (tmp_path / "s").exists()


def test_no_sbatch_on_path(tmp_path):
    out = tmp_path / "s"
    (tmp_path / "bin").mkdir()
    p = ljbreak("sweep", out, *SET, "--scheduler", "slurm",
                env={**child_env(), "PATH": str(tmp_path / "bin")})
    assert p.returncode == 2, p.stderr
    assert "--scheduler slurm: no sbatch on PATH" in p.stderr and "Traceback" not in p.stderr
    assert not out.exists()
