"""Cracks: clusters of broken soil-soil bonds, apart from peeling at the supports.

"At least one broken bond" is a statistic of the weakest bond: the deck bonds every pair
closer than ``b``, so a few bonds are born within a per cent or two of ``b`` and break under
any load. A crack is a connected set of broken soil-soil bonds: two broken bonds belong to one
crack when their midpoints, in the reference frame (the network at t = 0), lie within
``link`` of each other (the default 1.25 a joins the neighbouring bonds that a crack line cuts
in a triangular packing, a/2 to a apart, and nothing across an intact row). A crack's length
is the largest distance between two of its midpoints plus ``a``, so one broken bond is a crack
of length a. Broken soil-obstacle bonds (the layer peeling off its supports) are counted
apart and are never part of a crack. In 3D (``dimension=3``, the deck's ``-var dimension 3``)
a crack is a surface of broken bonds, linked the same way in space, periodic in x and z, and
its length is its extent: the largest distance between two of its midpoints, plus ``a``.
"""

import numpy as np

from .analysis import LayerAnalysis


def _keys(pairs, n_max):
    """Order-free int64 keys of atom-ID pairs."""
    pairs = np.sort(np.asarray(pairs, dtype=np.int64).reshape(-1, 2), axis=1)
    return pairs[:, 0] * n_max + pairs[:, 1]


