"""The force-style cases (``tests/force_styles/*.yaml``) through ``lj/break/gpu``.

The same driver as ``test_force_styles.py`` (``force_styles/driver.py``), as LAMMPS's
``unittest/force-styles`` runs its ``/gpu`` styles: every deck gets ``package gpu 1 neigh
no tpa 1`` and ``suffix gpu`` in front (:func:`ljbreak_testlib.gpu_deck_head`) and runs
newton pair off, the only setting the GPU package has; 1 and 2 ranks sharing the device.
Checked against the same references: first setup and end of the run, restart round trip
(the restart written and read on the device), write_data round trip. ``single()`` and
``extract()`` are the CPU style's own code (``PairLJBreakGPU`` inherits them) and are left
to ``test_force_styles.py``.

Tolerance: each case's own ``epsilon``, as for the CPU style. Both styles run in double
precision (the gpu flavour's default build); the device sums each atom's forces over a full
neighbour list in its own order where the CPU style sums a half list, so the two differ by
rounding only, the size of what separates the CPU style from the numpy model (each case
file states its measured worst). Measured on PoCL over all cases, 1 and 2 ranks (the
driver's differences relative to the largest entry): virial 6e-13 at the first setup,
forces 2e-13 after the run, 5e-14 after the restart, energies below 2e-14. The mixed-precision build is not run here: its rounding
(1e-7) would need other references (``test_gpu_mixed.py`` compares it statistically).
"""

import pytest

from force_styles import cases
from force_styles.driver import init_and_run, restart_round_trip, straight_runs, write_data_round_trip

pytestmark = pytest.mark.flavor("gpu", reason="scripts/setup.sh gpu builds it")

NAMES = cases.names()


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """Cached runs of a case straight through on the device."""
    return straight_runs(tmp_path_factory, device="gpu")


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("name", NAMES)
def test_init_and_run(straight, name, nprocs):
    """First setup and the state after the run equal the model's, on the device."""
    init_and_run(straight, name, "off", nprocs)


@pytest.mark.parametrize("name", NAMES)
def test_restart_round_trip(straight, tmp_path, name):
    """Written and read on the device, the restart continues the run straight through."""
    restart_round_trip(straight, tmp_path, name, 1, device="gpu", newton="off")


@pytest.mark.parametrize("name", NAMES)
def test_write_data_round_trip(straight, tmp_path, name):
    """The device's ``write_data`` keeps the coefficients; read back, a fresh network."""
    write_data_round_trip(straight, tmp_path, name, device="gpu", newton="off")
