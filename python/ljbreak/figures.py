"""Figures of soil-layer runs: snapshot panels, curves, damage maps, movies.

All figures use matplotlib's Agg backend (no display), are PNG files, draw
particles as discs of diameter ``a`` in data coordinates with equal aspect,
and label their axes in the paper's dimensionless units (LJ units: lengths
of the bond length scale, time dimensionless, t = 0 at the start of stage 2).

The snapshots follow the paper's Figs. 2 and 3: the layer at several times,
one row per time, coloured by damage (``compute lj/break/atom``) or by
displacement since t = 0; the remaining obstacle is drawn in grey. Every
figure draws a run's analysis results (:class:`ljbreak.series.RunResults`,
its ``series.npz``), never its dumps.
"""

import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402

from . import layout, plan  # noqa: E402
from .fileio import read_json  # noqa: E402
from .series import RunResults  # noqa: E402
from .sinkhole import SERIES_3D, SinkholeResults  # noqa: E402

X_LABEL = "x (length, LJ units)"
Y_LABEL = "y (length, LJ units)"
T_LABEL = "t (dimensionless time)"
DPI = 110


class Run:
    """A finished run for the figures: its analysis results and its label.

    Parameters
    ----------
    run_dir : str or os.PathLike
        A run folder with ``series.npz`` and ``params.json``.

    Attributes
    ----------
    results : ljbreak.series.RunResults
    label : str
    """

    def __init__(self, run_dir):
        self.run_dir = Path(run_dir)
        self.results = RunResults.load(self.run_dir / layout.SERIES)
        # what the sweep wrote of the run (plan.Run's label: its name, else its variables,
        # else its folder name, the run's id)
        params = read_json(self.run_dir / layout.PARAMS)
        self.label = plan.Run(params.get("vars", {}), params.get("name", ""), self.run_dir.name).label


def _run(run):
    """``run`` itself if it is a :class:`Run`, else the run of that folder."""
    return run if isinstance(run, Run) else Run(run)


def default_times(results, n=4):
    """``n`` snapshot times: just before the removal, then evenly to the end."""
    times = results.frame_time
    before = times[times <= results.t_remove + 1e-9]
    t0 = before[-1] if len(before) else times[0]
    return [t0, *np.linspace(t0, times[-1], n)[1:]]


def _discs(ax, x, y, d, values, cmap, vmin, vmax):
    coll = EllipseCollection(np.full(len(x), d), np.full(len(x), d), np.zeros(len(x)), units="xy",
                             offsets=np.column_stack([x, y]), offset_transform=ax.transData,
                             cmap=cmap, linewidths=0)
    if values is None:
        coll.set_facecolor("0.6")
    else:
        coll.set_array(np.asarray(values))
        coll.set_clim(vmin, vmax)
    ax.add_collection(coll)
    return coll


def _panel(ax, res, k, color, ylim, vmax):
    soil, obstacle = res.snapshot(k)
    _discs(ax, obstacle["x"], obstacle["y"], res.a, None, None, 0, 1)
    if color == "damage":
        values, cmap, vmax = soil["damage"], "inferno_r", 1.0
    else:
        values, cmap = soil["displacement"], "viridis"
    coll = _discs(ax, soil["x"], soil["y"], res.a, values, cmap, 0.0, vmax)
    ax.set_xlim(0, res.width)
    ax.set_ylim(*ylim)
    ax.set_aspect("equal")
    ax.set_title(f"t = {res.frame_time[k]:.1f}", fontsize=9, loc="left")
    return coll


def _ylim(res, ks):
    lo, hi = np.inf, -np.inf
    for k in ks:
        for part in res.snapshot(k):
            if len(part["y"]):
                lo, hi = min(lo, part["y"].min()), max(hi, part["y"].max())
    return lo - res.a, hi + res.a


def _vmax_displacement(res, ks):
    return max(float(res.soil_displacement[k].max()) for k in ks) or 1.0


def snapshot_panels(run_dir, path, times=None, color="damage"):
    """The layer at several times, one panel per time (the paper's Figs. 2-3).

    Parameters
    ----------
    run_dir : str or os.PathLike or Run
        A run folder, or its results already loaded.
    path : str or os.PathLike
        PNG to write.
    times : sequence of float, optional
        Default :func:`default_times`.
    color : {"damage", "displacement"}

    Returns
    -------
    pathlib.Path
    """
    run = _run(run_dir)
    res = run.results
    times = default_times(res) if times is None else times
    ks = res.nearest_frames(times)
    ylim = _ylim(res, ks)
    vmax = _vmax_displacement(res, ks) if color == "displacement" else 1.0
    aspect = (ylim[1] - ylim[0]) / res.width
    fig, axes = plt.subplots(len(ks), 1, figsize=(8, 0.7 + len(ks) * (6.3 * aspect + 0.5)),
                             squeeze=False, sharex=True, layout="constrained")
    for ax, k in zip(axes[:, 0], ks):
        coll = _panel(ax, res, k, color, ylim, vmax)
        ax.set_ylabel(Y_LABEL, fontsize=8)
    axes[-1, 0].set_xlabel(X_LABEL)
    fig.suptitle(f"{run.label}: coloured by {color}", fontsize=10)
    fig.colorbar(coll, ax=axes[:, 0].tolist(), shrink=0.9, aspect=30,
                 label="damage (broken / initial bonds)" if color == "damage"
                 else "displacement since t = 0 (length)")
    return _save(fig, path)