def crack_lengths(midpoints, a, width, link):
    """Lengths of the cracks that the broken bonds with these midpoints form.

    Parameters
    ----------
    midpoints : numpy.ndarray
        ``(n, 2)`` reference midpoints of broken soil-soil bonds, or ``(n, 3)`` in 3D
        (:func:`crack_extents_3d`).
    a : float
        Equilibrium distance (a single broken bond is a crack of length ``a``).
    width : float or None
        Period along x (the deck's window; in 3D along x and z), None for an open box.
    link : float
        Midpoints closer than this belong to the same crack.

    Returns
    -------
    numpy.ndarray
        One length per crack, longest first.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    m = np.asarray(midpoints, dtype=float)
    if m.ndim == 2 and m.shape[1] == 3:
        return crack_extents_3d(m, a, width, link)
    m = m.reshape(-1, 2)
    if len(m) == 0:
        return np.zeros(0)
    d = m[:, None, :] - m[None, :, :]
    if width:
        d[..., 0] -= width * np.round(d[..., 0] / width)
    dist = np.hypot(d[..., 0], d[..., 1])
    i, j = np.nonzero(np.triu(dist <= link, 1))
    graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(len(m), len(m)))
    n, labels = connected_components(graph, directed=False)
    lengths = np.array([dist[np.ix_(labels == k, labels == k)].max() + a for k in range(n)])
    return np.sort(lengths)[::-1]


def _minimum_image(d, width):
    """Differences ``d`` (n, 3) wrapped into the window along x and z (in place)."""
    if width:
        d[:, [0, 2]] -= width * np.round(d[:, [0, 2]] / width)
    return d


def _extent(points):
    """The largest distance between two of ``points`` (n, 3): over the convex hull's vertices
    where there are many (a pairwise matrix of a 3D crack's thousands of midpoints would not
    fit in memory; the farthest pair is a pair of hull vertices), else over all pairs."""
    from scipy.spatial import ConvexHull, QhullError
    from scipy.spatial.distance import pdist

    if len(points) > 64:
        try:
            points = points[ConvexHull(points).vertices]
        except QhullError:   # exactly flat: never for the midpoints of a random packing
            pass
    return float(pdist(points).max()) if len(points) > 1 else 0.0


def _unwrapped(m, pairs, labels, width):
    """The midpoints ``m`` (n, 3) with each connected set unwrapped across the periodic
    window along its own links: one breadth-first tree over every set (a virtual root joined
    to each set's first member), each link's image shift (its minimum image less its plain
    difference), summed from every node up to its set's first member by pointer jumping."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order

    n = len(m)
    if not width:
        return m
    firsts = np.unique(labels, return_index=True)[1]
    i = np.r_[pairs[:, 0], np.full(len(firsts), n)]
    j = np.r_[pairs[:, 1], firsts]
    tree = coo_matrix((np.ones(len(i)), (i, j)), shape=(n + 1, n + 1))
    _, pred = breadth_first_order(tree, n, directed=False)
    pred = pred[:n]
    root = pred == n
    parent = np.where(root, np.arange(n), pred)
    step = m - m[parent]
    shift = _minimum_image(step.copy(), width) - step
    up = np.where(root, -1, pred)
    while (up >= 0).any():
        has = up >= 0
        shift[has] += shift[up[has]]
        up = np.where(has, up[np.maximum(up, 0)], -1)
    return m + shift


def crack_extents_3d(midpoints, a, width, link):
    """:func:`crack_lengths` in 3D: the cracks (midpoints within ``link``, linked through a
    KD-tree, periodic in x and z with period ``width``) and their extents plus ``a``,
    longest first. Each crack is unwrapped across the periodic window along its own links
    before its extent is measured, so a crack that crosses the window's edge is one."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    m = np.asarray(midpoints, dtype=float).reshape(-1, 3)
    if len(m) == 0:
        return np.zeros(0)
    q = m - m.min(axis=0)
    span = q.max(axis=0)
    # y is not periodic: a box far taller than the points never links across it
    box = np.array([width or 2 * span[0] + 4 * link, 2 * span[1] + 4 * link,
                    width or 2 * span[2] + 4 * link])
    if width:
        q[:, [0, 2]] = np.mod(m[:, [0, 2]], width)
    pairs = cKDTree(q, boxsize=box).query_pairs(link, output_type="ndarray").reshape(-1, 2)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(m), len(m)))
    n, labels = connected_components(graph, directed=False)
    u = _unwrapped(m, pairs, labels, width)
    order = np.argsort(labels, kind="stable")
    bounds = np.searchsorted(labels[order], np.arange(n + 1))
    lengths = np.array([_extent(u[order[bounds[k]:bounds[k + 1]]]) + a for k in range(n)])
    return np.sort(lengths)[::-1]


class Cracks(LayerAnalysis):
    """Broken bonds and cracks per frame, from the dumped bond network.

    Parameters
    ----------
    atomgroup : MDAnalysis.AtomGroup
        The soil (the frames dump holds no other particles).
    bonds : dict of int to numpy.ndarray
        Step to ``(n, 2)`` atom-ID pairs of intact bonds, every type
        (:func:`ljbreak.dumpio.read_bond_dump`); the reference frame's are the network.
    a, b : float
        Equilibrium and critical distance.
    width : float or None
        Period along x (in 3D along x and z).
    ignore : array_like of int
        Atom IDs whose bonds are not counted: the obstacle particles that the deck
        deletes at ``t_remove`` (their bonds vanish, they do not break).
    born_below : float or None
        If given, bonds whose reference length exceeds ``born_below * b`` are left out of
        the cracks (``results.born_near_b`` counts them): the network as if it had been
        formed at ``r < born_below * b``, judged on the same trajectory.
    link : float, optional
        Crack linking distance; default ``1.25 * a``.

    Attributes
    ----------
    results.broken_soil, results.broken_support : numpy.ndarray
        Broken soil-soil and soil-obstacle bonds, per frame.
    results.longest : numpy.ndarray
        The longest crack per frame (0 if none).
    results.n_cracks : numpy.ndarray
        Cracks per frame.
    results.final_lengths : numpy.ndarray
        Every crack of the last frame, longest first.
    results.born_near_b : int
        Soil-soil bonds left out by ``born_below``.
    """

    def __init__(self, atomgroup, bonds, a, b, width=None, ignore=(), born_below=None,
                 link=None, **kw):
        super().__init__(atomgroup, **kw)
        self.bonds, self.a, self.b, self.width = bonds, float(a), float(b), width
        self.ignore = np.asarray(ignore, dtype=np.int64)
        self.born_below = born_below
        self.link = 1.25 * self.a if link is None else float(link)

    def _prepare(self):
        self._load_reference()
        ids = self.ag.ids.astype(np.int64)
        ref_step = int(self.u.trajectory[self.ref_frame].data.get("step", self.ref_frame))
        pairs = np.asarray(self.bonds[ref_step], dtype=np.int64).reshape(-1, 2)
        pairs = pairs[~np.isin(pairs, self.ignore).any(axis=1)]
        self._n_max = int(max(ids.max(initial=0), pairs.max(initial=0))) + 1
        soil = np.isin(pairs, ids)
        both = soil.all(axis=1)
        self._support_keys = _keys(pairs[soil.sum(axis=1) == 1], self._n_max)
        soil_pairs = pairs[both]
        index = np.full(self._n_max, -1, dtype=np.int64)
        index[ids] = np.arange(len(ids))
        p = self.ref_positions
        pi, pj = p[index[soil_pairs[:, 0]]], p[index[soil_pairs[:, 1]]]
        d = pj - pi
        if self.dimension == 3:
            _minimum_image(d, self.width)
        elif self.width:
            d[:, 0] -= self.width * np.round(d[:, 0] / self.width)
        keep = np.ones(len(soil_pairs), bool)
        if self.born_below is not None:
            keep = np.linalg.norm(d, axis=1) <= self.born_below * self.b
        self.results.born_near_b = int((~keep).sum())
        self._soil_keys = _keys(soil_pairs, self._n_max)
        self._in_cracks = keep
        self._midpoints = pi + 0.5 * d
        self._start_times()
        n = self.n_frames
        for name in ("broken_soil", "broken_support", "n_cracks"):
            self.results[name] = np.zeros(n, dtype=int)
        self.results.longest = np.zeros(n)
        self.results.final_lengths = np.zeros(0)

    def _single_frame(self):
        self._record_time()
        step = int(self._ts.data.get("step", self._ts.frame))
        if step not in self.bonds:
            raise ValueError(f"no dumped bonds for step {step}")
        intact = _keys(self.bonds[step], self._n_max)
        broken = ~np.isin(self._soil_keys, intact)
        i = self._frame_index
        self.results.broken_soil[i] = int(broken.sum())
        self.results.broken_support[i] = int((~np.isin(self._support_keys, intact)).sum())
        lengths = crack_lengths(self._midpoints[broken & self._in_cracks], self.a, self.width,
                                self.link)
        self.results.n_cracks[i] = len(lengths)
        self.results.longest[i] = lengths[0] if len(lengths) else 0.0
        self.results.final_lengths = lengths

    def first_time(self, length):
        """Time of the first frame with a crack at least ``length`` long (None: never)."""
        hit = np.nonzero(self.results.longest >= length)[0]
        return float(self.results.time[hit[0]]) if len(hit) else None
