"""Reference numbers of the force-style cases, from the independent Python model.

The model is the physics of docs/pair_lj_break.md written in numpy with the pair formulas
of ``ljbreak_testlib`` (never output of LAMMPS): every pair within ``b`` at the first
setup is bonded; a bonded pair feels ``Pi(r) - offset`` up to ``b`` and breaks for good
in the step its distance exceeds ``b`` (releasing ``-(Pi(r) - offset)``); any other pair
feels ``Pi(r) + D`` below ``a``; damping ``-gamma (v_ij . e_ij) e_ij`` acts on both. The
run is LAMMPS's velocity Verlet (``fix nve``, mass 1), whose force evaluation sees the
half-step velocities; the setup of each ``run`` evaluates forces again with the on-step
ones.

Regenerate the references of every case (or of those named) from the ``tests`` folder::

    scripts/with-lammps current sh -c 'cd tests && python -m force_styles.generate [NAME ...]'

The input part of each file (above ``force_styles.cases.MARKER``) is kept as written.
"""

import sys

import numpy as np
import yaml

from force_styles.cases import HERE, input_text, load, names, pair_coeffs, system, type_coeffs
from ljbreak.potential import bond_energy, bond_force
from ljbreak_testlib import minimum_image

#: Voigt order of LAMMPS's virial and pressure vectors.
VOIGT = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]


class Model:
    """State of one case: atoms, the bond of every pair, per-atom break records.

    Parameters
    ----------
    case : dict
        A loaded case.
    sys : dict, optional
        Its :func:`~force_styles.cases.system` (default: drawn from the case).
    """

    def __init__(self, case, sys=None):
        self.case = case
        sys = system(case) if sys is None else sys
        self.x, self.v, self.types = sys["x"].copy(), sys["v"].copy(), sys["types"]
        self.lengths, self.periodic = sys["hi"] - sys["lo"], sys["periodic"]
        self.i, self.j = np.triu_indices(len(self.x), 1)
        D, a, b, gamma = pair_coeffs(case)[self.types[self.i], self.types[self.j]].T
        self.D, self.a, self.b, self.gamma = D, a, b, gamma
        self.offset = bond_energy(b, D, a) if case.get("shift", "no") == "yes" else 0.0 * b
        n = len(self.x)
        self.bond = self.distances()[1] < self.b
        self.broken = np.zeros(n)
        self.released = np.zeros(n)

    def distances(self):
        """Separation ``x_i - x_j`` (minimum image) and distance of every pair."""
        d = minimum_image(self.x[self.i] - self.x[self.j], self.lengths, self.periodic)
        return d, np.sqrt(np.einsum("pk,pk->p", d, d))

    def evaluate(self):
        """Forces, energy and virial at the current state; bonds beyond ``b`` break first."""
        d, r = self.distances()
        breaking = self.bond & (r > self.b)
        gain = -(bond_energy(r[breaking], self.D[breaking], self.a[breaking])
                 - self.offset[breaking])
        for ends in (self.i[breaking], self.j[breaking]):
            np.add.at(self.broken, ends, 1.0)
            np.add.at(self.released, ends, 0.5 * gain)
        self.bond &= ~breaking
        contact = ~self.bond & (r < self.a)
        acting = self.bond | contact
        pi = bond_energy(r, self.D, self.a)
        energy = np.where(self.bond, pi - self.offset, np.where(contact, pi + self.D, 0.0))
        e = d / r[:, None]
        dv = self.v[self.i] - self.v[self.j]
        scalar = np.where(acting, bond_force(r, self.D, self.a)
                          - self.gamma * np.einsum("pk,pk->p", dv, e), 0.0)
        fij = scalar[:, None] * e  # on atom i, the opposite on j
        self.f = np.zeros_like(self.x)
        np.add.at(self.f, self.i, fij)
        np.add.at(self.f, self.j, -fij)
        self.vdwl = float(energy.sum())
        self.stress = [float(np.sum(d[:, p] * fij[:, q])) for p, q in VOIGT]

    def network(self):
        """``compute pair lj/break``: intact, broken, released, formed."""
        intact, broken = float(self.bond.sum()), float(self.broken.sum() / 2)
        return [intact, broken, float(self.released.sum()), intact + broken]

    def per_atom(self):
        """``compute lj/break/atom`` rows: intact, broken, damage, released."""
        intact = np.zeros(len(self.x))
        for ends in (self.i[self.bond], self.j[self.bond]):
            np.add.at(intact, ends, 1.0)
        total = intact + self.broken
        damage = np.divide(self.broken, total, out=np.zeros_like(total), where=total > 0)
        return np.column_stack([intact, self.broken, damage, self.released])

    def run(self, steps):
        """One ``run steps``: its setup evaluates, then velocity Verlet steps."""
        dt = float(self.case["timestep"])
        self.evaluate()
        for _ in range(steps):
            self.v += 0.5 * dt * self.f
            self.x += dt * self.v
            self.evaluate()
            self.v += 0.5 * dt * self.f

    def observed(self, prefix):
        """The reference entries of the current state, keys prefixed (``init``, ``run``...)."""
        return {f"{prefix}_vdwl": self.vdwl, f"{prefix}_stress": self.stress,
                f"{prefix}_network": self.network(),
                f"{prefix}_forces": self.f.tolist(),
                f"{prefix}_peratom": self.per_atom().tolist()}


def references(case):
    """Every reference entry of ``case``.

    ``init_*``: the first setup; ``run_*``: after ``run_steps``; ``data_*``: a fresh
    network (``read_data`` keeps coefficients, not bonds) at the state after the run;
    ``restart_*`` (damped cases only): the run split at ``restart_step``, whose second
    setup sees on-step velocities (undamped, a split run is the straight one).
    """
    model = Model(case)
    model.evaluate()
    refs = dict(natoms=len(model.x), **model.observed("init"))
    model.run(case["run_steps"])
    refs.update(model.observed("run"))
    fresh = Model(case, dict(system(case), x=model.x, v=model.v))
    fresh.evaluate()
    refs.update(fresh.observed("data"))
    if np.any(type_coeffs(case)[:, 3] > 0):
        split = Model(case)
        split.run(case["restart_step"])
        split.run(case["run_steps"] - case["restart_step"])
        refs.update(split.observed("restart"))
    return refs


def write(name):
    """Rewrite the references of case ``name`` below its input."""
    refs = references(load(name))
    (HERE / f"{name}.yaml").write_text(
        input_text(name) + yaml.safe_dump(refs, default_flow_style=None, sort_keys=False,
                                          width=100))


def main(argv):
    """Regenerate the named cases, or all."""
    for name in argv or names():
        write(name)
        print(f"{name}: references written", file=sys.stderr)


if __name__ == "__main__":
    main(sys.argv[1:])