def sweep_panels(run_dirs, path, times=None, color="damage"):
    """Side-by-side snapshots across a sweep: one row per run, one column per time.

    Parameters
    ----------
    run_dirs : sequence of path or Run
        Finished run folders (or their results already loaded).
    path : str or os.PathLike
    times : sequence of float, optional
        Default: those of :func:`default_times` for the first run.
    color : {"damage", "displacement"}

    Returns
    -------
    pathlib.Path
    """
    runs = [_run(d) for d in run_dirs]
    times = default_times(runs[0].results) if times is None else times
    lims = [_ylim(r.results, r.results.nearest_frames(times)) for r in runs]
    ylim = (min(l[0] for l in lims), max(l[1] for l in lims))
    width = max(r.results.width for r in runs)
    aspect = (ylim[1] - ylim[0]) / width
    ncol, nrow = len(times), len(runs)
    vmax = 1.0
    if color == "displacement":
        vmax = max(_vmax_displacement(r.results, r.results.nearest_frames(times)) for r in runs)
    fig, axes = plt.subplots(nrow, ncol, figsize=(3.4 * ncol + 1.2, nrow * (3.0 * aspect + 0.8) + 0.6),
                             squeeze=False, layout="constrained")
    labels = short_labels([run.label for run in runs])
    for i, run in enumerate(runs):
        for j, k in enumerate(run.results.nearest_frames(times)):
            ax = axes[i, j]
            coll = _panel(ax, run.results, k, color, ylim, vmax)
            ax.set_xlim(0, width)
            ax.tick_params(labelsize=7)
            if j == 0:  # the run's label over its row (a y label that long overlaps the next row's)
                ax.set_title(f"{labels[i]}    t = {run.results.frame_time[k]:.1f}", fontsize=9, loc="left")
                ax.set_ylabel(Y_LABEL, fontsize=8)
            if i == nrow - 1:
                ax.set_xlabel(X_LABEL, fontsize=8)
    fig.colorbar(coll, ax=axes.ravel().tolist(), shrink=0.7,
                 label="damage" if color == "damage" else "displacement (length)")
    fig.suptitle(f"the layer across the sweep (rows: runs; columns: the dumped frames nearest "
                 f"to t = {', '.join(f'{t:.0f}' for t in times)}), coloured by {color}", fontsize=10)
    return _save(fig, path)


def short_labels(labels):
    """Run labels without the ``key=value`` words that all of them share."""
    words = [label.split() for label in labels]
    common = set.intersection(*(set(w) for w in words)) if words else set()
    return [" ".join(w for w in ws if w not in common or "=" not in w) or label
            for ws, label in zip(words, labels)]


def curves(run_dirs, path, t_remove=None):
    """Midspan sag and broken bonds against time, one line per run.

    Parameters
    ----------
    run_dirs : sequence of path or Run
        Run folders with ``series.npz``.
    path : str or os.PathLike
    t_remove : float, optional
        Drawn as a dashed line.

    Returns
    -------
    pathlib.Path
    """
    runs = [_run(d) for d in run_dirs]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9.5, 6), sharex=True, layout="constrained")
    # one colour per run up to 20 (tab20), beyond that a continuous map: no colour repeats
    cmap = plt.get_cmap("tab20" if len(runs) <= 20 else "viridis")
    colors = [cmap(i / max(len(runs) - 1, 1)) if len(runs) > 20 else cmap(i) for i in range(len(runs))]
    for run, label, c in zip(runs, short_labels([r.label for r in runs]), colors):
        s = run.results
        ax1.plot(s.thermo_time, s.thermo_sag, label=label, color=c)
        ax2.plot(s.thermo_time, s.thermo_broken, label=label, color=c)
    for ax in (ax1, ax2):
        if t_remove is not None:
            ax.axvline(t_remove, color="0.5", ls="--", lw=0.8)
        ax.grid(alpha=0.3)
    ax1.set_ylabel("midspan sag (length)")
    ax2.set_ylabel("broken bonds")
    ax2.set_xlabel(T_LABEL)
    fig.legend(*ax1.get_legend_handles_labels(), loc="outside right upper", fontsize=7)
    ax1.set_title("sag and broken bonds (dashed: t_remove, the obstacle's centre goes)", fontsize=9)
    return _save(fig, path)


