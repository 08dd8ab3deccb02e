"""Analyses on synthetic layers whose answers are known, and on a real deck run.

The synthetic layers are triangular lattices at the equilibrium spacing
``a = 1`` (nearest neighbours at 1, next ones at sqrt(3) > b), written as
LAMMPS dump files and read back through :mod:`ljbreak.dumpio`, so the
reader is tested along with the analyses.
"""

import numpy as np
import pytest

from ljbreak import analysis as A
from ljbreak.dumpio import open_dump
from ljbreak.potential import B_OVER_A
from ljbreak_testlib import write_dump

B = A.critical_distance(1.0)

#: The synthetic-lattice tests need no LAMMPS: once, not once per build.
python_only = pytest.mark.python_only


def lattice(nx=30, ny=6, a=1.0):
    """Triangular lattice, rows along x, ``(nx * ny, 2)``."""
    pts = [((i + 0.5 * (j % 2)) * a, j * a * np.sqrt(3) / 2) for j in range(ny) for i in range(nx)]
    return np.array(pts)


def box_for(p, pad=5.0):
    return [[p[..., 0].min() - pad, p[..., 0].max() + pad],
            [p[..., 1].min() - pad - 10, p[..., 1].max() + pad], [-0.5, 0.5]]


def make_dump(tmp_path, frames, columns=None, name="t.dump", shrink_wrap=False, **kw):
    """The frames as a dump read back through ``open_dump``: (universe, its extra columns)."""
    frames = np.asarray(frames)
    if shrink_wrap:  # per-frame bounds, as LAMMPS writes for a shrink-wrapped box
        bounds = np.array([box_for(f, pad=0.1 + k) for k, f in enumerate(frames)])
    else:
        bounds = box_for(frames)
    path = tmp_path / name
    write_dump(path, np.arange(len(frames)) * 100, frames, bounds, columns=columns)
    return open_dump(path, dt=0.01, **kw)


@python_only
def test_rigid_shift_gives_zero_damage(tmp_path):
    p = lattice()
    rng = np.random.default_rng(7)
    frames = [p + rng.uniform(-20, 20, 2) for _ in range(4)]  # random rigid shifts
    u, _ = make_dump(tmp_path, frames, shrink_wrap=True)
    dmg = A.DamageMap(u.atoms, cutoff=B, method="geometry").run()
    assert dmg.results.method == "geometry"
    assert np.all(dmg.results.damage == 0.0)
    # 30 x 6 triangular lattice: 29 bonds in each row, 2 * 30 - 1 between two rows
    assert np.all(dmg.net.intact) and len(dmg.net.pairs) == 6 * 29 + 5 * (2 * 30 - 1)
    fr = A.Fragments(u.atoms, cutoff=B).run()
    assert list(fr.results.n_fragments) == [1, 1, 1, 1]
    # the reader keeps the deck's coordinates although the box moves each frame
    for k, ts in enumerate(u.trajectory):
        np.testing.assert_allclose(u.atoms.positions[:, :2], frames[k], atol=1e-4)
        assert ts.time == pytest.approx(k * 100 * 0.01)


@python_only
def test_rotation_gives_zero_damage(tmp_path):
    p = lattice()
    c, s = np.cos(0.7), np.sin(0.7)
    frames = [p, p @ np.array([[c, s], [-s, c]])]
    u, _ = make_dump(tmp_path, frames)
    dmg = A.DamageMap(u.atoms, cutoff=B).run()
    assert dmg.results.damage.max() == 0.0


def cut_strip(p, cut_x=14.7, opening=0.6):
    """The strip with everything right of ``cut_x`` moved right by ``opening``."""
    q = p.copy()
    q[q[:, 0] > cut_x, 0] += opening
    return q


@python_only
@pytest.mark.parametrize("method", ["bonds", "distance"])
def test_cut_strip_gives_two_fragments(tmp_path, method):
    p = lattice()
    u, _ = make_dump(tmp_path, [p, cut_strip(p)])
    fr = A.Fragments(u.atoms, cutoff=B, method=method).run()
    assert list(fr.results.n_fragments) == [1, 2]
    left = p[:, 0] < 14.7
    labels = fr.results.labels[1]
    assert len(set(labels[left])) == 1 and len(set(labels[~left])) == 1
    assert labels[left][0] != labels[~left][0]
    assert fr.results.largest[1] == max(left.sum(), (~left).sum())


