"""Analyses of soil-layer trajectories as MDAnalysis ``AnalysisBase`` classes.

Every class takes an ``AtomGroup`` (the layer: leave out fixed obstacle
particles), runs over frames with ``.run()`` and leaves its numbers in
``self.results``. Coordinates are the deck's (see :mod:`ljbreak.dumpio`),
in the paper's dimensionless units; ``y`` points up, so a positive sag is a
downward deflection. Extra per-atom dump columns are named by the caller
(``columns``: meaning to ``ts.data`` key, as :func:`ljbreak.dumpio.open_dump`
returns it), never looked up on the universe.

The bond network is not in the dumps (``compute lj/break/atom`` gives
per-atom counts, not partners). Where an analysis needs bonds it rebuilds
them from geometry, with the plugin's own rule (:class:`ReferenceNetwork`):
the bonds are the pairs closer than ``b`` in a reference frame taken when
the network exists (the first frame of stage 2), and a bond breaks for good
in the first analysed frame in which its length exceeds ``b``. That is
exact except for a bond that stretches past ``b`` and comes back between two
dump frames (it is missed, so breaks are a lower bound and fragments an
upper bound on connectivity); dumping more often shrinks that gap. The
alternative, "pairs within ``b`` now", is offered too
(``Fragments(method="distance")``) but joins pieces that merely touch:
broken pairs rest at ``r ~ a < b`` under contact repulsion, so debris lying
on the layer would count as one fragment with it.
"""

import numpy as np
from MDAnalysis.analysis.base import AnalysisBase
from MDAnalysis.lib.distances import calc_bonds, self_capped_distance

from .potential import critical_distance  # noqa: F401  (part of this API)


def _xy(ag):
    return ag.positions[:, :2].astype(float)


def _xyz(p, dtype=np.float32):
    """2D points as the (n, 3) arrays that MDAnalysis's distance functions need."""
    p = np.asarray(p, dtype=dtype)
    if p.ndim == 2 and p.shape[1] == 2:
        p = np.hstack([p, np.zeros((len(p), 1), dtype=dtype)])
    return np.ascontiguousarray(p)


def _resolve_ref(universe, ref_frame, ref_time):
    """Frame index of the reference: ``ref_frame``, or the last frame at or before ``ref_time``."""
    if ref_time is None:
        return int(ref_frame) % universe.trajectory.n_frames
    times = np.array([ts.time for ts in universe.trajectory])
    before = np.nonzero(np.asarray(times) <= ref_time + 1e-9)[0]
    return int(before[-1]) if len(before) else 0


