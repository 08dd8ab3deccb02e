"""The 3D analyses (ljbreak.sinkhole, 3D cracks) on synthetic packings with known answers.

The packing is a simple cubic block of spacing 1 in a 40 x 40 window (periodic in x and z,
y up), 4 layers thick, points at half-integers so that every surface column of side 1
holds one column of particles. Frame 1 lowers every particle by a Gaussian bowl
s(r) = S exp(-r^2 / (2 i^2)) about the axis x = z = 20: its depth is S (less the
settlement's fall-off at the nearest column, r = 0.71), its width at half depth
2 i sqrt(2 ln 2) and at a tenth 2 i sqrt(2 ln 10), from the Gaussian alone. The cracks
are planes and a line of broken-bond midpoints of known extent, one across the window's
edge.
"""

import math

import numpy as np
import pytest

from ljbreak import analysis as A
from ljbreak import sinkhole as S
from ljbreak.cracks import crack_lengths
from ljbreak.dumpio import open_dump
from ljbreak_testlib import write_dump

pytestmark = pytest.mark.python_only

W, LAYERS, DEPTH, SIGMA = 40, 4, 3.0, 5.0
AXIS = (20.0, 20.0)


def block(seed=None):
    """The cubic block, ``(W * W * LAYERS, 3)``; jittered by 0.05 with a seed."""
    g = np.arange(W) + 0.5
    x, y, z = np.meshgrid(g, np.arange(LAYERS, dtype=float), g, indexing="ij")
    p = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    if seed is not None:
        p += np.random.default_rng(seed).uniform(-0.05, 0.05, p.shape)
    return p


def bowl(p):
    r2 = (p[:, 0] - AXIS[0]) ** 2 + (p[:, 2] - AXIS[1]) ** 2
    return DEPTH * np.exp(-r2 / (2 * SIGMA ** 2))


def universe(tmp_path, frames, columns=None):
    bounds = [[0, W], [-20, LAYERS + 5], [0, W]]
    write_dump(tmp_path / "bowl.dump", [0, 100], np.asarray(frames), bounds, columns=columns)
    u, cols = open_dump(tmp_path / "bowl.dump", dt=0.01, extra=tuple(columns or ()))
    return u, cols


def test_width_at_reads_a_known_profile():
    r = np.arange(10) + 0.5
    s = np.maximum(0, 4 - r)                      # a cone: 3.5 at r = 0.5, 0 from r = 4
    assert S.width_at(r, s, 0.5) == pytest.approx(2 * 2.25)
    # 0.35 lies between the rings at 3.5 (0.5) and 4.5 (0, the cone's foot): linear between them
    assert S.width_at(r, s, 0.1) == pytest.approx(2 * (3.5 + 0.15 / 0.5))
    assert math.isnan(S.width_at(r, np.zeros_like(r), 0.5))
    assert S.width_at(r, np.ones_like(r), 0.5) == 2 * r[-1]   # no edge inside: a lower bound


@pytest.mark.parametrize("seed", [None, 11])
def test_a_gaussian_bowl_is_recovered(tmp_path, seed):
    p = block(seed)
    moved = p.copy()
    moved[:, 1] -= bowl(p)
    u, _ = universe(tmp_path, [p, moved])
    res = S.SubsidenceBowl(u.atoms, center=AXIS, width=W, cell=1.0).run().results
    assert np.allclose(res.settlement[0], 0, atol=0.06) and res.depth[0] == pytest.approx(0, abs=0.06)
    nearest = DEPTH * math.exp(-0.5 / (2 * SIGMA ** 2))   # the column nearest the axis
    assert res.depth[1] == pytest.approx(nearest, abs=0.1)
    half = 2 * SIGMA * math.sqrt(2 * math.log(2))
    tenth = 2 * SIGMA * math.sqrt(2 * math.log(10))
    assert res.bowl_width[1] == pytest.approx(half, rel=0.05)
    assert res.crater_diameter[1] == pytest.approx(tenth, rel=0.05)
    # the profile itself: the Gaussian at each ring, within the columns' spread in the ring
    assert np.allclose(res.settlement[1], DEPTH * np.exp(-res.r ** 2 / (2 * SIGMA ** 2)), atol=0.15)


