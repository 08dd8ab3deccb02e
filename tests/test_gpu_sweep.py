"""``ljbreak sweep --gpu G``: the Python runner and sweeps on the device.

The TINY soil-layer problem as a two-run sweep on the GPU package (PoCL here) and on the
CPU styles of the same LAMMPS: the same table (outcome, broken bonds, fragments; sags to
1e-9). Outside the gpu flavour, ``--gpu`` is refused before anything is written.
"""

import json
import re

import pytest

from ljbreak.logio import log_text
from ljbreak_sweeplib import TINY, ljbreak, table_without_timing

ARGS = [*(a for k, v in TINY.items() for a in ("--set", f"{k}={v}")),
        "--grid", "preset=weak,strong", "--no-report", "--no-progress", "-j", "1"]


@pytest.mark.flavor("gpu", reason="scripts/setup.sh gpu builds it")
def test_gpu_sweep_gives_the_cpu_table(tmp_path):
    tables = {}
    for device, extra in (("cpu", []), ("gpu", ["--gpu", "1"])):
        out = tmp_path / device
        p = ljbreak("sweep", out, *ARGS, *extra)
        assert p.returncode == 0, p.stderr[-3000:]
        tables[device] = table_without_timing(out / "results.csv")
        for r in tables[device]:
            runner = json.loads((out / "runs" / r["run_id"] / "runner.json").read_text())
            assert runner["gpus"] == (1 if device == "gpu" else 0)
            log = log_text(out / "runs" / r["run_id"] / "out" / "log.lammps")
            # lj/break/gpu answers to the name lj/break; its neighbour list is a full one
            on_device = re.search(r"\(1\) pair lj/break, perpetual\n\s+attributes: full", log)
            assert bool(on_device) == (device == "gpu")
    cpu, gpu = tables["cpu"], tables["gpu"]
    assert [r["run_id"] for r in cpu] == [r["run_id"] for r in gpu]
    for c, g in zip(cpu, gpu):
        for key in ("status", "crack_outcome", "any_bond_broken", "broken_bonds", "fragments",
                    "first_break_time"):
            assert c[key] == g[key], (key, c[key], g[key])
        for key in ("final_sag", "peak_sag", "broken_fraction"):
            assert float(g[key]) == pytest.approx(float(c[key]), rel=1e-9, abs=1e-12), key


@pytest.mark.flavor("debian", "current", reason="the refusal is for builds without the GPU package")
def test_gpu_switch_without_the_gpu_package_is_refused(tmp_path):
    p = ljbreak("sweep", tmp_path / "never", *ARGS, "--gpu", "1")
    assert p.returncode == 2 and "has no GPU package" in p.stderr, p.stderr
    assert not (tmp_path / "never").exists()
