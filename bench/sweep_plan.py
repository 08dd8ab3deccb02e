"""How long a large sweep takes to plan: from the command to its first run, and to stop.

    scripts/with-lammps current python bench/sweep_plan.py N [--limit S] [--out DIR]
    scripts/with-lammps current python bench/sweep_plan.py --quick --out DIR

Starts ``ljbreak sweep DIR`` over a grid of N runs (N = 10^k, k >= 2: D, gap, seed, t_end,
t_remove and dump_dt of the TINY soil-layer problem, 10 values each, as many of them as N needs),
waits until the first run's folder holds its ``params.json`` (the first run has started),
sends SIGTERM and waits for the sweep to end. Prints the seconds to the first run, the
sweep process's peak memory (VmHWM; its runs and checks not counted), the size of
``sweep.json`` and the seconds SIGTERM took. ``--limit S``: give up (SIGTERM) after S s
without a run. No timing here is a pass/fail: docs/python.md records what it printed.
``--quick``: 100 runs, and ``OUT/check.json`` (ljbreak.lab.common.report_check) on what does not depend
on speed: a run started, the manifest lists every run of the grid in a line of its own
(bytes per run), and SIGTERM ended the sweep as an interrupt (exit status 130).
"""

import argparse
import json
import math
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GRID = {"D": [f"0.{i}" for i in range(1, 10)] + ["1.0"],
        "gap": [str(g) for g in range(6, 16)],
        "seed": [str(s) for s in range(1, 11)],
        "t_end": [str(t) for t in range(30, 40)],
        "t_remove": [str(t) for t in range(1, 11)],
        "dump_dt": [str(t) for t in range(1, 11)]}
FIXED = {"size": "small", "W": "30", "H": "4"}

from ljbreak.lab.common import report_check


def _peak_kib(pid):
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except OSError:
        pass
    return None


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", type=int, nargs="?", help="a power of 10, 100 to 1000000")
    p.add_argument("--quick", action="store_true", help="100 runs, and OUT/check.json")
    p.add_argument("--limit", type=float, default=600.0)
    p.add_argument("--out", help="sweep folder (default: a new temporary one, removed after)")
    p.add_argument("--no-max-runs", action="store_true",
                   help="leave --max-runs out (a tree from before it, to compare)")
    a = p.parse_args()
    if a.quick and (a.runs or 100) != 100 or not a.quick and a.runs is None:
        p.error("give N, or --quick (100 runs)")
    a.runs = a.runs or 100
    k = round(math.log10(a.runs))
    if 10 ** k != a.runs or not 2 <= k <= len(GRID):
        p.error(f"runs: a power of 10 from 100 to 10^{len(GRID)}")
    tmp = None if a.out else tempfile.mkdtemp(prefix="ljbreak-plan-")
    out = Path(a.out or tmp) / "sweep"
    args = [a for n, v in FIXED.items() for a in ("--set", f"{n}={v}")]
    args += [a for n in list(GRID)[:k] for a in ("--grid", f"{n}={','.join(GRID[n])}")]
    args += [a for n in list(GRID)[k:] for a in ("--set", f"{n}={GRID[n][0]}")]
    cmd = [sys.executable, "-m", "ljbreak", "sweep", str(out), *args, "--no-report",
           "--no-progress", "-j", "1"]
    cmd += [] if a.no_max_runs else ["--max-runs", str(a.runs)]
    t0 = time.time()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL)
    peak, started = 0, None
    while proc.poll() is None and time.time() - t0 < a.limit:
        peak = max(peak, _peak_kib(proc.pid) or 0)
        if started is None and (out / "runs").is_dir() and any(
                (d / "params.json").is_file() for d in (out / "runs").iterdir()):
            started = time.time() - t0
            break
        time.sleep(0.05)
    t1 = time.time()
    proc.send_signal(signal.SIGTERM)
    err = proc.communicate()[1]
    stop = time.time() - t1
    manifest = out / "sweep.json"
    size = manifest.stat().st_size if manifest.is_file() else 0
    listed = len(json.loads(manifest.read_text())["runs"]) if manifest.is_file() else 0
    lines = len(manifest.read_text().splitlines()) if manifest.is_file() else 0
    print(f"{a.runs} runs: first run after "
          + (f"{started:.1f} s" if started is not None else f"none in {t1 - t0:.0f} s")
          + f", peak memory {peak / 1024:.0f} MiB, sweep.json {size / 1e6:.1f} MB, "
          f"SIGTERM took {stop:.1f} s (exit status {proc.returncode})")
    if proc.returncode not in (130, -signal.SIGTERM):
        print(err[-2000:], file=sys.stderr)
    if tmp:
        shutil.rmtree(tmp, ignore_errors=True)
    if a.quick:
        # the grid's runs, each on a line of its own beside a header of a few lines, and a
        # few hundred bytes each (their ID, name and six variables)
        return report_check(a.out or ".", "sweep_plan", {
            "runs listed in sweep.json": (listed, a.runs, a.runs),
            "sweep.json lines beyond the runs": (lines - listed, 1, 40),
            "sweep.json bytes per run": (size / max(listed, 1), 50, 500),
            "exit status after SIGTERM": (proc.returncode, 130, 130),
        }, failed=[] if started is not None else [f"no run started within {a.limit:g} s"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
