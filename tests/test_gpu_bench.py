"""The GPU benchmarks' quick modes on the gpu flavour (PoCL here): bench/gpu_bench.py, and
bench/gpu_device.sh, the prepared command for a GPU machine, from a copy of its pack inside
a sandbox that hides this machine's Open MPI, PMIx and LAMMPS.

A GPU machine is lent for a few minutes at most, so the device run must not fail there for
a reason this machine could have shown: both are judged by gpu_bench.py's own check
(ljbreak.lab.common.report_check), as tests/test_bench.py judges the CPU benchmarks.
"""

import os
import shutil
import sys

import pytest

from ljbreak_benchlib import BENCH, assert_check, run, sandbox
from ljbreak_testlib import DEVICE_CARRY_BYTES

pytestmark = pytest.mark.flavor("gpu", reason="scripts/setup.sh gpu builds it")


def test_gpu_bench_quick(tmp_path):
    proc = run([sys.executable, str(BENCH / "gpu_bench.py"), "--quick", "--out", str(tmp_path)])
    assert_check(tmp_path, "gpu_bench.py", proc)


def test_gpu_device_run_quick_from_a_copy_of_the_pack(tmp_path):
    """pack, copy the pack elsewhere (as the device tool does), then ``run quick`` from the
    copy in the sandbox: its LAMMPS, plugin, Open MPI and PMIx, lj/break/gpu against CPU
    lj/break row by row, and CPU lj/break on 2 ranks through the pack's mpirun."""
    hidden = run([*sandbox(), "sh", "-c", "! lmp -h >/dev/null 2>&1 && ! /usr/bin/orterun --version >/dev/null 2>&1 "
                  "&& [ -z \"$(find /usr/lib/x86_64-linux-gnu/openmpi /usr/lib/x86_64-linux-gnu/pmix2 -mindepth 1)\" ] "
                  "&& echo hidden"])
    assert hidden.stdout == "hidden\n", f"the sandbox shows this machine's MPI or LAMMPS: {hidden}"
    pack, copy, out = tmp_path / "pack", tmp_path / "carried", tmp_path / "out"
    env = dict(os.environ, LJBREAK_GPU_PACK=str(pack))
    proc = run(["bash", "bench/gpu_device.sh", "pack"], env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    size = sum(p.stat().st_size for p in pack.rglob("*") if p.is_file() and not p.is_symlink())
    assert size < DEVICE_CARRY_BYTES, f"the pack is {size / 2**20:.1f} MiB"
    shutil.copytree(pack, copy, symlinks=True)
    shutil.rmtree(pack)
    env.update(LJBREAK_GPU_PACK=str(copy), OUT=str(out))
    proc = run([*sandbox(), "bash", "bench/gpu_device.sh", "run", "quick"], env=env)
    assert_check(out / "bench-gpu", "gpu_bench.py", proc)
    assert "SMOKE PASS" in proc.stdout and "ljbreak-cpu np2" in (out / "bench-gpu" / "results.md").read_text()
    assert sorted(p.name for p in (out / "bench-gpu").iterdir()) == [
        "check.json", "results.json", "results.md", "run.log"]     # what gpu_device.sh documents