def energy_plot(run_dir, path):
    """Energy budget against time: KE, PE, released energy and ``KE + PE - released``."""
    run = _run(run_dir)
    s = run.results
    fig, ax = plt.subplots(figsize=(7, 4))
    t = s.thermo_time
    ax.plot(t, s.thermo_kinetic, label="KE")
    ax.plot(t, s.thermo_potential - s.thermo_potential[0], label="PE - PE(0)")
    ax.plot(t, s.thermo_released, label="released by breaking")
    ax.plot(t, s.thermo_budget - s.thermo_budget[0], label="KE + PE - released, minus t = 0",
            color="k", lw=1.2)
    ax.set_xlabel(T_LABEL)
    ax.set_ylabel("energy (units of D)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax.set_title(f"{run.label}: energy budget", fontsize=9)
    return _save(fig, path)


def damage_map(run_dir, path, frame=-1):
    """Damage binned over the layer's t = 0 shape (Lagrangian map), at one frame."""
    run = _run(run_dir)
    s = run.results
    grid = s.damage_grid[frame]
    fig, ax = plt.subplots(figsize=(8, 2.6))
    xe, ye = s.grid_xedges, s.grid_yedges
    im = ax.pcolormesh(xe, ye, np.ma.masked_invalid(grid), cmap="inferno_r", vmin=0, vmax=1)
    ax.set_aspect("equal")
    ax.set_xlabel("x at t = 0 (length)")
    ax.set_ylabel("y at t = 0")
    fig.colorbar(im, ax=ax, label="mean damage", shrink=0.8)
    ax.set_title(f"{run.label}: damage at t = {s.frame_time[frame]:.1f}, "
                 f"mapped onto the t = 0 layer", fontsize=9)
    return _save(fig, path)


def profile_plot(run_dir, path, n=5):
    """Deflection of the layer along x at several times (Lagrangian strips)."""
    run = _run(run_dir)
    s = run.results
    ks = np.linspace(0, len(s.frame_time) - 1, n).astype(int)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for k in ks:
        ax.plot(s.profile_x, s.profile_deflection[k], label=f"t = {s.frame_time[k]:.0f}")
    ax.set_xlabel("x at t = 0 (length)")
    ax.set_ylabel("deflection y - y(0)")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    ax.set_title(f"{run.label}: profile of the deformed layer", fontsize=9)
    return _save(fig, path)


def has_3d(run_dir):
    """Whether the run has 3D results (``sinkhole.npz``: a ``-var dimension 3`` run)."""
    return (_run(run_dir).run_dir / SERIES_3D).is_file()


def settlement_profile(run_dir, path, n=6):
    """The subsidence bowl of a 3D run: surface settlement against the distance from the
    cavity's axis at ``n`` times from the removal on, with the width at half depth and the
    crater's diameter at the last frame marked (:mod:`ljbreak.sinkhole`)."""
    run = _run(run_dir)
    s = SinkholeResults.load(run.run_dir / SERIES_3D)
    after = np.nonzero(s.time >= s.t_remove - 1e-9)[0]
    ks = after[np.linspace(0, len(after) - 1, min(n, len(after))).astype(int)]
    fig, ax = plt.subplots(figsize=(7, 3.8))
    for k in ks:
        ax.plot(s.r, s.settlement[k], marker=".", label=f"t = {s.time[k]:.1f}")
    for width, style, what in ((s.bowl_width[-1], "--", "width at half depth"),
                               (s.crater_diameter[-1], ":", "crater diameter (10 % of depth)")):
        if np.isfinite(width):
            ax.axvline(width / 2, color="k", ls=style, lw=0.8, label=f"{what}: {width:.1f}")
    ax.invert_yaxis()
    ax.set_xlabel("distance from the cavity's axis r (length)")
    ax.set_ylabel("surface settlement (down)")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    ax.set_title(f"{run.label}: subsidence bowl, depth {s.depth[-1]:.2f} at t = {s.time[-1]:.1f}",
                 fontsize=9)
    return _save(fig, path)


def damage_views_plot(run_dir, path):
    """The damage of a 3D run's last frame seen from above (each column's mean) and in the
    vertical section through the cavity's axis, on the layer as it was before the removal."""
    run = _run(run_dir)
    s = SinkholeResults.load(run.run_dir / SERIES_3D)
    fig, (top, side) = plt.subplots(1, 2, figsize=(10, 4.2))
    e = s.plan_edges
    im = top.pcolormesh(e, e, np.ma.masked_invalid(s.plan), cmap="inferno_r", vmin=0, vmax=1)
    top.set_aspect("equal")
    top.set_xlabel("x before the removal (length)")
    top.set_ylabel("z before the removal")
    top.set_title("from above", fontsize=9)
    side.pcolormesh(e, s.section_yedges, np.ma.masked_invalid(s.section), cmap="inferno_r",
                    vmin=0, vmax=1)
    side.set_aspect("equal")
    side.set_xlabel("x before the removal (length)")
    side.set_ylabel("y before the removal")
    side.set_title(f"section through the axis (|z - {s.center[1]:g}| <= a)", fontsize=9)
    fig.colorbar(im, ax=[top, side], label="mean damage", shrink=0.8)
    fig.suptitle(f"{run.label}: damage at t = {s.time[-1]:.1f}", fontsize=9)
    return _save(fig, path)


def _short(label, width=60):
    """A run's label cut to fit a figure's title (a sweep's label lists every variable)."""
    return textwrap.shorten(label, width, placeholder=" …")


def axis_settlement_plot(run_dir, path):
    """The subsidence bowl's depth (the largest surface settlement) of a 3D run against time,
    the removal marked: the settlement-time curve of a field record."""
    run = _run(run_dir)
    s = SinkholeResults.load(run.run_dir / SERIES_3D)
    fig, ax = plt.subplots(figsize=(6, 3.4))
    ax.plot(s.time, s.depth, marker=".")
    ax.axvline(s.t_remove, color="k", ls=":", lw=0.8, label=f"removal, t = {s.t_remove:g}")
    ax.invert_yaxis()
    ax.set_xlabel("time")
    ax.set_ylabel("bowl depth, the largest settlement (down)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax.set_title(f"{_short(run.label)}: settlement against time", fontsize=9)
    return _save(fig, path)


def snapshot_3d(run_dir, path):
    """The soil of a 3D run's last frame in perspective, the half in front of the cavity's
    axis cut away so that the section through the axis shows, coloured by damage (the
    analysis keeps that half, thinned: :attr:`ljbreak.sinkhole.SinkholeResults.snapshot`)."""
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401  (registers the 3d projection)

    run = _run(run_dir)
    s = SinkholeResults.load(run.run_dir / SERIES_3D)
    x, y, z, d = s.snapshot.T
    fig = plt.figure(figsize=(7, 5.2))
    ax = fig.add_subplot(projection="3d")
    points = ax.scatter(x, z, y, c=d, cmap="inferno_r", vmin=0, vmax=1, s=2 if len(x) > 5000 else 8,
                        depthshade=False)
    ax.set_box_aspect([max(np.ptp(v), 1e-9) for v in (x, z, y)])     # lengths to scale
    ax.set_xlabel("x")
    ax.set_ylabel("z")
    ax.set_zlabel("y (up)")
    ax.view_init(elev=18, azim=-60)
    fig.colorbar(points, ax=ax, shrink=0.6, label="damage")
    ax.set_title(f"{_short(run.label)}: t = {s.time[-1]:.1f}, cut through the cavity's axis", fontsize=9)
    return _save(fig, path)


def movie(run_dir, path, color="damage", max_frames=40, fps=8):
    """A short movie of a run: GIF with Pillow, or MP4 where ffmpeg exists.

    Parameters
    ----------
    run_dir : str or os.PathLike or Run
    path : str or os.PathLike
        The extension picks the format (``.gif`` or ``.mp4``).
    color : {"damage", "displacement"}
    max_frames : int
    fps : int

    Returns
    -------
    pathlib.Path or None
        None when no writer for the format is available (a note says so).
    """
    from matplotlib import animation

    path = Path(path)
    writer_name = "pillow" if path.suffix == ".gif" else "ffmpeg"
    if not animation.writers.is_available(writer_name):
        return None
    run = _run(run_dir)
    res = run.results
    n = len(res.frame_time)
    ks = np.unique(np.linspace(0, n - 1, min(max_frames, n)).astype(int))
    ylim = _ylim(res, ks)
    vmax = _vmax_displacement(res, ks) if color == "displacement" else 1.0
    aspect = (ylim[1] - ylim[0]) / res.width
    fig, ax = plt.subplots(figsize=(6, 6 * aspect + 0.8), dpi=80)

    def draw(k):
        ax.clear()
        _panel(ax, res, k, color, ylim, vmax)
        ax.set_xlabel(X_LABEL, fontsize=8)
        ax.set_title(f"{run.label}   t = {res.frame_time[k]:.1f}", fontsize=9, loc="left")

    anim = animation.FuncAnimation(fig, draw, frames=list(ks))
    writer = animation.PillowWriter(fps=fps) if writer_name == "pillow" else animation.FFMpegWriter(fps=fps)
    path.parent.mkdir(parents=True, exist_ok=True)
    anim.save(str(path), writer=writer, dpi=80)
    plt.close(fig)
    return path


def _save(fig, path):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
