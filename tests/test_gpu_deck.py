"""The soil-layer deck on the device: ``lmp -sf gpu -pk gpu 1 neigh no -in soil_layer.in``.

Stage 1 runs on lj/cut/gpu, stage 2 on lj/break/gpu, each with its own
stage-1 cache, against the same deck on the CPU styles of the same LAMMPS:
the outcome at t_end in the record (intact and broken bonds, sag) must be the
same for the three presets at ``-var size small``.
"""

import pytest

from ljbreak.record import read_record
from ljbreak_sweeplib import soil_deck
from ljbreak_testlib import GPU_ARGS

pytestmark = pytest.mark.flavor("gpu", reason="scripts/setup.sh gpu builds it")


def run_soil_layer(folder, preset, device, nprocs=1):
    """One run of the deck; returns (intact, broken, sag, released), the screen output and
    the run's record."""
    outdir = folder / f"{device}-{preset}-np{nprocs}"
    proc = soil_deck({"size": "small", "preset": preset, "outdir": outdir,
                      "cache": folder / f"cache-{device}"}, nprocs=nprocs, cwd=folder,
                     args=GPU_ARGS if device == "gpu" else ())
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0, output[-3000:]
    rec = read_record(outdir)
    assert rec.completed and rec.result, output[-3000:]
    r = rec.result
    return (int(r["intact"]), int(r["broken"]), float(r["sag"]), float(r["released"])), output, rec


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("gpu-deck")
    return folder, {(device, preset): run_soil_layer(folder, preset, device)
                    for device in ("cpu", "gpu") for preset in ("weak", "medium", "strong")}


def test_stage1_on_the_device(runs):
    """The first GPU run computes the GPU cache's packing, on lj/cut/gpu; the others reuse it."""
    _, results = runs
    _, first, first_rec = results["gpu", "weak"]
    assert first_rec.stage1_computed
    assert "Using acceleration for lj/cut" in first
    for preset in ("medium", "strong"):
        rec = results["gpu", preset][2]
        assert rec.stage1 == first_rec.stage1 and not rec.stage1_computed


@pytest.mark.parametrize("preset", ["weak", "medium", "strong"])
def test_same_outcome_as_cpu(runs, preset):
    _, results = runs
    (gpu, gpu_out, _), (cpu, _, _) = results["gpu", preset], results["cpu", preset]
    assert "Using acceleration for lj/break" in gpu_out
    assert gpu[:2] == cpu[:2], f"intact, broken: gpu {gpu[:2]}, cpu {cpu[:2]}"
    # the deck records sag and released energy to 6 digits: equal up to the last one
    assert gpu[2] == pytest.approx(cpu[2], rel=1e-5)
    assert gpu[3] == pytest.approx(cpu[3], rel=1e-5)


def test_two_ranks_share_the_device(runs):
    """mpirun -np 2 with one device: the stage-1 cache of the 1-rank run, the same outcome."""
    folder, results = runs
    two, out, _ = run_soil_layer(folder, "medium", "gpu", nprocs=2)
    assert "with 2 proc(s) per device" in out
    assert two[:2] == results["gpu", "medium"][0][:2]
    assert two[2] == pytest.approx(results["gpu", "medium"][0][2], rel=1e-5)
