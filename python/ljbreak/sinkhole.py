"""The analyses of the 3D scene (``-var dimension 3``, docs/sinkhole.md): the subsidence
bowl and its crater, and the damage seen from above and in a vertical section through the
cavity's axis.

The layer lies in the x-z plane, periodic in both with period ``width`` (the deck's
window), y up; the cavity's axis is the vertical line through ``center = (x, z)``.
The bowl is Eulerian, as a surveyor sees it: the ground surface is the highest soil
particle of each square column of side ``cell``, and the settlement at radius r is the
drop of the mean surface height of the columns whose centres lie in the ring around r,
from the reference frame (the layer at rest on the whole obstacle, before the removal)
on. A column with no soil left (the hole of a layer that broke through) counts at the
height of the lowest soil particle of that frame, the debris at the bottom: the hole is
at least that deep. The rings reach to ``width / 2``, the largest circle about the axis
that no periodic image of the cavity is nearer to.

The same profile read two ways: the **bowl** is its depth (its largest settlement) and
its width at half depth (the diameter within which the settlement is at least half the
depth: the trough width of subsidence engineering); the **crater** is its diameter at a
tenth of the depth (where the surface has come back to within 10 % of its level: the
rim of a sinkhole as mapped) and the depth over that diameter (``crater_aspect``).
"""

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from .analysis import LayerAnalysis
from .errors import LJBreakInputError

#: The 3D results of a run, beside :data:`ljbreak.layout.SERIES`.
SERIES_3D = "sinkhole.npz"
#: The most soil particles the 3D snapshot keeps (a default 3D layer's half is 7e4).
SNAPSHOT_POINTS = 60000
#: The bowl's width is read at this fraction of its depth, the crater's diameter at this one.
HALF, RIM = 0.5, 0.1


def _wrap(d, width):
    """Differences wrapped into the periodic window (minimum image), any shape."""
    return d - width * np.round(d / width) if width else d


def width_at(r, s, fraction):
    """The diameter of the disc about the axis within which the settlement profile stays at
    or above ``fraction`` of its largest value.

    From the deepest ring outward, the first ring below ``fraction * max(s)``; the radius
    is interpolated linearly between it and the ring before.

    Parameters
    ----------
    r, s : numpy.ndarray
        Ring radii (increasing) and the settlement at each (NaN: no column in that ring).
    fraction : float

    Returns
    -------
    float
        The diameter; NaN when nothing settled (largest settlement <= 0); ``2 r[-1]`` when
        the profile never falls that far inside the window (a lower bound).
    """
    ok = np.isfinite(s)
    r, s = np.asarray(r)[ok], np.asarray(s)[ok]
    if not len(s) or s.max() <= 0:
        return float("nan")
    level = fraction * s.max()
    k0 = int(np.argmax(s))
    below = np.nonzero(s[k0:] < level)[0]
    if not len(below):
        return float(2 * r[-1])
    k = k0 + int(below[0])
    r_cross = r[k - 1] + (s[k - 1] - level) / (s[k - 1] - s[k]) * (r[k] - r[k - 1])
    return float(2 * r_cross)