@python_only
def test_cut_strip_that_closes_again_stays_cut(tmp_path):
    """Bonds break for good: closing the cut does not rejoin the bond network."""
    p = lattice()
    u, _ = make_dump(tmp_path, [p, cut_strip(p), p])
    assert list(A.Fragments(u.atoms, cutoff=B, method="bonds").run().results.n_fragments) == [1, 2, 2]
    assert list(A.Fragments(u.atoms, cutoff=B, method="distance").run().results.n_fragments) == [1, 2, 1]
    net = A.ReferenceNetwork(p, B)
    net.update(cut_strip(p))
    broken = (~net.intact).sum()
    net.update(p)
    assert (~net.intact).sum() == broken > 0


@python_only
def test_cut_strip_damage_is_at_the_cut(tmp_path):
    p = lattice()
    u, _ = make_dump(tmp_path, [p, cut_strip(p)])
    dmg = A.DamageMap(u.atoms, cutoff=B, grid=(10, 2)).run()
    d = dmg.results.damage[1]
    near = np.abs(p[:, 0] - 14.7) < 1.0
    assert np.all(d[~near] == 0) and np.all(d[near] > 0)
    # the cut passes between x = 14.5 and 15: one in-row bond per row and one
    # diagonal (14.5 - 15) per pair of rows cross it
    assert (~dmg.net.intact).sum() == 6 + 5
    grid = dmg.results.grid[1]
    assert np.nanmax(grid) > 0 and np.nanmin(grid) == 0


@python_only
def test_damage_column_and_counts_from_dump(tmp_path):
    """With the lj/break/atom columns in the dump, the column methods read them."""
    p = lattice(10, 3)
    n = len(p)
    intact = np.full((2, n), 4.0)
    broken = np.zeros((2, n))
    broken[1, :6] = 1.0  # three broken bonds, counted on both atoms
    intact[1, :6] = 3.0
    damage = broken / (intact + broken)
    u, cols = make_dump(tmp_path, [p, p], columns={"c_dmg[1]": intact, "c_dmg[2]": broken,
                                                   "c_dmg[3]": damage},
                        extra=("damage", "intact", "broken"))
    assert cols == {"damage": "c_dmg[3]", "intact": "c_dmg[1]", "broken": "c_dmg[2]"}
    assert A.DamageMap(u.atoms, cutoff=B).run().results.method == "geometry"  # no columns
    dm = A.DamageMap(u.atoms, columns=cols).run()
    assert dm.results.method == "columns"
    np.testing.assert_allclose(dm.results.damage, damage)


@python_only
def test_known_sag_profile_is_recovered(tmp_path):
    p = lattice(60, 5)
    L = p[:, 0].max() - p[:, 0].min()
    x0 = p[:, 0].min()
    amp = 0.8
    frames = []
    for s in (0.0, 0.5, 1.0):
        q = p.copy()
        q[:, 1] -= s * amp * np.sin(np.pi * (p[:, 0] - x0) / L)
        frames.append(q)
    u, _ = make_dump(tmp_path, frames)
    sag = A.MidspanSag(u.atoms, width=1.0).run()
    np.testing.assert_allclose(sag.results.sag, [0.0, 0.5 * amp, amp], atol=2e-3)
    assert sag.results.peak_sag == pytest.approx(amp, abs=2e-3)
    assert sag.results.final_sag == pytest.approx(amp, abs=2e-3)
    prof = A.LayerProfile(u.atoms, n_bins=30).run()
    expected = -amp * np.sin(np.pi * (prof.results.x - x0) / L)
    # a bin mean of a smooth curve: within the curve's change over a bin
    np.testing.assert_allclose(prof.results.deflection[2], expected, atol=0.03)
    np.testing.assert_allclose(prof.results.deflection[0], 0.0, atol=1e-5)
    # Eulerian surfaces move by the same amount at midspan
    mid = np.argmin(np.abs(prof.results.x - (x0 + L / 2)))
    assert prof.results.top[0, mid] - prof.results.top[2, mid] == pytest.approx(amp, abs=0.05)
    # bending this gentle breaks no bond
    assert A.DamageMap(u.atoms, cutoff=B, method="geometry").run().net.intact.all()


@python_only
def test_sag_reference_time(tmp_path):
    p = lattice(20, 3)
    frames = [p, p, p - [0, 0.3], p - [0, 0.9]]
    u, _ = make_dump(tmp_path, frames)  # times 0, 1, 2, 3
    sag = A.MidspanSag(u.atoms, ref_time=2.0).run()
    assert sag.results.ref_frame == 2
    np.testing.assert_allclose(sag.results.sag, [-0.3, -0.3, 0.0, 0.6], atol=1e-5)


# ----------------------------------------------------------------- a real run of the deck
import json  # noqa: E402

from ljbreak import scenario  # noqa: E402
from ljbreak.dumpio import read_bond_dump  # noqa: E402
from ljbreak.logio import read_log  # noqa: E402
from ljbreak.errors import LJBreakInputError  # noqa: E402
from ljbreak.runparams import RunParams  # noqa: E402
from ljbreak.postprocess import stage2_thermo  # noqa: E402


