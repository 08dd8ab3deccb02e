"""The GPU benchmarks' quick modes on the gpu flavour (PoCL here): bench/gpu_bench.py, and
bench/gpu_device.sh, the one prepared command for a GPU machine, from a copy of its pack.

A GPU machine is lent for a few minutes at most, so the device run must not fail there for
a reason this machine could have shown: both are judged by gpu_bench.py's own check
(benchlib.report_check), as tests/test_bench.py judges the CPU benchmarks.
"""

import os
import shutil
import sys

import pytest

from ljbreak_benchlib import BENCH, assert_check, run

pytestmark = pytest.mark.flavor("gpu", reason="scripts/setup.sh gpu builds it")
PACK_LIMIT = 64 * 2**20     # what the device tool carries


def test_gpu_bench_quick(tmp_path):
    proc = run([sys.executable, str(BENCH / "gpu_bench.py"), "--quick", "--out", str(tmp_path)])
    assert_check(tmp_path, "gpu_bench.py", proc)


def test_gpu_device_run_quick_from_a_copy_of_the_pack(tmp_path):
    """pack, copy the pack elsewhere (as the device tool does), then ``run quick`` from the
    copy: its LAMMPS, plugin and Open MPI, 2 CPU ranks beside lj/break/gpu."""
    pack, copy, out = tmp_path / "pack", tmp_path / "carried", tmp_path / "out"
    env = dict(os.environ, LJBREAK_GPU_PACK=str(pack))
    proc = run(["bash", "bench/gpu_device.sh", "pack"], env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    size = sum(p.stat().st_size for p in pack.rglob("*") if p.is_file() and not p.is_symlink())
    assert size < PACK_LIMIT, f"the pack is {size / 2**20:.1f} MiB"
    shutil.copytree(pack, copy, symlinks=True)
    shutil.rmtree(pack)
    env.update(LJBREAK_GPU_PACK=str(copy), OUT=str(out))
    proc = run(["bash", "bench/gpu_device.sh", "run", "quick"], env=env)
    assert_check(out / "bench-gpu", "gpu_bench.py", proc)