class SubsidenceBowl(LayerAnalysis):
    """The surface settlement against the distance from the cavity's axis, per frame.

    Parameters
    ----------
    atomgroup : MDAnalysis.AtomGroup
        The soil.
    center : (float, float)
        The axis, ``(x, z)``.
    width : float
        The period of the window along x and z.
    cell : float
        Side of the surface columns (default 2: a few particles each).
    dr : float
        Width of the rings (default ``cell``).
    ref_frame, ref_time
        Reference frame (the last one at or before ``ref_time``: pass ``t_remove``).

    Attributes
    ----------
    results.r : numpy.ndarray
        Ring radii.
    results.settlement : numpy.ndarray
        ``(n_frames, n_rings)`` settlement (positive down; NaN in a ring without columns).
    results.depth, results.bowl_width, results.crater_diameter : numpy.ndarray
        Per frame: the largest settlement, the width at half depth and the diameter at a
        tenth of it (:func:`width_at`).
    """

    def __init__(self, atomgroup, center, width, cell=2.0, dr=None, ref_frame=0, ref_time=None,
                 **kw):
        super().__init__(atomgroup, ref_frame, ref_time, dimension=3, **kw)
        self.center, self.width = (float(center[0]), float(center[1])), float(width)
        self.cell = float(cell)
        self.dr = self.cell if dr is None else float(dr)

    def _prepare(self):
        self._load_reference()
        n = max(int(self.width // self.cell), 1)
        self._n = n
        side = self.width / n
        mid = (np.arange(n) + 0.5) * side
        cx, cz = np.meshgrid(mid, mid, indexing="ij")
        rc = np.hypot(_wrap(cx - self.center[0], self.width),
                      _wrap(cz - self.center[1], self.width)).ravel()
        rings = max(int((0.5 * self.width + 1e-9) // self.dr), 1)
        self.results.r = (np.arange(rings) + 0.5) * self.dr
        # a column whose centre lies at or past the last ring's outer edge is left out
        self._ring = (rc // self.dr).astype(int)
        self._ring[self._ring >= rings] = -1
        self._ref_height = self._ring_heights(self.ref_positions)
        self._start_times()
        self.results.settlement = np.zeros((self.n_frames, len(self.results.r)))
        for name in ("depth", "bowl_width", "crater_diameter"):
            self.results[name] = np.zeros(self.n_frames)

    def _ring_heights(self, p):
        """The mean surface height of each ring's columns for positions ``p`` (n, 3)."""
        n = self._n
        side = self.width / n
        ix = np.clip((np.mod(p[:, 0], self.width) // side).astype(int), 0, n - 1)
        iz = np.clip((np.mod(p[:, 2], self.width) // side).astype(int), 0, n - 1)
        top = np.full(n * n, -np.inf)
        np.maximum.at(top, ix * n + iz, p[:, 1])
        top[~np.isfinite(top)] = p[:, 1].min()
        rings = len(self.results.r)
        inside = self._ring >= 0
        total = np.bincount(self._ring[inside], top[inside], minlength=rings)
        count = np.bincount(self._ring[inside], minlength=rings)
        with np.errstate(invalid="ignore", divide="ignore"):
            return total / count

    def _single_frame(self):
        self._record_time()
        i = self._frame_index
        s = self._ref_height - self._ring_heights(self.ag.positions.astype(float))
        self.results.settlement[i] = s
        r = self.results.r
        self.results.depth[i] = np.nanmax(s) if np.isfinite(s).any() else np.nan
        self.results.bowl_width[i] = width_at(r, s, HALF)
        self.results.crater_diameter[i] = width_at(r, s, RIM)


def damage_views(ref, damage, center, width, cell=1.0, section=1.0, bins_y=8):
    """The mean damage seen from above and in the vertical section through the axis.

    Parameters
    ----------
    ref : numpy.ndarray
        ``(n, 3)`` reference positions (the layer before the removal): each particle's
        damage is drawn where it was.
    damage : numpy.ndarray
        ``(n,)`` damage (broken over initial bonds) of the frame to show.
    center : (float, float)
        The axis, ``(x, z)``.
    width : float
        The window.
    cell : float
        Side of the map's cells.
    section : float
        Half-thickness of the section's slab ``|z - z_axis| <= section``.
    bins_y : int
        Cells across the layer's thickness in the section.

    Returns
    -------
    dict
        ``plan`` ``(nz, nx)`` mean damage of each column, ``plan_edges`` (x and z);
        ``section`` ``(ny, nx)`` over x and y, ``section_yedges``; NaN in empty cells.
    """
    ref, damage = np.asarray(ref, float), np.asarray(damage, float)
    n = max(int(width // cell), 1)
    edges = np.linspace(0.0, width, n + 1)

    def mean_grid(u, v, uedges, vedges, keep):
        total, _, _ = np.histogram2d(v[keep], u[keep], [vedges, uedges], weights=damage[keep])
        count, _, _ = np.histogram2d(v[keep], u[keep], [vedges, uedges])
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, total / count, np.nan)

    x, y, z = np.mod(ref[:, 0], width), ref[:, 1], np.mod(ref[:, 2], width)
    everything = np.ones(len(ref), bool)
    slab = np.abs(_wrap(ref[:, 2] - center[1], width)) <= section
    yedges = np.linspace(y.min(), y.max() + 1e-9, bins_y + 1)
    return {"plan": mean_grid(x, z, edges, edges, everything), "plan_edges": edges,
            "section": mean_grid(x, y, edges, yedges, slab), "section_yedges": yedges}


@dataclass
class SinkholeResults:
    """The 3D results of one run (``sinkhole.npz``), which the figures draw.

    Attributes
    ----------
    time, r, settlement, depth, bowl_width, crater_diameter : numpy.ndarray
        :class:`SubsidenceBowl`'s results.
    plan, plan_edges, section, section_yedges : numpy.ndarray
        :func:`damage_views` at the last frame.
    snapshot : numpy.ndarray
        ``(n, 4)`` x, y, z and damage of the soil at the last frame, the half behind the
        cavity's axis (z at most its z), evenly thinned to at most :data:`SNAPSHOT_POINTS`
        (float32): what the 3D snapshot figure draws.
    center : numpy.ndarray
        The axis, ``(x, z)``.
    width, t_remove : float
    """

    time: np.ndarray
    r: np.ndarray
    settlement: np.ndarray
    depth: np.ndarray
    bowl_width: np.ndarray
    crater_diameter: np.ndarray
    plan: np.ndarray
    plan_edges: np.ndarray
    section: np.ndarray
    section_yedges: np.ndarray
    snapshot: np.ndarray
    center: np.ndarray
    width: float
    t_remove: float

    def save(self, path):
        """Write ``path`` (``.npz``, compressed)."""
        np.savez_compressed(path, **{f.name: getattr(self, f.name) for f in fields(self)})

    @classmethod
    def load(cls, path):
        """Read ``path``.

        Raises
        ------
        LJBreakInputError
            Missing, damaged or of another version (run ``ljbreak analyse`` again).
        """
        try:
            with np.load(Path(path)) as data:
                values = {f.name: data[f.name] for f in fields(cls)}
        except (OSError, KeyError, ValueError) as err:
            raise LJBreakInputError(f"{path}: missing, damaged or of another version ({err}); "
                                    f"run 'ljbreak analyse' on its run folder again") from None
        values["width"], values["t_remove"] = float(values["width"]), float(values["t_remove"])
        return cls(**values)


def analyse_3d(soil, p, columns):
    """The 3D numbers of the summary and :class:`SinkholeResults` for a run's soil.

    Parameters
    ----------
    soil : MDAnalysis.AtomGroup
        The soil of the run's frames.
    p : ljbreak.runparams.RunParams
    columns : dict
        The dump's columns by meaning (``damage``).

    Returns
    -------
    (dict, SinkholeResults)
        ``bowl_depth``, ``bowl_width``, ``crater_diameter``, ``crater_aspect`` at the last
        frame (NaN where nothing settled), and the series.
    """
    center = (p.xmid, p.xmid)
    bowl = SubsidenceBowl(soil, center=center, width=p.box_width, cell=2 * p.a,
                          ref_time=p.t_remove).run()
    r = bowl.results
    soil.universe.trajectory[r.ref_frame]
    ref = soil.positions.astype(float)
    soil.universe.trajectory[-1]
    damage = np.asarray(soil.universe.trajectory.ts.data[columns["damage"]])[soil.indices]
    views = damage_views(ref, damage, center, p.box_width, cell=p.a, section=p.a)
    last = soil.positions.astype(float)
    behind = np.nonzero(last[:, 2] <= center[1])[0]
    behind = behind[::max(1, -(-len(behind) // SNAPSHOT_POINTS))]
    snapshot = np.column_stack([last[behind], damage[behind]]).astype(np.float32)
    depth, diameter = float(r.depth[-1]), float(r.crater_diameter[-1])
    numbers = {"dimension": 3, "bowl_depth": depth, "bowl_width": float(r.bowl_width[-1]),
               "crater_diameter": diameter,
               "crater_aspect": depth / diameter if diameter > 0 else float("nan")}
    results = SinkholeResults(time=r.time, r=r.r, settlement=r.settlement, depth=r.depth,
                              bowl_width=r.bowl_width, crater_diameter=r.crater_diameter,
                              snapshot=snapshot, center=np.array(center), width=p.box_width,
                              t_remove=p.t_remove, **views)
    return numbers, results
