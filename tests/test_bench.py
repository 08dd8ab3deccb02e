"""Every benchmark's and study's quick mode, run as a user runs it, judged by its own check.

A benchmark is code: a refactor once made every run of bench/bench_pair.py fail and no test
saw it. Each script in bench/ (speed) and studies/ (physics), and inputs/bench/factors.sh,
has a quick mode; here it runs on the build it is meant for, must exit 0, and must leave
the ``check.json`` that :func:`ljbreak.lab.common.report_check` writes: no failed run,
every number finite and inside the range the script derives for it. The ranges bound
results (errors, counts, theories), never how fast this machine is: speeds are a smoke
run, reported and not checked, so a busy machine cannot fail them; the time limits only
guard against a hang.
"""

import ast
import json
import re
import sys

import pytest

from ljbreak_benchlib import BENCH, STUDIES, assert_check, run

#: script -> (its folder, its quick-mode arguments, the build it runs on here). One build
#: each, spread over the two so that neither suite run carries all of them; bench_pair.py
#: runs on both through bench/run.sh (test_run_sh_quick), gpu_bench.py in
#: tests/test_gpu_bench.py.
QUICK = {
    "beam.py": (STUDIES, ["--quick"], "debian"),
    "bench_3d.py": (BENCH, ["--quick"], "debian"),
    "beam_a.py": (STUDIES, ["--quick"], "debian"),
    "callgrind.py": (BENCH, ["--quick"], "debian"),
    "cost_error.py": (BENCH, ["--quick"], "current"),
    "decomposition.py": (BENCH, ["--quick"], "debian"),
    "ensemble.py": (STUDIES, ["quick", "-j", "2"], "debian"),
    "fire_step.py": (STUDIES, ["--quick"], "debian"),
    "lab.py": (STUDIES, ["--quick"], "current"),
    "regime.py": (STUDIES, ["map-quick", "-j", "2"], "debian"),
    "scaling.py": (BENCH, ["--quick"], "current"),
    "shear.py": (STUDIES, ["--quick"], "debian"),
    "stage1.py": (BENCH, ["--quick"], "current"),
    "support.py": (STUDIES, ["--quick"], "debian"),
    "sweep_plan.py": (BENCH, ["--quick"], "current"),
    "tension.py": (STUDIES, ["--quick"], "current"),
    "validate.py": (STUDIES, ["--quick"], "current"),
}
#: scripts whose quick mode is a subcommand (map-quick, quick), not --quick
SUBCOMMAND_QUICK = {"regime.py", "ensemble.py"}
ELSEWHERE = {"bench_pair.py": "test_run_sh_quick", "gpu_bench.py": "tests/test_gpu_bench.py"}


def scripts():
    """folder -> the scripts in it (the files with a ``__main__``)."""
    return {folder: {p.name for p in folder.glob("*.py") if "__main__" in p.read_text()}
            for folder in (BENCH, STUDIES)}


@pytest.mark.python_only
def test_every_benchmark_has_a_quick_test():
    """A new bench or study script must join this suite: none is left out."""
    found = scripts()
    assert found[BENCH] | found[STUDIES] == set(QUICK) | set(ELSEWHERE)
    for name, (folder, _, _) in QUICK.items():
        assert name in found[folder], (name, folder)
    for folder, names in found.items():
        for name in names:
            assert "--quick" in (folder / name).read_text() or name in SUBCOMMAND_QUICK, name


@pytest.mark.python_only
def test_no_script_imports_another():
    """Scripts build on ljbreak (and ljbreak.lab) only: an import of another script's module
    (bench_pair, tension, beam, ...) or a sys.path hack to reach one fails."""
    names = {p.stem for folder in (BENCH, STUDIES) for p in folder.glob("*.py")}
    found = scripts()
    for folder, script_names in found.items():
        for name in script_names:
            text = (folder / name).read_text()
            assert "sys.path" not in text, name
            imported = {a.name.split(".")[0] for node in ast.walk(ast.parse(text))
                        if isinstance(node, ast.Import) for a in node.names}
            imported |= {node.module.split(".")[0] for node in ast.walk(ast.parse(text))
                         if isinstance(node, ast.ImportFrom) and node.module}
            scripts_imported = imported & names - {"regime_table"}
            assert not scripts_imported, (name, scripts_imported)
    # regime_table is the ensemble study's own analysis, not a script
    assert "regime_table.py" not in found[STUDIES]


@pytest.mark.python_only
def test_each_folder_says_what_it_holds():
    for folder in (BENCH, STUDIES):
        assert (folder / "README.md").is_file(), folder


@pytest.mark.parametrize("script", [pytest.param(name, marks=pytest.mark.flavor(flavor))
                                    for name, (_, _, flavor) in sorted(QUICK.items())])
def test_quick_mode(script, tmp_path):
    folder, args, _ = QUICK[script]
    proc = run([sys.executable, str(folder / script), *args, "--out", str(tmp_path)])
    assert_check(tmp_path, script, proc)


@pytest.mark.flavor("debian", reason="the 2D quick mode runs on current (QUICK)")
def test_lab_quick_mode_in_3d(tmp_path):
    """studies/lab.py --dimension 3 --quick: the 3D specimens' tension, UCS and triaxial test,
    judged by the study's own checks (E below the fcc lattice's, 0 < nu < 0.5, ...)."""
    proc = run([sys.executable, str(STUDIES / "lab.py"), "--dimension", "3", "--quick", "--out", str(tmp_path)])
    assert_check(tmp_path, "lab.py", proc)
    assert "stresses in D/a³ (force per area)" in (tmp_path / "lab3d.md").read_text()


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
