"""Cracks (ljbreak.cracks) on synthetic lattices whose cracks are known (the deck's own
run: tests/test_soil_layer.py, test_cracks_and_energies_of_the_weak_run).

The lattice is a triangular one at a = 1 (rows along x, nearest neighbours at 1, the next at
sqrt(3) > b): its bonds are listed by hand, a crack is cut by deleting the bonds that cross a
line, and the expected numbers come from that construction, not from the clustering.
"""

import math

import numpy as np
import pytest

from ljbreak.cracks import Cracks, crack_lengths
from ljbreak.postprocess import BORN_BELOW, CRACK_MIN, crack_outcome
from ljbreak.potential import B_OVER_A
from test_analysis import make_dump

python_only = pytest.mark.python_only
NX, NY = 30, 6


def lattice():
    """``(NX * NY, 2)`` positions; atom ID = index + 1."""
    return np.array([((i + 0.5 * (j % 2)), j * math.sqrt(3) / 2)
                     for j in range(NY) for i in range(NX)])


def nearest_pairs(p):
    """Index pairs at distance 1 (open box)."""
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    i, j = np.nonzero(np.triu(np.abs(d - 1) < 1e-9, 1))
    return np.column_stack([i, j])


def crossing(p, pairs, x0, rows):
    """The bonds that a vertical line at ``x0`` cuts within the first ``rows`` rows."""
    xi, xj = p[pairs[:, 0], 0], p[pairs[:, 1], 0]
    yi, yj = p[pairs[:, 0], 1], p[pairs[:, 1], 1]
    top = (rows - 1) * math.sqrt(3) / 2 + 1e-9
    return (np.minimum(xi, xj) < x0) & (np.maximum(xi, xj) > x0) & (np.maximum(yi, yj) <= top + 0.5)


@python_only
def test_crack_lengths_of_known_sets():
    line = np.column_stack([np.arange(5) * 0.5, np.zeros(5)])        # 5 midpoints a/2 apart
    lone = np.array([[10.0, 10.0]])
    lengths = crack_lengths(np.vstack([line, lone]), a=1.0, width=None, link=1.25)
    np.testing.assert_allclose(lengths, [2.0 + 1.0, 1.0])
    # across the periodic boundary two midpoints 0.4 apart are one crack of length 1.4
    wrap = np.array([[0.2, 1.0], [9.8, 1.0]])
    np.testing.assert_allclose(crack_lengths(wrap, 1.0, width=10.0, link=1.25), [1.4])
    np.testing.assert_allclose(crack_lengths(wrap, 1.0, width=None, link=1.25), [1.0, 1.0])
    assert crack_lengths(np.zeros((0, 2)), 1.0, None, 1.25).size == 0


@python_only
def test_cut_through_half_the_rows_and_a_lone_break(tmp_path):
    p = lattice()
    pairs = nearest_pairs(p)
    ids = pairs + 1
    cut = crossing(p, pairs, x0=14.75, rows=3)       # a crack up from the bottom, 3 rows high
    lone = np.nonzero((np.abs(p[pairs[:, 0], 0] - 3.5) < 1e-9) & (p[pairs[:, 0], 1] > 4)
                      & (p[pairs[:, 1], 1] > 4))[0]     # one bond of the top row, far away
    assert len(lone) == 1
    # an obstacle row below (IDs after the soil's), each bonded to the soil atom above it;
    # two of those bonds break, and one of the obstacle particles is "removed" (ignored)
    obstacle_ids = np.arange(NX) + len(p) + 1
    support = np.column_stack([np.arange(NX) + 1, obstacle_ids])
    ignored = [obstacle_ids[6]]
    after = np.ones(len(ids), bool)
    after[cut] = after[lone] = False
    keep_support = np.ones(NX, bool)
    keep_support[[5, 6]] = False
    bonds = {0: np.vstack([ids, support]), 100: np.vstack([ids[after], support[keep_support]])}
    u, _ = make_dump(tmp_path, [p, p])
    r = Cracks(u.atoms, bonds=bonds, a=1.0, b=B_OVER_A, ignore=ignored).run().results
    assert list(r.broken_soil) == [0, int(cut.sum()) + 1]
    assert list(r.broken_support) == [0, 1]                 # the ignored one is not counted
    mids = 0.5 * (p[pairs[cut, 0]] + p[pairs[cut, 1]])
    extent = np.hypot(*(mids[:, None] - mids[None]).transpose(2, 0, 1)).max()
    assert r.n_cracks[-1] == 2
    np.testing.assert_allclose(r.final_lengths, [extent + 1.0, 1.0], rtol=1e-6)
    assert r.longest[-1] == pytest.approx(extent + 1.0, rel=1e-6)


@python_only
def test_bonds_born_near_b_are_left_out_on_request(tmp_path):
    p = lattice()
    pairs = nearest_pairs(p)
    # stretch one bond at the reference to 0.99 b: move the top row's last atom outwards
    # (its diagonal bond below grows to 0.95 b, under BORN_BELOW)
    end = NX * NY - 1
    q = p.copy()
    q[end, 0] += 0.99 * B_OVER_A - 1
    stretched = np.nonzero((pairs[:, 0] == end - 1) & (pairs[:, 1] == end))[0]
    after = np.ones(len(pairs), bool)
    after[stretched] = False
    bonds = {0: pairs + 1, 100: pairs[after] + 1}
    u, _ = make_dump(tmp_path, [q, q])
    every = Cracks(u.atoms, bonds=bonds, a=1.0, b=B_OVER_A).run().results
    formed = Cracks(u.atoms, bonds=bonds, a=1.0, b=B_OVER_A, born_below=BORN_BELOW).run().results
    assert every.longest[-1] == pytest.approx(1.0) and every.broken_soil[-1] == 1
    assert formed.born_near_b == 1 and formed.longest[-1] == 0.0
    assert formed.broken_soil[-1] == 1               # still counted as broken, not as a crack


@python_only
def test_crack_outcome_by_length():
    base = dict(H=10.0, fragments=1, final_sag=1.0, broken_bonds=3)
    assert crack_outcome({**base, "longest_crack": CRACK_MIN * 10.0}) == "cracked"
    assert crack_outcome({**base, "longest_crack": CRACK_MIN * 10.0 - 1e-9}) == "intact"
    assert crack_outcome({**base, "longest_crack": 0.0, "fragments": 3, "final_sag": 11.0}) \
        == "broke-through"
    assert crack_outcome(base) is None                         # no bonds dump, no verdict

