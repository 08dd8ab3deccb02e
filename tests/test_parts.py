"""``ljbreak analyse`` of a run continued with ``-var resume``: the parts read as one run.

A TINY run's copy is cut back as a job's time limit would leave it (no COMPLETED, its log
and newest restart cut at t = 8, its frames and bond dumps running on to t_end: the
overlap the join must drop) and continued into a second part
(``test_stage2_resume.deck``). ``ljbreak analyse`` on the second part must give the
uninterrupted run's summary: the same frames, thermo rows and bonds, joined in time order
once each, the obstacle from the first part, the plugin version from the logs.
"""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ljbreak.logio import log_text
from ljbreak.record import resume_point, read_record
from ljbreak.series import RunResults
from ljbreak_sweeplib import killed_copy, ljbreak, table_without_timing
from ljbreak_testlib import HANG, child_env
from test_stage2_resume import VARS, deck

EXACT = ("N", "D", "a", "W", "H", "box_width", "layer_thickness", "gap", "t_remove", "t_end",
         "t_last", "broken_bonds", "broken_fraction", "broken_before_removal", "first_break_time",
         "fragments", "debris_particles", "n_frames", "crack_outcome", "any_bond_broken",
         "plugin_version", "lammps_version")


def cut_back(full, cut, step):
    """A copy of the finished outdir ``full`` as if killed while it wrote restart.<step>."""
    killed_copy(full, cut, step)
    data = (cut / f"restart.{step}").read_bytes()
    (cut / f"restart.{step}").write_bytes(data[:len(data) // 2])
    log = log_text(cut / "log.lammps").splitlines(keepends=True)
    end = next(k for k, s in enumerate(log) if s.split()[:1] == [str(step)])
    (cut / "log.lammps").write_text("".join(log[:end]))


def test_analyse_reads_a_continued_run_as_one(tmp_path):
    cache = tmp_path / "cache"
    full = tmp_path / "full"
    p = deck(full, cache)
    assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]
    cut_back(full, tmp_path / "part-1", 1600)
    assert resume_point(tmp_path / "part-1") == tmp_path / "part-1" / "restart.1400"
    part2 = tmp_path / "part-2"
    p = deck(part2, cache, resume=tmp_path / "part-1")
    assert p.returncode == 0, (p.stdout + p.stderr)[-2000:]

    summaries = {}
    for name, folder in (("full", full), ("parts", part2)):
        p = ljbreak("analyse", folder)
        assert p.returncode == 0, p.stderr[-3000:]
        summaries[name] = json.loads((folder / "summary.json").read_text())
    whole, parts = summaries["full"], summaries["parts"]
    assert (whole["parts"], parts["parts"]) == (1, 2)
    assert whole["plugin_version"] != "unknown"
    for key in EXACT:
        assert parts[key] == whole[key], key
    # stage 2 after the restart is the same run to ~1e-13 (docs/soil_layer.md), not bitwise
    for key in ("final_sag", "peak_sag", "mean_damage", "energy_drift_before_removal"):
        assert parts[key] == pytest.approx(whole[key], rel=1e-9, abs=1e-12), key
    series = {n: RunResults.load(f / "series.npz") for n, f in (("full", full), ("parts", part2))}
    for key in ("thermo_time", "frame_time", "n_fragments", "obstacle_removed"):
        np.testing.assert_array_equal(getattr(series["parts"], key), getattr(series["full"], key),
                                      err_msg=key)
    np.testing.assert_allclose(series["parts"].thermo_sag, series["full"].thermo_sag,
                               rtol=1e-9, atol=1e-12)
    assert np.all(np.diff(series["parts"].frame_time) > 0)  # in time order, once each


def test_sweep_task_continues_its_last_whole_restart(tmp_path):
    """A SLURM task (``python -m ljbreak.slurm task``, which needs no scheduler to run) finds
    its run stopped in stage 2, as a time limit leaves it: it keeps that attempt as part 1 and
    continues it; the sweep's table is then an uninterrupted sweep's."""
    run = "name=w " + " ".join(f"{k}={v}" for k, v in VARS.items())
    full = tmp_path / "full"
    p = ljbreak("sweep", full, "--run", run, "--no-report", "--no-progress")
    assert p.returncode == 0, p.stderr[-2000:]
    stopped = tmp_path / "stopped"
    shutil.copytree(full, stopped)
    (rid,) = [r.name for r in (stopped / "runs").iterdir()]
    rd = stopped / "runs" / rid
    for name in ("summary.json", "series.npz", "runner.json"):
        (rd / name).unlink()
    shutil.rmtree(rd / "out")
    cut_back(full / "runs" / rid / "out", rd / "out", 1600)
    p = ljbreak("status", stopped)
    assert p.returncode == 0 and p.stdout.splitlines()[0].endswith(
        "  unfinished  w  (resumes from restart.1400 (1 part so far))"), p.stdout
    p = subprocess.run([sys.executable, "-m", "ljbreak.slurm", "task", stopped, "0"],
                       capture_output=True, text=True, timeout=HANG, env=child_env(),
                       stdin=subprocess.DEVNULL)
    assert p.returncode == 0, (p.stdout + p.stderr)[-3000:]
    assert f"[slurm] {rid}: resuming part-1 from its restart.1400 (part 2)" in p.stdout, p.stdout
    assert Path(read_record(rd / "out").resumed["from"]).resolve() == (rd / "part-1").resolve()
    summary = json.loads((rd / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["parts"] == 2, summary
    assert json.loads((rd / "parts.json").read_text())[0]["restart"] == 1400
    assert table_without_timing(stopped / "results.csv") == table_without_timing(full / "results.csv")
    p = ljbreak("status", stopped)
    assert p.returncode == 0 and p.stdout.splitlines()[-1] == "1 ok of 1 run", p.stdout
    p = ljbreak("report", stopped, "--no-movie")
    assert p.returncode == 0 and (stopped / "report.html").is_file(), p.stderr[-2000:]
