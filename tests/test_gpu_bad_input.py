"""Bad input for the GPU path: each a clear LAMMPS error, never numbers.

The first test runs on the builds without the GPU package (debian, current),
the others on the gpu flavour.
"""

import pytest

from ljbreak_testlib import GPU_ARGS, all_thermo_rows, hex_lattice_box, run_deck

gpu_only = pytest.mark.flavor("gpu", reason="scripts/setup.sh gpu builds it")

LATTICE = hex_lattice_box(10, 6) + """
pair_style lj/break
pair_coeff 1 1 1.0 1.0
thermo_style custom step pe
fix 1 all nve
fix 2 all enforce2d
run 10
"""


def assert_error(run, *phrases):
    """``run`` (:func:`run_deck`'s) failed with a LAMMPS ERROR holding ``phrases``, before
    any thermo output."""
    assert run.returncode != 0, run.output[-2000:]
    assert not all_thermo_rows(run.log), "no thermo output may come before the error"
    errors = [line for line in run.output.splitlines() if line.startswith("ERROR")]
    assert errors, run.output[-2000:]
    for phrase in phrases:
        assert phrase in errors[0], errors[0]


@pytest.mark.flavor("debian", "current", reason="the builds without the GPU package")
def test_suffix_gpu_without_gpu_package(tmp_path):
    assert_error(run_deck(tmp_path, LATTICE, args=GPU_ARGS), "gpu")


@gpu_only
def test_no_opencl_device(tmp_path):
    """No OpenCL platform at all: OCL_ICD_VENDORS names an empty folder."""
    empty = tmp_path / "no-vendors"
    empty.mkdir()
    assert_error(run_deck(tmp_path, LATTICE, args=GPU_ARGS, env={"OCL_ICD_VENDORS": str(empty)}))


@gpu_only
def test_device_built_lists_refused(tmp_path):
    """neigh yes (the GPU package's default) builds wrong lists on PoCL: refused by lj/break/gpu."""
    assert_error(run_deck(tmp_path, LATTICE, args=("-sf", "gpu", "-pk", "gpu", "1")),
                 "lj/break/gpu", "neigh no")


@gpu_only
def test_lanes_without_synchronisation_refused(tmp_path):
    """tpa 2 on PoCL: its lanes would be summed in a race (lj/cut/gpu then loses atoms)."""
    assert_error(run_deck(tmp_path, LATTICE, args=(*GPU_ARGS, "tpa", "2")), "lj/break/gpu", "tpa 1")


@gpu_only
def test_newton_on_refused(tmp_path):
    assert_error(run_deck(tmp_path, "newton on\n" + LATTICE, args=GPU_ARGS), "newton pair off")


@gpu_only
def test_particle_split_refused(tmp_path):
    """The host owns no share of the pairs: split < 1 is refused."""
    assert_error(run_deck(tmp_path, LATTICE, args=("-sf", "gpu", "-pk", "gpu", "1", "neigh", "no",
                                                   "split", "0.5")), "split")


@gpu_only
def test_gpu_style_without_package(tmp_path):
    """lj/break/gpu named without package gpu: the GPU package's own error."""
    body = LATTICE.replace("pair_style lj/break", "pair_style lj/break/gpu")
    assert_error(run_deck(tmp_path, body), "package gpu")