class ReferenceNetwork:
    """Bonds rebuilt from a reference frame, broken irreversibly past ``cutoff``.

    Parameters
    ----------
    positions : numpy.ndarray
        ``(n, 2 or 3)`` reference positions.
    cutoff : float
        Critical distance ``b``.
    box : array_like, optional
        MDAnalysis box for periodic distances; None for an open box.
    """

    def __init__(self, positions, cutoff, box=None):
        if cutoff is None:
            raise ValueError("the bond network needs cutoff= (the run's critical distance b, "
                             "ljbreak.runparams.RunParams.b)")
        self.cutoff = float(cutoff)
        self.box = box
        pairs, _ = self_capped_distance(_xyz(positions),
                                        max_cutoff=self.cutoff, box=box)
        self.pairs = np.asarray(pairs, dtype=np.intp).reshape(-1, 2)
        self.n_atoms = len(positions)
        self.intact = np.ones(len(self.pairs), dtype=bool)
        self.per_atom = np.bincount(self.pairs.ravel(), minlength=self.n_atoms)

    def lengths(self, positions):
        """Current lengths of all reference pairs."""
        p = _xyz(positions, np.float64)
        if len(self.pairs) == 0:
            return np.zeros(0)
        return calc_bonds(p[self.pairs[:, 0]], p[self.pairs[:, 1]], box=self.box)

    def update(self, positions):
        """Break every intact bond longer than ``cutoff``; return the lengths."""
        r = self.lengths(positions)
        self.intact &= r <= self.cutoff
        return r

    def broken_per_atom(self):
        """Broken reference bonds of each atom."""
        gone = self.pairs[~self.intact]
        return np.bincount(gone.ravel(), minlength=self.n_atoms)

    def damage(self):
        """Per-atom damage: broken / initial bonds (0 for an atom that never had one)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            d = self.broken_per_atom() / self.per_atom
        return np.where(self.per_atom > 0, d, 0.0)


class LayerAnalysis(AnalysisBase):
    """The base of the layer's analyses (here and :class:`ljbreak.cracks.Cracks`): the atom
    group, the reference frame and its positions.

    A subclass calls ``_load_reference`` (``ref_positions``, ``ref_frame``) and
    ``_start_times`` in its ``_prepare``, ``_record_time`` first in its ``_single_frame``,
    and reads a per-atom dump column with ``_column(meaning)``.

    Parameters
    ----------
    atomgroup : MDAnalysis.AtomGroup
        The layer.
    ref_frame, ref_time : int, float, optional
        Reference frame, or the last frame at or before ``ref_time``.
    columns : dict, optional
        Meaning (``"damage"``, ``"intact"``, ``"broken"``) to the ``ts.data`` key of that
        per-atom column, for the analyses that can use it.
    verbose : bool
    dimension : int
        2: ``ref_positions`` are (x, y); 3: (x, y, z), for the analyses that read the
        third axis (:class:`MidspanSag` with ``z_mid``, :class:`ljbreak.cracks.Cracks`,
        :mod:`ljbreak.sinkhole`).
    """

    def __init__(self, atomgroup, ref_frame=0, ref_time=None, columns=None, verbose=False,
                 dimension=2):
        super().__init__(atomgroup.universe.trajectory, verbose=verbose)
        self.dimension = int(dimension)
        self.ag = atomgroup
        self.u = atomgroup.universe
        self._ref_frame_arg, self._ref_time = ref_frame, ref_time
        self.columns = dict(columns or {})

    def _column(self, meaning):
        """This frame's values of the column with ``meaning``, for the group's atoms."""
        return np.asarray(self._ts.data[self.columns[meaning]])[self.ag.indices]

    def _load_reference(self):
        self.ref_frame = _resolve_ref(self.u, self._ref_frame_arg, self._ref_time)
        ts = self.u.trajectory[self.ref_frame]
        self.ref_positions = _xy(self.ag) if self.dimension == 2 else self.ag.positions.astype(float)
        self.ref_time_value = ts.time
        self.results.ref_frame = self.ref_frame
        self.results.ref_time = self.ref_time_value

    def _start_times(self):
        self.results.time = np.zeros(self.n_frames)
        self.results.step = np.zeros(self.n_frames, dtype=np.int64)

    def _record_time(self):
        self.results.time[self._frame_index] = self._ts.time
        self.results.step[self._frame_index] = self._ts.data.get("step", self._ts.frame)


class MidspanSag(LayerAnalysis):
    """Sag of the layer's midspan: the mean downward displacement of the
    particles that were within ``width / 2`` of ``x_mid`` in the reference frame.

    Following the same particles (not a fixed window) keeps the value smooth
    when particles flow sideways.

    Parameters
    ----------
    atomgroup : MDAnalysis.AtomGroup
        The layer.
    x_mid : float, optional
        Midspan abscissa (default: middle of the layer in the reference frame).
    width : float, optional
        Width of the midspan strip (default: 5 % of the layer width, at least 1).
    z_mid : float, optional
        3D (``dimension=3``): the particles within ``width / 2`` of the vertical axis at
        ``(x_mid, z_mid)`` instead of a strip (the deck's sag over the disc's axis).
    ref_frame, ref_time : int, float, optional
        Reference frame, or the last frame at or before ``ref_time``
        (e.g. ``t_remove``, when the gap opens).

    Attributes
    ----------
    results.time, results.step : numpy.ndarray
    results.sag : numpy.ndarray
        Sag (reference mean y minus current mean y) per frame.
    results.peak_sag, results.final_sag : float
    results.indices : numpy.ndarray
        Indices (in ``atomgroup``) of the midspan particles.
    """

    def __init__(self, atomgroup, x_mid=None, width=None, ref_frame=0, ref_time=None, z_mid=None,
                 **kw):
        super().__init__(atomgroup, ref_frame, ref_time, **kw)
        self.x_mid, self.width, self.z_mid = x_mid, width, z_mid

    def _prepare(self):
        self._load_reference()
        x = self.ref_positions[:, 0]
        x_mid = 0.5 * (x.min() + x.max()) if self.x_mid is None else self.x_mid
        width = max(0.05 * (x.max() - x.min()), 1.0) if self.width is None else self.width
        off = np.abs(x - x_mid)
        if self.z_mid is not None:
            off = np.hypot(off, self.ref_positions[:, 2] - self.z_mid)
        idx = np.nonzero(off <= 0.5 * width)[0]
        if len(idx) == 0:
            idx = np.array([np.argmin(off)])
        self.results.indices = idx
        self.results.x_mid, self.results.width = x_mid, width
        self._y0 = self.ref_positions[idx, 1].mean()
        self._start_times()
        self.results.sag = np.zeros(self.n_frames)

    def _single_frame(self):
        self._record_time()
        y = self.ag.positions[self.results.indices, 1].astype(float)
        self.results.sag[self._frame_index] = self._y0 - y.mean()

    def _conclude(self):
        s = self.results.sag
        self.results.peak_sag = float(s.max()) if len(s) else np.nan
        self.results.final_sag = float(s[-1]) if len(s) else np.nan


class LayerProfile(LayerAnalysis):
    """Profile of the deformed layer along x.

    The reference layer is cut into ``n_bins`` vertical strips. Per frame and
    strip it gives the top and bottom surfaces and the mean height of the
    particles *now* in that x-range (Eulerian), and the mean vertical
    displacement of the particles that *were* in it in the reference frame
    (Lagrangian deflection: the curve that a beam's deflection is compared to).

    Parameters
    ----------
    atomgroup : MDAnalysis.AtomGroup
    n_bins : int
    ref_frame, ref_time
        Reference frame.

    Attributes
    ----------
    results.x : numpy.ndarray
        Strip centres, ``(n_bins,)``.
    results.top, results.bottom, results.mean : numpy.ndarray
        ``(n_frames, n_bins)`` heights (NaN in empty strips).
    results.deflection : numpy.ndarray
        ``(n_frames, n_bins)`` mean ``y - y_ref`` of each strip's own particles.
    """

    def __init__(self, atomgroup, n_bins=40, ref_frame=0, ref_time=None, **kw):
        super().__init__(atomgroup, ref_frame, ref_time, **kw)
        self.n_bins = int(n_bins)

    def _prepare(self):
        self._load_reference()
        x = self.ref_positions[:, 0]
        self.edges = np.linspace(x.min(), x.max() + 1e-9, self.n_bins + 1)
        self.results.x = 0.5 * (self.edges[1:] + self.edges[:-1])
        self._ref_bin = np.clip(np.digitize(x, self.edges) - 1, 0, self.n_bins - 1)
        self._ref_count = np.bincount(self._ref_bin, minlength=self.n_bins)
        self._start_times()
        for k in ("top", "bottom", "mean", "deflection"):
            self.results[k] = np.full((self.n_frames, self.n_bins), np.nan)

    def _single_frame(self):
        self._record_time()
        i = self._frame_index
        p = _xy(self.ag)
        b = np.digitize(p[:, 0], self.edges) - 1
        inside = (b >= 0) & (b < self.n_bins)
        b, y = b[inside], p[inside, 1]
        count = np.bincount(b, minlength=self.n_bins)
        top = np.full(self.n_bins, -np.inf)
        bottom = np.full(self.n_bins, np.inf)
        np.maximum.at(top, b, y)
        np.minimum.at(bottom, b, y)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.bincount(b, weights=y, minlength=self.n_bins) / count
            dy = np.bincount(self._ref_bin, weights=p[:, 1] - self.ref_positions[:, 1],
                             minlength=self.n_bins) / self._ref_count
        empty = count == 0
        top[empty] = bottom[empty] = np.nan
        self.results.top[i], self.results.bottom[i] = top, bottom
        self.results.mean[i], self.results.deflection[i] = mean, dy


class DamageMap(LayerAnalysis):
    """Per-atom damage per frame, and damage binned on a grid over the reference layer.

    ``method="columns"`` takes the damage column of ``compute lj/break/atom``;
    ``method="geometry"`` computes broken/initial bonds with
    :class:`ReferenceNetwork` (so a rigid motion gives exactly zero).
    ``"auto"``: the column if the dump has it.

    Parameters
    ----------
    atomgroup : MDAnalysis.AtomGroup
    cutoff : float
        ``b``, for the geometry method.
    method : {"auto", "columns", "geometry"}
    grid : tuple of int
        ``(nx, ny)`` cells of the map over the reference layer's bounding box.
    ref_frame, ref_time, box
        Reference frame; periodic box for the geometry method.
    columns : dict, optional
        The ``damage`` column key, for the columns method.

    Attributes
    ----------
    results.time : numpy.ndarray
    results.damage : numpy.ndarray
        ``(n_frames, n_atoms)`` per-atom damage in ``[0, 1]``.
    results.mean : numpy.ndarray
        Mean damage per frame.
    results.grid : numpy.ndarray
        ``(n_frames, ny, nx)`` mean damage of the particles whose reference
        position lies in each cell (NaN in empty cells).
    results.xedges, results.yedges : numpy.ndarray
    results.method : str
    """

    def __init__(self, atomgroup, cutoff=None, method="auto", grid=(40, 8),
                 ref_frame=0, ref_time=None, box=None, **kw):
        super().__init__(atomgroup, ref_frame, ref_time, **kw)
        self.cutoff, self.method, self.grid_shape, self.box = cutoff, method, grid, box

    def _prepare(self):
        method = self.method
        if method == "auto":
            method = "columns" if "damage" in self.columns else "geometry"
        if method == "columns" and "damage" not in self.columns:
            raise ValueError("method='columns' needs the damage column (columns={'damage': ...})")
        self.results.method = method
        self._load_reference()
        if method == "geometry":
            self.net = ReferenceNetwork(self.ref_positions, self.cutoff, self.box)
        nx, ny = self.grid_shape
        p = self.ref_positions
        self.results.xedges = np.linspace(p[:, 0].min(), p[:, 0].max() + 1e-9, nx + 1)
        self.results.yedges = np.linspace(p[:, 1].min(), p[:, 1].max() + 1e-9, ny + 1)
        ix = np.clip(np.digitize(p[:, 0], self.results.xedges) - 1, 0, nx - 1)
        iy = np.clip(np.digitize(p[:, 1], self.results.yedges) - 1, 0, ny - 1)
        self._cell = iy * nx + ix
        self._cell_count = np.bincount(self._cell, minlength=nx * ny)
        self._start_times()
        self.results.damage = np.zeros((self.n_frames, self.ag.n_atoms))
        self.results.mean = np.zeros(self.n_frames)
        self.results.grid = np.zeros((self.n_frames, ny, nx))

    def _single_frame(self):
        self._record_time()
        i = self._frame_index
        if self.results.method == "columns":
            d = self._column("damage")
        else:
            self.net.update(_xy(self.ag))
            d = self.net.damage()
        self.results.damage[i] = d
        self.results.mean[i] = d.mean() if len(d) else 0.0
        nx, ny = self.grid_shape
        with np.errstate(invalid="ignore", divide="ignore"):
            cells = np.bincount(self._cell, weights=d, minlength=nx * ny) / self._cell_count
        self.results.grid[i] = cells.reshape(ny, nx)


class Fragments(LayerAnalysis):
    """Cracks and fragments: connected clusters of particles.

    ``method="bonds"`` (default) joins particles through the intact bonds of a
    :class:`ReferenceNetwork`; where the dump has the per-atom intact count,
    particles with none are cut loose too (the plugin says so exactly).
    ``method="distance"`` joins particles closer than ``cutoff`` in the
    current frame (see the module notes for why this merges touching pieces).
    ``method="dumped"`` takes the intact bonds of each frame from ``bonds``
    (e.g. :func:`ljbreak.dumpio.read_bond_dump`): exact, and the default of
    the soil-layer post-processing, whose deck dumps them.

    Parameters
    ----------
    atomgroup : MDAnalysis.AtomGroup
    cutoff : float
        ``b``.
    method : {"bonds", "distance", "dumped"}
    bonds : dict of int to numpy.ndarray, optional
        For ``"dumped"``: step to ``(n, 2)`` atom-ID pairs of intact bonds;
        pairs with an atom outside the group are ignored.
    min_size : int
        Clusters smaller than this are counted apart as debris
        (``results.n_debris``), not as fragments.
    ref_frame, ref_time, box
        Reference frame and periodic box.

    Attributes
    ----------
    results.time : numpy.ndarray
    results.n_fragments : numpy.ndarray
        Clusters of at least ``min_size`` particles, per frame.
    results.n_clusters : numpy.ndarray
        All clusters, single particles included.
    results.n_debris : numpy.ndarray
        Particles in clusters smaller than ``min_size``.
    results.largest : numpy.ndarray
        Size of the largest cluster.
    results.labels : numpy.ndarray
        ``(n_frames, n_atoms)`` cluster label of each particle, numbered by
        decreasing size (0 = largest).
    """

    def __init__(self, atomgroup, cutoff=None, method="bonds", min_size=3,
                 ref_frame=0, ref_time=None, box=None, bonds=None, **kw):
        super().__init__(atomgroup, ref_frame, ref_time, **kw)
        if method not in ("bonds", "distance", "dumped"):
            raise ValueError(f"method must be 'bonds', 'distance' or 'dumped', not {method!r}")
        if method == "dumped" and bonds is None:
            raise ValueError("method='dumped' needs bonds= (step to intact atom-ID pairs)")
        if method == "distance" and cutoff is None:
            raise ValueError("method='distance' needs cutoff= (the run's critical distance b)")
        self.cutoff, self.method, self.min_size, self.box = cutoff, method, int(min_size), box
        self.bonds = bonds

    def _prepare(self):
        self._load_reference()
        if self.method == "bonds":
            self.net = ReferenceNetwork(self.ref_positions, self.cutoff, self.box)
        if self.method == "dumped":
            ids = self.ag.ids
            self._id_order = np.argsort(ids)
            self._ids_sorted = ids[self._id_order]
        self._start_times()
        n = self.n_frames
        self.results.n_fragments = np.zeros(n, dtype=int)
        self.results.n_clusters = np.zeros(n, dtype=int)
        self.results.n_debris = np.zeros(n, dtype=int)
        self.results.largest = np.zeros(n, dtype=int)
        self.results.labels = np.zeros((n, self.ag.n_atoms), dtype=int)

    def _single_frame(self):
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        self._record_time()
        i = self._frame_index
        p = _xy(self.ag)
        n = len(p)
        if self.method == "bonds":
            self.net.update(p)
            edges = self.net.pairs[self.net.intact]
            if "intact" in self.columns:
                alone = self._column("intact") == 0
                edges = edges[~(alone[edges[:, 0]] | alone[edges[:, 1]])]
        elif self.method == "dumped":
            step = int(self._ts.data.get("step", self._ts.frame))
            if step not in self.bonds:
                raise ValueError(f"no dumped bonds for step {step}")
            edges = self._id_pairs_to_indices(np.asarray(self.bonds[step]).reshape(-1, 2))
        else:
            edges, _ = self_capped_distance(_xyz(p), max_cutoff=self.cutoff,
                                            box=self.box)
            edges = np.asarray(edges, dtype=np.intp).reshape(-1, 2)
        graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
        n_comp, labels = connected_components(graph, directed=False)
        sizes = np.bincount(labels, minlength=n_comp)
        # Renumber by decreasing size so label 0 is the main body in every frame.
        order = np.argsort(-sizes, kind="stable")
        rank = np.empty_like(order)
        rank[order] = np.arange(n_comp)
        self.results.labels[i] = rank[labels]
        big = sizes >= self.min_size
        self.results.n_clusters[i] = n_comp
        self.results.n_fragments[i] = int(big.sum())
        self.results.n_debris[i] = int(sizes[~big].sum())
        self.results.largest[i] = int(sizes.max()) if n else 0

    def _id_pairs_to_indices(self, pairs):
        """Atom-ID pairs to index pairs in the group, dropping pairs that leave it."""
        pos = np.searchsorted(self._ids_sorted, pairs)
        pos = np.clip(pos, 0, len(self._ids_sorted) - 1)
        ok = np.all(self._ids_sorted[pos] == pairs, axis=1)
        return self._id_order[pos[ok]]


class Snapshots(LayerAnalysis):
    """The layer of every frame, for pictures: positions, damage and displacement.

    Parameters
    ----------
    atomgroup : MDAnalysis.AtomGroup
    width : float, optional
        Box width of a box periodic in x: displacements are unwrapped across it.
    ref_frame, ref_time
        Reference of the displacement.
    columns : dict, optional
        The ``damage`` column key (else the damage is not recorded).

    Attributes
    ----------
    results.time : numpy.ndarray
    results.x, results.y, results.displacement : numpy.ndarray
        ``(n_frames, n_atoms)`` float32: positions and ``|r - r_ref|``.
    results.damage : numpy.ndarray or None
        ``(n_frames, n_atoms)`` float32, from the damage column.
    """

    def __init__(self, atomgroup, width=None, ref_frame=0, ref_time=None, **kw):
        super().__init__(atomgroup, ref_frame, ref_time, **kw)
        self.width = width

    def _prepare(self):
        self._load_reference()
        self._start_times()
        shape = (self.n_frames, self.ag.n_atoms)
        for k in ("x", "y", "displacement"):
            self.results[k] = np.zeros(shape, dtype=np.float32)
        self.results.damage = np.zeros(shape, dtype=np.float32) if "damage" in self.columns else None

    def _single_frame(self):
        self._record_time()
        i = self._frame_index
        p = _xy(self.ag)
        d = p - self.ref_positions
        if self.width:
            d[:, 0] -= self.width * np.round(d[:, 0] / self.width)
        self.results.x[i], self.results.y[i] = p[:, 0], p[:, 1]
        self.results.displacement[i] = np.hypot(d[:, 0], d[:, 1])
        if self.results.damage is not None:
            self.results.damage[i] = self._column("damage")
