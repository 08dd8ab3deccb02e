"""lj/break/gpu against CPU lj/break, in the same (gpu flavour) LAMMPS.

The device is whatever OpenCL finds: PoCL's CPU device on these machines.
Every GPU deck is the CPU deck with ``package gpu 1 neigh no`` and ``suffix
gpu`` in front: host-built lists, because PoCL 3.1 builds wrong ones on the
device (docs/gpu.md). The GPU package runs newton pair off; the CPU
reference runs both ways.

Tolerances: the device sums each atom's forces over a full list (both halves
of every pair), the CPU style over a half list, so the two differ by rounding
only: ~1e-15 relative in double precision; 1e-10 is the issue's bound. Break
series must agree step by step: a break one step off would show as a count.
"""

import numpy as np
import pytest

from ljbreak_testlib import (THERMO_EXACT, all_thermo_rows, fcc_lattice, gpu_deck_head,
                             hex_lattice, hex_lattice_box, read_dump, run_deck, tension_commands,
                             tension_specimen, write_data)

pytestmark = pytest.mark.flavor("gpu", reason="scripts/setup.sh gpu builds it")

REL_TOL = 1e-10
DUMP = "dump d all custom {every} forces.dump id fx fy fz\ndump_modify d sort id format float %.17g"


def lattice(dim, seed=7):
    """A perturbed, moving intact lattice: 2D triangular 14 x 12 or 3D fcc 4 x 4 x 4.

    Periodic in every direction. Displacements of 0.03 a keep every bond far
    from b and every non-bond far from a, so that the forces are nonzero and
    nothing breaks; velocities exercise the damping term.

    Returns
    -------
    x, lo, hi, v
    """
    rng = np.random.default_rng(seed)
    if dim == 2:
        nx, ny = 14, 12
        x = hex_lattice(nx, ny)
        lo, hi = [0.0, 0.0, -0.5], [nx, ny * np.sqrt(3.0) / 2.0, 0.5]
        shift = rng.uniform(-0.03, 0.03, (len(x), 3)) * [1, 1, 0]
        v = rng.normal(0, 0.3, (len(x), 3)) * [1, 1, 0]
    else:
        n = 4
        x = fcc_lattice(n, n, n)
        lo, hi = [0.0] * 3, [n * np.sqrt(2.0)] * 3
        shift = rng.uniform(-0.03, 0.03, x.shape)
        v = rng.normal(0, 0.3, x.shape)
    # off the lower box faces, where the lattice's first atoms sit
    inside = np.array([0.25, 0.25, 0.25 if dim == 3 else 0.0])
    return x + shift + inside, lo, hi, v


def intact_deck(dim, device, newton, nprocs, steps):
    head = gpu_deck_head() if device == "gpu" else f"newton {newton}"
    grid = ("2 1 1" if dim == 2 else "1 1 2") if nprocs > 1 else "* * *"
    return "\n".join([
        head,
        "units lj",
        f"dimension {dim}",
        "boundary p p p",
        "atom_modify map array",
        f"processors {grid}",
        "read_data lattice.data",
        "pair_style lj/break",
        "pair_coeff 1 1 1.0 1.0 gamma 0.2",
        "comm_modify vel yes",
        "neighbor 0.3 bin",
        "compute vir all pressure NULL virial",
        "compute net all pair lj/break",
        "thermo_style custom step pe c_vir[1] c_vir[2] c_vir[3] c_vir[4] c_vir[5] c_vir[6] "
        "c_net[1] c_net[2]",
        THERMO_EXACT,
        "thermo 1",
        DUMP.format(every=max(steps, 1)),
        "fix 1 all nve",
        "fix 2 all enforce2d" if dim == 2 else "",
        f"run {steps}",
    ]) + "\n"


def run_case(tmp_path, name, body, nprocs, files):
    """Run ``body`` in its own folder with the given data files; check it finished."""
    folder = tmp_path / name
    folder.mkdir()
    for path, writer in files.items():
        writer(folder / path)
    run = run_deck(folder, body, nprocs=nprocs)
    assert run.returncode == 0, run.output[-3000:]
    return folder, run


