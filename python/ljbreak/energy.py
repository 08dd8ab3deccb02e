"""Energy budgets of a soil-layer run: rebuilt from a dump, or read from the log's thermo output.

The dump's budget (:class:`EnergyBudget`) counts the layer alone; the
log's (:func:`thermo_energy_budget`) is exact.
"""

import numpy as np
from MDAnalysis.lib.distances import self_capped_distance

from .analysis import ReferenceNetwork, _LayerAnalysis, _xy, _xyz
from .potential import bond_energy, critical_distance


class EnergyBudget(_LayerAnalysis):
    """Energy budget of the layer per frame, rebuilt from the dump.

    Kinetic energy ``sum m v^2 / 2``; gravitational energy ``m g sum (y -
    y_ref)`` relative to the reference frame; pair energy of the bonds still
    intact in a :class:`ReferenceNetwork` (``Pi(r)``) plus contact repulsion
    of the other close pairs (``Pi(r) + D`` for ``r < a``); energy released
    by breaking, ``-Pi(b)`` per broken bond (a bond breaks at ``r = b``, to
    within one step). ``conserved = kinetic + pair + gravity - released`` is
    constant without damping; its loss is what damping dissipated. Pairs
    with particles outside the group (a fixed obstacle) are not counted:
    the log's thermo columns (:func:`thermo_energy_budget`) are exact.

    Parameters
    ----------
    atomgroup : MDAnalysis.AtomGroup
        Needs velocities in the dump.
    D, a : float
        ``pair_coeff`` parameters.
    g : float
        Gravitational acceleration (magnitude, pointing to -y).
    cutoff : float, optional
        ``b`` (default ``a (13/7)^(1/6)``).
    ref_frame, ref_time, box
        Reference frame and periodic box.

    Attributes
    ----------
    results.time, results.kinetic, results.gravity, results.pair,
    results.released, results.conserved, results.dissipated : numpy.ndarray
    """

    def __init__(self, atomgroup, D=1.0, a=1.0, g=0.0, cutoff=None, ref_frame=0,
                 ref_time=None, box=None, **kw):
        super().__init__(atomgroup, ref_frame, ref_time, **kw)
        self.D, self.a, self.g, self.box = float(D), float(a), float(g), box
        self.cutoff = critical_distance(a) if cutoff is None else float(cutoff)

    def _prepare(self):
        if not self.u.trajectory.ts.has_velocities:
            raise ValueError("EnergyBudget needs velocities (vx vy) in the dump")
        self._load_reference()
        self.net = ReferenceNetwork(self.ref_positions, self.cutoff, self.box)
        self._released_each = -float(bond_energy(self.cutoff, self.D, self.a))
        self._start_times()
        for k in ("kinetic", "gravity", "pair", "released", "conserved", "dissipated"):
            self.results[k] = np.zeros(self.n_frames)

    def _single_frame(self):
        self._record_time()
        i = self._frame_index
        p = _xy(self.ag)
        m = self.ag.masses.astype(float)
        v = self.ag.velocities[:, :2].astype(float)
        kinetic = 0.5 * float((m * (v * v).sum(axis=1)).sum())
        gravity = self.g * float((m * (p[:, 1] - self.ref_positions[:, 1])).sum())
        r = self.net.update(p)
        bonded = float(bond_energy(r[self.net.intact], self.D, self.a).sum())
        # Contacts: every close pair that is not an intact bond repels for r < a.
        close, dist = self_capped_distance(_xyz(p), max_cutoff=self.a,
                                           box=self.box)
        close = np.asarray(close, dtype=np.intp).reshape(-1, 2)
        dist = np.asarray(dist, dtype=float)
        if len(close):
            lo, hi = np.minimum(close[:, 0], close[:, 1]), np.maximum(close[:, 0], close[:, 1])
            bp = self.net.pairs[self.net.intact]
            bond_keys = np.minimum(bp[:, 0], bp[:, 1]) * self.net.n_atoms + np.maximum(bp[:, 0], bp[:, 1])
            not_bond = ~np.isin(lo * self.net.n_atoms + hi, bond_keys)
            contact = float((bond_energy(dist[not_bond], self.D, self.a) + self.D).sum())
        else:
            contact = 0.0
        released = self._released_each * float((~self.net.intact).sum())
        res = self.results
        res.kinetic[i], res.gravity[i], res.pair[i] = kinetic, gravity, bonded + contact
        res.released[i] = released
        res.conserved[i] = kinetic + gravity + bonded + contact - released

    def _conclude(self):
        res = self.results
        if self.n_frames:
            res.dissipated = res.conserved[0] - res.conserved


def thermo_energy_budget(thermo, columns):
    """The energy budget from the log's thermo columns.

    Parameters
    ----------
    thermo : dict of str to numpy.ndarray
        :meth:`ljbreak.logio.LogData.thermo` output.
    columns : dict
        Meaning to thermo column name: ``time`` (or ``step`` and a ``dt``
        float entry), ``kinetic``, ``potential``, ``released`` and,
        optionally, ``budget`` (the deck's conserved-energy column).

    Returns
    -------
    dict of str to numpy.ndarray
        ``time``, ``kinetic``, ``potential``, ``released``, ``conserved``
        (``kinetic + potential - released``, or the deck's own column) and
        ``drift`` (``conserved - conserved[0]``).
    """
    def col(name):
        key = columns.get(name)
        return None if key is None or key not in thermo else np.asarray(thermo[key], dtype=float)

    time = col("time")
    if time is None:
        time = col("step") * float(columns.get("dt", 1.0))
    out = {"time": time}
    for name in ("kinetic", "potential", "released"):
        v = col(name)
        out[name] = v if v is not None else np.full(len(time), np.nan)
    budget = col("budget")
    out["conserved"] = budget if budget is not None else (
        out["kinetic"] + out["potential"] - np.nan_to_num(out["released"]))
    out["drift"] = out["conserved"] - out["conserved"][0] if len(time) else out["conserved"]
    return out