def test_real_run_summary(tiny_weak_run):
    s = json.loads((tiny_weak_run / "summary.json").read_text())
    assert s["status"] == "ok"
    assert s["broken_before_removal"] == 0          # nothing breaks while supported
    assert s["first_break_time"] > s["t_remove"]
    assert s["final_sag"] > 1.0 and s["peak_sag"] >= s["final_sag"] - 1e-9
    assert 0 < s["broken_fraction"] < 1
    assert s["fragments"] >= 1
    assert s["lammps_version"] and s["plugin_version"].startswith("0.")


def test_real_run_dump_agrees_with_thermo(tiny_weak_run):
    """The reader and MidspanSag reproduce the deck's own v_sag at the dump steps."""
    p = RunParams.from_run_dir(tiny_weak_run)
    u, _ = open_dump(tiny_weak_run / "out" / scenario.FRAMES, dt=p.dt)
    assert u.atoms.n_atoms == p.N
    sag = A.MidspanSag(u.atoms, x_mid=p.xmid, width=2 * p.a).run()
    th = stage2_thermo(read_log(tiny_weak_run / "out" / scenario.LOG), p.dt)
    at = {int(s): v for s, v in zip(th["step"], th["sag"])}
    pairs = [(sag.results.sag[k], at[int(st)]) for k, st in enumerate(sag.results.step) if int(st) in at]
    assert len(pairs) >= 10
    mine, deck = np.array(pairs).T
    np.testing.assert_allclose(mine, deck, atol=2e-4)  # float32 positions in MDAnalysis


def test_real_run_fragments_and_breaks(tiny_weak_run):
    p = RunParams.from_run_dir(tiny_weak_run)
    box = [p.box_width, 1e6, 1e6, 90, 90, 90]
    u, cols = open_dump(tiny_weak_run / "out" / scenario.FRAMES, dt=p.dt)
    assert set(u.atoms.types) == {str(scenario.SOIL_TYPE)}      # the soil alone
    bonds = read_bond_dump(tiny_weak_run / "out" / scenario.BONDS, D=p.D, a=p.a)
    dumped = A.Fragments(u.atoms, method="dumped", bonds=bonds).run()
    rebuilt = A.Fragments(u.atoms, cutoff=p.b, method="bonds", box=box).run()
    assert dumped.results.n_fragments[0] == rebuilt.results.n_fragments[0] == 1
    # the geometric rebuild may miss a break between frames: never more fragments
    assert np.all(rebuilt.results.n_fragments <= dumped.results.n_fragments + 1)
    # broken soil-soil bonds seen in the frames never exceed the plugin's count
    th = stage2_thermo(read_log(tiny_weak_run / "out" / scenario.LOG), p.dt)
    geo = A.DamageMap(u.atoms, cutoff=p.b, method="geometry", box=box).run()
    assert 0 < (~geo.net.intact).sum() <= th["broken"][-1]
    # the intact soil-soil bonds at t = 0 are the pairs within b (the plugin's rule)
    ids = set(u.atoms.ids)
    soil0 = sum(1 for i, j in bonds[0] if i in ids and j in ids)
    assert soil0 == len(A.ReferenceNetwork(u.atoms.positions[:, :2], B_OVER_A * p.a, box).pairs)
    # damage from the dump's column is where the geometry says bonds broke
    col = A.DamageMap(u.atoms, method="columns", columns=cols).run().results.damage[-1]
    assert np.all(col[geo.net.damage() > 0] > 0)



@python_only
def test_run_params_bond_form_optional_and_checked():
    """bond_form is 1 for a run made before the deck had it (the network then was every pair
    within b), its value where given, and a value that is not a number is named."""
    older = dict(dt=0.005, a=1, D=0.2, m=1, b=1.1087, Wb=100, Heff=10.39, N=1200, gap=12,
                 xmid=50, t_remove=20, t_end=70, dump_dt=1.75, g=0.02)
    assert RunParams.from_variables(older).bond_form == 1.0
    assert RunParams.from_variables({**older, "bond_form": "0.95"}).bond_form == 0.95
    with pytest.raises(LJBreakInputError, match="'bond_form'"):
        RunParams.from_variables({**older, "bond_form": "abc"})


def test_real_run_params_carry_bond_form(tiny_weak_run):
    """The deck's variables, as the run recorded them, hold bond_form (its default, 1)."""
    assert RunParams.from_run_dir(tiny_weak_run).bond_form == 1.0
    variables = json.loads((tiny_weak_run / "runner.json").read_text())["variables"]
    assert float(variables["bond_form"]) == 1.0