def assert_close(gpu, cpu, what, tol=REL_TOL):
    gpu, cpu = np.asarray(gpu, dtype=float), np.asarray(cpu, dtype=float)
    scale = max(np.abs(cpu).max(), 1e-300)
    err = np.abs(gpu - cpu).max() / scale
    assert err <= tol, f"{what}: max |gpu - cpu| / max |cpu| = {err:.3g} > {tol:g}"


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("dim", [2, 3])
def test_intact_lattice_matches_cpu(tmp_path, dim, nprocs):
    """Energy, virial and forces at step 0 and after 20 steps, CPU newton on and off."""
    x, lo, hi, v = lattice(dim)
    data = {"lattice.data": lambda p: write_data(p, x, lo, hi, velocities=v)}
    results = {}
    for device, newton in (("gpu", "off"), ("cpu", "on"), ("cpu", "off")):
        for steps in (0, 20):
            folder, run = run_case(tmp_path, f"{device}-{newton}-{steps}",
                                   intact_deck(dim, device, newton, nprocs, steps), nprocs, data)
            if device == "gpu":
                assert "Using acceleration for lj/break" in run.output
            rows = all_thermo_rows(run.log)
            results[device, newton, steps] = (rows[-1], read_dump(folder / "forces.dump"))
    keys = ["PotEng"] + [f"c_vir[{k}]" for k in range(1, 7)]
    for newton in ("on", "off"):
        for steps in (0, 20):
            (grow, gdump), (crow, cdump) = results["gpu", "off", steps], results["cpu", newton, steps]
            assert crow["c_net[1]"] == gdump["id"].size * (3 if dim == 2 else 6)  # intact
            assert gdump["id"].tolist() == cdump["id"].tolist()
            assert grow["c_net[1]"] == crow["c_net[1]"] and grow["c_net[2]"] == 0
            for key in keys:
                assert_close(grow[key], crow[key], f"{key} step {steps} newton {newton}")
            forces = [np.column_stack([d["fx"], d["fy"], d["fz"]]) for d in (gdump, cdump)]
            assert_close(*forces, f"forces step {steps} newton {newton}")


def fracture_deck(spec, device, nprocs, steps, gamma, every=1):
    head = gpu_deck_head() if device == "gpu" else "newton on"
    grid = ("2 1 1" if spec["dim"] == 2 else "1 1 2") if nprocs > 1 else "* * *"
    return "\n".join([
        head,
        "units lj",
        f"dimension {spec['dim']}",
        f"boundary {spec['boundary']}",
        "atom_modify map array",
        f"processors {grid}",
        "read_data specimen.data",
        "pair_style lj/break",
        f"pair_coeff * * 1.0 1.0 gamma {gamma}",
        tension_commands(spec, 0.05, gamma),
        "compute net all pair lj/break",
        "thermo_style custom step pe ke c_net[1] c_net[2] c_net[3]",
        THERMO_EXACT,
        f"thermo {every}",
        f"run {steps}",
    ]) + "\n"


def specimen_data(spec):
    return {"specimen.data": lambda p: write_data(p, spec["x"], spec["lo"], spec["hi"],
                                                  types=spec["types"], ntypes=3)}


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("case,gamma", [("2d-strip", 0.0), ("3d-bar", 0.5)])
def test_fracture_series_matches_cpu(tmp_path, case, gamma, nprocs):
    """Tension until a crack runs: the same intact/broken counts at every step."""
    spec = tension_specimen(case)
    steps = 2600 if case == "2d-strip" else 1800
    series = {}
    for device in ("gpu", "cpu"):
        _, run = run_case(tmp_path, device, fracture_deck(spec, device, nprocs, steps, gamma),
                          nprocs, specimen_data(spec))
        series[device] = all_thermo_rows(run.log)
    gpu, cpu = series["gpu"], series["cpu"]
    assert [r["Step"] for r in gpu] == [r["Step"] for r in cpu]
    broken = np.array([r["c_net[2]"] for r in cpu])
    assert broken[-1] >= 20, "the scene must fracture"
    for key in ("c_net[1]", "c_net[2]"):
        mismatch = [r["Step"] for r, s in zip(gpu, cpu) if r[key] != s[key]]
        assert not mismatch, f"{key} differs from step {mismatch[0]} on"
    for key in ("PotEng", "KinEng", "c_net[3]"):
        assert_close([r[key] for r in gpu], [r[key] for r in cpu], key, tol=1e-8)


