"""Every benchmark's quick mode, run as a user runs it, judged by the benchmark's own check.

A benchmark is code: a refactor once made every run of bench/bench_pair.py fail and no test
saw it. Each script in bench/ (and inputs/bench/factors.sh) has a quick mode; here it runs
on the build it is meant for, must exit 0, and must leave the ``check.json`` that
``benchlib.report_check`` writes: no failed run, every number finite and inside the range
the script itself declares. The ranges bound results (errors, counts, ratios side by side),
never how fast this machine is, so a busy machine cannot fail them; the time limits only
guard against a hang.
"""

import json
import re
import sys

import pytest

from ljbreak_benchlib import BENCH, assert_check, run

#: script -> (its quick-mode arguments, the build it runs on here). One build each, spread
#: over the two so that neither suite run carries all of them; bench_pair.py runs on both
#: through bench/run.sh (test_run_sh_quick), gpu_bench.py in tests/test_gpu_bench.py.
QUICK = {
    "beam.py": (["--quick"], "debian"),
    "beam_a.py": (["--quick"], "debian"),
    "callgrind.py": (["--quick"], "debian"),
    "cost_error.py": (["--quick"], "current"),
    "decomposition.py": (["--quick"], "debian"),
    "ensemble.py": (["quick", "-j", "2"], "debian"),
    "fire_step.py": (["--quick"], "debian"),
    "regime.py": (["map-quick", "-j", "2"], "debian"),
    "scaling.py": (["--quick"], "current"),
    "shear.py": (["--quick"], "debian"),
    "stage1.py": (["--quick"], "current"),
    "support.py": (["--quick"], "debian"),
    "sweep_plan.py": (["--quick"], "current"),
    "tension.py": (["--quick"], "current"),
    "validate.py": (["--quick"], "current"),
}
#: scripts whose quick mode is a subcommand (map-quick, quick), not --quick
SUBCOMMAND_QUICK = {"regime.py", "ensemble.py"}
ELSEWHERE = {"bench_pair.py": "test_run_sh_quick", "gpu_bench.py": "tests/test_gpu_bench.py"}


@pytest.mark.python_only
def test_every_benchmark_has_a_quick_test():
    """A new bench script must join this suite: none is left out."""
    scripts = {p.name for p in BENCH.glob("*.py") if "__main__" in p.read_text()}
    assert scripts == set(QUICK) | set(ELSEWHERE)
    for name in scripts:
        assert "--quick" in (BENCH / name).read_text() or name in SUBCOMMAND_QUICK, name


@pytest.mark.parametrize("script", [pytest.param(name, marks=pytest.mark.flavor(flavor))
                                    for name, (_, flavor) in sorted(QUICK.items())])
def test_quick_mode(script, tmp_path):
    proc = run([sys.executable, str(BENCH / script), *QUICK[script][0], "--out", str(tmp_path)])
    assert_check(tmp_path, script, proc)


@pytest.mark.flavor("debian", reason="bench/run.sh runs both builds itself: once")
def test_run_sh_quick(tmp_path):
    """bench/run.sh --quick, the command behind the README's performance table: both
    builds, each judged by its check, and their combined report."""
    proc = run(["bash", "bench/run.sh", "--quick", "--repeats", "1", "--out", str(tmp_path)])
    for flavor in ("debian", "current"):
        assert_check(tmp_path, "bench_pair.py", proc, f"check-{flavor}.json")
    combined = json.loads((tmp_path / "results.json").read_text())
    assert set(combined) == {"debian", "current"}
    for flavor, res in combined.items():
        assert res["failures"] == [], (flavor, res["failures"])
        for scene in ("intact", "fracturing"):
            assert {"ljbreak", "ljcut", "emulation"} <= set(res["scenes"][scene]["summary"]), (flavor, scene)


@pytest.mark.flavor("current")
def test_factors_quick():
    """inputs/bench/factors.sh --quick: every row measured, every factor finite."""
    proc = run(["bash", "inputs/bench/factors.sh", "--quick"])
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    rows = re.findall(r"^\| (.+?) \| ([0-9.]+) \| ([0-9.]+) \| ([0-9.]+) \|$", proc.stdout, re.M)
    assert len(rows) == 12, proc.stdout
    for name, a, b, factor in rows:
        assert float(a) > 0 and float(b) > 0 and 0.01 < float(factor) < 1000, (name, a, b, factor)
    assert len(re.findall(r"^4 ranks, grid (slab|auto) .* max/avg [0-9.]+$", proc.stdout, re.M)) == 2
