"""The analysis results of one run (``series.npz``): one schema, saved and loaded here.

:func:`ljbreak.postprocess.summarize_run` fills a :class:`RunResults` from
the log and the dumps and saves it; the figures and the report load it and
never read the dumps themselves.
"""

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from .errors import LJBreakInputError


@dataclass
class RunResults:
    """Time series, per-frame maps and snapshots of one run.

    Attributes
    ----------
    thermo_time, thermo_sag, thermo_broken, thermo_intact, thermo_kinetic,
    thermo_potential, thermo_released, thermo_budget : numpy.ndarray
        Stage-2 thermo output (exact: the deck's and the plugin's own numbers).
    frame_time, frame_sag, n_fragments, largest, mean_damage : numpy.ndarray
        Per dumped frame.
    damage_grid, grid_xedges, grid_yedges : numpy.ndarray
        ``(n_frames, ny, nx)`` mean damage over the t = 0 layer, and its cells.
    profile_x, profile_top, profile_bottom, profile_deflection : numpy.ndarray
        Profile of the deformed layer (``(n_frames, n_bins)``).
    soil_x, soil_y, soil_damage, soil_displacement : numpy.ndarray
        ``(n_frames, N)`` snapshots of the soil particles (displacement since t = 0).
    obstacle_x, obstacle_y : numpy.ndarray
        The obstacle particles at t = 0.
    obstacle_removed : numpy.ndarray
        Bool per obstacle particle: deleted at ``t_remove``.
    a, width, t_remove : float
        Particle diameter, box width (periodic in x), time of the removal.
    """

    thermo_time: np.ndarray
    thermo_sag: np.ndarray
    thermo_broken: np.ndarray
    thermo_intact: np.ndarray
    thermo_kinetic: np.ndarray
    thermo_potential: np.ndarray
    thermo_released: np.ndarray
    thermo_budget: np.ndarray
    frame_time: np.ndarray
    frame_sag: np.ndarray
    n_fragments: np.ndarray
    largest: np.ndarray
    mean_damage: np.ndarray
    damage_grid: np.ndarray
    grid_xedges: np.ndarray
    grid_yedges: np.ndarray
    profile_x: np.ndarray
    profile_top: np.ndarray
    profile_bottom: np.ndarray
    profile_deflection: np.ndarray
    soil_x: np.ndarray
    soil_y: np.ndarray
    soil_damage: np.ndarray
    soil_displacement: np.ndarray
    obstacle_x: np.ndarray
    obstacle_y: np.ndarray
    obstacle_removed: np.ndarray
    a: float
    width: float
    t_remove: float

    def save(self, path):
        """Write ``path`` (``.npz``, compressed) atomically."""
        import os
        path = Path(path)
        tmp = path.with_name(path.name + ".tmp.npz")
        try:
            np.savez_compressed(tmp, **{f.name: getattr(self, f.name) for f in fields(self)})
            os.replace(tmp, path)
        except OSError as err:
            tmp.unlink(missing_ok=True)
            raise OSError(err.errno, err.strerror, str(path)) from None

    @classmethod
    def load(cls, path):
        """Read ``path``.

        Raises
        ------
        LJBreakInputError
            Missing, damaged, or written by another version of this schema
            (run ``ljbreak analyse`` on the run folder again).
        """
        path = Path(path)
        try:
            with np.load(path) as data:
                values = {f.name: data[f.name] for f in fields(cls)}
        except (OSError, KeyError, ValueError) as err:
            raise LJBreakInputError(f"{path}: missing, damaged or of another version ({err}); "
                                    f"run 'ljbreak analyse' on its run folder again") from None
        for name in ("a", "width", "t_remove"):
            values[name] = float(values[name])
        return cls(**values)

    def snapshot(self, k):
        """Frame ``k``: ``(soil, obstacle)``, dicts of ``x``, ``y`` (and soil's ``damage``,
        ``displacement``); the obstacle without its removed part after ``t_remove``."""
        soil = {"x": self.soil_x[k], "y": self.soil_y[k], "damage": self.soil_damage[k],
                "displacement": self.soil_displacement[k]}
        keep = ~self.obstacle_removed if self.frame_time[k] > self.t_remove + 1e-9 else slice(None)
        return soil, {"x": self.obstacle_x[keep], "y": self.obstacle_y[keep]}

    def nearest_frames(self, times):
        """Frame indices nearest to the given times."""
        return [int(np.argmin(np.abs(self.frame_time - t))) for t in times]
