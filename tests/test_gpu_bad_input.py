"""Bad input for the GPU path: each a clear LAMMPS error, never numbers.

The first test runs on the builds without the GPU package (debian, current),
the others on the gpu flavour.
"""

import subprocess

import pytest

from ljbreak_testlib import GPU_ARGS, HANG, LOAD_LINE, all_thermo_rows, child_env, hex_lattice_box

gpu_only = pytest.mark.flavor("gpu", reason="scripts/setup.sh gpu builds it")

LATTICE = hex_lattice_box(10, 6) + """
pair_style lj/break
pair_coeff 1 1 1.0 1.0
thermo_style custom step pe
fix 1 all nve
fix 2 all enforce2d
run 10
"""


def run_lmp(tmp_path, body, args=(), env=None):
    """``lmp`` on ``body`` (with the load line) in ``tmp_path``; returncode, output, thermo rows."""
    deck = tmp_path / "in.bad"
    deck.write_text(LOAD_LINE + "\n" + body)
    log = tmp_path / "log.bad"
    proc = subprocess.run(["lmp", "-in", deck.name, "-log", log.name, "-nocite", *args],
                          cwd=tmp_path, capture_output=True, text=True, timeout=HANG,
                          stdin=subprocess.DEVNULL, env={**child_env(), **(env or {})})
    rows = all_thermo_rows(log.read_text()) if log.exists() else []
    return proc.returncode, proc.stdout + proc.stderr, rows


def assert_error(result, *phrases):
    returncode, output, rows = result
    assert returncode != 0, output[-2000:]
    assert not rows, "no thermo output may come before the error"
    errors = [line for line in output.splitlines() if line.startswith("ERROR")]
    assert errors, output[-2000:]
    for phrase in phrases:
        assert phrase in errors[0], errors[0]


@pytest.mark.flavor("debian", "current", reason="the builds without the GPU package")
def test_suffix_gpu_without_gpu_package(tmp_path):
    assert_error(run_lmp(tmp_path, LATTICE, GPU_ARGS), "gpu")


@gpu_only
def test_no_opencl_device(tmp_path):
    """No OpenCL platform at all: OCL_ICD_VENDORS names an empty folder."""
    empty = tmp_path / "no-vendors"
    empty.mkdir()
    assert_error(run_lmp(tmp_path, LATTICE, GPU_ARGS, env={"OCL_ICD_VENDORS": str(empty)}))


@gpu_only
def test_device_built_lists_refused(tmp_path):
    """neigh yes (the GPU package's default) builds wrong lists on PoCL: refused by lj/break/gpu."""
    assert_error(run_lmp(tmp_path, LATTICE, ("-sf", "gpu", "-pk", "gpu", "1")),
                 "lj/break/gpu", "neigh no")


@gpu_only
def test_lanes_without_synchronisation_refused(tmp_path):
    """tpa 2 on PoCL: its lanes would be summed in a race (lj/cut/gpu then loses atoms)."""
    assert_error(run_lmp(tmp_path, LATTICE, (*GPU_ARGS, "tpa", "2")), "lj/break/gpu", "tpa 1")


@gpu_only
def test_newton_on_refused(tmp_path):
    assert_error(run_lmp(tmp_path, "newton on\n" + LATTICE, GPU_ARGS), "newton pair off")


@gpu_only
def test_particle_split_refused(tmp_path):
    """The host owns no share of the pairs: split < 1 is refused."""
    assert_error(run_lmp(tmp_path, LATTICE, ("-sf", "gpu", "-pk", "gpu", "1", "neigh", "no",
                                             "split", "0.5")), "split")


@gpu_only
def test_gpu_style_without_package(tmp_path):
    """lj/break/gpu named without package gpu: the GPU package's own error."""
    body = LATTICE.replace("pair_style lj/break", "pair_style lj/break/gpu")
    assert_error(run_lmp(tmp_path, body), "package gpu")