def test_the_bowl_is_periodic_about_an_axis_at_the_window_edge(tmp_path):
    p = block()
    moved = p.copy()
    d = np.abs(p[:, [0, 2]] - 0.0)
    d = np.minimum(d, W - d)                      # distance to the axis at the corner (0, 0)
    moved[:, 1] -= DEPTH * np.exp(-(d ** 2).sum(axis=1) / (2 * SIGMA ** 2))
    u, _ = universe(tmp_path, [p, moved])
    res = S.SubsidenceBowl(u.atoms, center=(0.0, 0.0), width=W, cell=1.0).run().results
    assert res.bowl_width[1] == pytest.approx(2 * SIGMA * math.sqrt(2 * math.log(2)), rel=0.05)


def test_a_column_at_the_edge_of_the_last_ring_is_left_out(tmp_path):
    """The deck's small window (W = 50, columns of 2 a): a column centre lies exactly at
    r = 24 from the axis, the outer edge of the last ring (12 rings of 2 to r = 24)."""
    g = np.arange(50) + 0.5
    x, z = np.meshgrid(g, g, indexing="ij")
    p = np.column_stack([x.ravel(), np.zeros(x.size), z.ravel()])
    write_dump(tmp_path / "flat.dump", [0, 100], np.array([p, p - [0, 1, 0]]),
               [[0, 50], [-5, 5], [0, 50]])
    u, _ = open_dump(tmp_path / "flat.dump", dt=0.01)
    res = S.SubsidenceBowl(u.atoms, center=(25.0, 25.0), width=50, cell=2.0).run().results
    assert len(res.r) == 12 and res.settlement.shape == (2, 12)
    assert np.allclose(res.settlement[1], 1.0)


def test_the_sag_over_the_axis_follows_the_particles_near_it(tmp_path):
    p = block()
    moved = p.copy()
    moved[:, 1] -= bowl(p)
    u, _ = universe(tmp_path, [p, moved])
    sag = A.MidspanSag(u.atoms, x_mid=AXIS[0], z_mid=AXIS[1], width=2.0, dimension=3).run()
    near = np.hypot(p[:, 0] - AXIS[0], p[:, 2] - AXIS[1]) <= 1.0
    assert near.sum() == 4 * LAYERS
    assert sag.results.sag[1] == pytest.approx(bowl(p)[near].mean())
    strip = A.MidspanSag(u.atoms, x_mid=AXIS[0], width=2.0).run()   # 2D: a strip across z
    assert strip.results.sag[1] < sag.results.sag[1] / 2


def test_damage_from_above_and_in_the_section(tmp_path):
    p = block()
    damage = np.where(np.hypot(p[:, 0] - AXIS[0], p[:, 2] - AXIS[1]) < 5, 1.0, 0.0)
    views = S.damage_views(p, damage, AXIS, W, cell=1.0, section=1.0, bins_y=LAYERS)
    e = views["plan_edges"]
    mid = 0.5 * (e[1:] + e[:-1])
    zc, xc = np.meshgrid(mid, mid, indexing="ij")          # plan is (nz, nx)
    assert np.array_equal(views["plan"], np.where(np.hypot(xc - 20, zc - 20) < 5, 1.0, 0.0))
    sec = views["section"]
    assert sec.shape == (LAYERS, W)
    assert np.array_equal(sec[0], np.where(np.abs(mid - 20) < 5, 1.0, 0.0))


def test_3d_cracks_of_known_extent():
    a, link = 1.0, 1.25
    y, z = np.meshgrid(np.arange(0, 3.01, 0.5), np.arange(0, 9.01, 0.5), indexing="ij")
    plane = np.column_stack([np.full(y.size, 5.5), y.ravel(), z.ravel() + 10])   # 133 points
    zs = np.array([38.5, 39.0, 39.5, 0.0, 0.5, 1.0])
    edge = np.column_stack([np.full(12, 15.5), np.repeat([0.0, 0.5], 6), np.tile(zs, 2)])
    lone = np.array([[30.0, 2.0, 20.0]])
    m = np.vstack([plane, edge, lone])
    got = crack_lengths(m, a, W, link)
    np.testing.assert_allclose(got, [math.hypot(3, 9) + a, math.hypot(0.5, 2.5) + a, a])
    # without the period the crack at the edge is two
    assert len(crack_lengths(m, a, None, link)) == 4
    assert crack_lengths(np.zeros((0, 3)), a, W, link).size == 0


def test_3d_crack_extent_equals_the_brute_force_one():
    rng = np.random.default_rng(5)
    walk = np.cumsum(rng.uniform(-0.5, 0.5, (300, 3)), axis=0) + [10, 2, 10]   # one chain
    (got,) = crack_lengths(walk, 1.0, None, 1.25)
    d = walk[:, None, :] - walk[None, :, :]
    assert got == pytest.approx(np.sqrt((d ** 2).sum(-1)).max() + 1.0)