def restart_deck(spec, device, nprocs, steps, gamma, restart_in=None, restart_out=None):
    """The fracture deck, from the data file or continued from ``restart_in``."""
    grid = ("2 1 1" if spec["dim"] == 2 else "1 1 2") if nprocs > 1 else "* * *"
    lines = [gpu_deck_head() if device == "gpu" else "newton on", "units lj",
             f"dimension {spec['dim']}", f"boundary {spec['boundary']}",
             "atom_modify map array", f"processors {grid}"]
    if restart_in:
        lines.append(f"read_restart {restart_in}")
    else:
        lines += ["read_data specimen.data", "pair_style lj/break",
                  f"pair_coeff * * 1.0 1.0 gamma {gamma}"]
    lines += [tension_commands(spec, 0.05, gamma, ramp=restart_in is None),
              "compute net all pair lj/break",
              "thermo_style custom step pe ke c_net[1] c_net[2] c_net[3]",
              THERMO_EXACT, "thermo 10", f"run {steps}",
              f"write_restart {restart_out}" if restart_out else "",
              "write_dump all custom final.dump id x y z vx vy vz modify sort id "
              "format float %.17g"]
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("nprocs", [1, 2])
@pytest.mark.parametrize("first,second", [("gpu", "cpu"), ("cpu", "gpu")])
def test_restart_across_devices(tmp_path, first, second, nprocs):
    """A crack that started before the restart grows on the other device as on the same one."""
    spec = tension_specimen("2d-strip")
    n_before, n_after, gamma = 1600, 1000, 0.2
    ends = {}
    for path in ((first, second), ("cpu", "cpu")):
        name = "-".join(path)
        folder, _ = run_case(tmp_path, name, restart_deck(spec, path[0], nprocs, n_before, gamma,
                                                          restart_out="mid.restart"),
                             nprocs, specimen_data(spec))
        before = all_thermo_rows(folder.joinpath("in.test.log").read_text())
        assert before[-1]["c_net[2]"] > 0, "the crack must start before the restart"
        after = run_deck(folder, restart_deck(spec, path[1], nprocs, n_after, gamma,
                                              restart_in="mid.restart"), nprocs=nprocs,
                         name="in.continue")
        assert after.returncode == 0, after.output[-3000:]
        ends[name] = (all_thermo_rows(after.log), read_dump(folder / "final.dump"))
    (moved, moved_dump), (stayed, stayed_dump) = ends["-".join((first, second))], ends["cpu-cpu"]
    assert [r["Step"] for r in moved] == [r["Step"] for r in stayed]
    assert stayed[-1]["c_net[2]"] > stayed[0]["c_net[2]"], "the crack must grow after it"
    for key in ("c_net[1]", "c_net[2]"):
        assert [r[key] for r in moved] == [r[key] for r in stayed], key
    for key in ("PotEng", "KinEng", "c_net[3]"):
        assert_close([r[key] for r in moved], [r[key] for r in stayed], key, tol=1e-8)
    for key in ("x", "y", "vx", "vy"):
        assert_close(moved_dump[key], stayed_dump[key], key, tol=1e-8)


def test_more_breaks_than_the_event_list_holds(tmp_path):
    """Every bond of a 4,608-atom lattice breaks in one step: 27,648 bond ends, against a
    first event list of 1,024: the device grows it and runs the step again."""
    body = "\n".join([
        "{head}", hex_lattice_box(48, 48), "pair_style lj/break", "pair_coeff 1 1 1.0 1.0",
        "compute net all pair lj/break",
        "thermo_style custom step pe c_net[1] c_net[2] c_net[3]", THERMO_EXACT, "thermo 1",
        "fix 1 all nve", "fix 2 all enforce2d", "run 0",
        "change_box all x scale 1.15 y scale 1.15 remap", "run 2"])
    rows = {}
    for device, head in (("gpu", gpu_deck_head()), ("cpu", "newton on")):
        _, run = run_case(tmp_path, device, body.replace("{head}", head), 1, {})
        rows[device] = all_thermo_rows(run.log)[-1]
    assert rows["cpu"]["c_net[2]"] == 3 * 4608 and rows["cpu"]["c_net[1]"] == 0
    for key in ("c_net[1]", "c_net[2]"):
        assert rows["gpu"][key] == rows["cpu"][key], key
    for key in ("PotEng", "c_net[3]"):
        assert_close(rows["gpu"][key], rows["cpu"][key], key)
