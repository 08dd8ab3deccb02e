"""The layer as a beam under its own weight: lattice layers and the deck's packings relaxed
(FIRE) over a gap, against Euler-Bernoulli and Timoshenko (studies/beam.py, beam_a.py,
fire_step.py; docs/beam.md).

``MAX_ITER`` (FIRE iterations per relaxation) is a setting a study may change;
``UNCONVERGED`` collects |F| / tolerance of every relaxation that stopped above it.
"""

import json
import math
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from .common import new_lmp, run_deck

SQ3 = math.sqrt(3.0)
S_ROW = SQ3 / 2                      # row spacing of the triangular lattice (a = 1)
C_BOND = 72.0                        # Pi''(a) for D = a = 1
E_LAT = 2 * C_BOND / SQ3             # 83.138
G_LAT = SQ3 / 4 * C_BOND             # 31.177
KAPPA = 5.0 / 6.0
REL_TOL = 1e-7                       # relaxation stops at |F| < REL_TOL x the load's force
STRAIN = 1e-3                        # largest bending strain of the load (C11 is linear to 5e-5 there)
UNCONVERGED = []                     # |F| / tolerance of every relaxation that stopped above it
MAX_ITER = 1000000                   # FIRE iterations per relaxation at most


def sag_theory(q, L, h, E=E_LAT):
    """Midspan sag of a clamped-clamped beam under uniform load q: (EB, Timoshenko).

    G = 3/8 E, i.e. nu = 1/3 as for the lattice."""
    w_eb = q * L ** 4 / (384 * E * h ** 3 / 12)
    return w_eb, w_eb + q * L ** 2 / (8 * KAPPA * E * (G_LAT / E_LAT) * h)


def gravity_for(L, h, rho_line):
    """g at which the clamped beam's support moment q L^2/12 gives a strain of STRAIN."""
    # sigma = M (h/2) / I = q L^2 / (2 h^2) = E * STRAIN
    return STRAIN * E_LAT * 2 * h * h / (L * L * rho_line)


# ----------------------------------------------------------------------------- LAMMPS
UNIT = dict(D=1.0, a=1.0, m=1.0)     # the material of the lattice series and of docs/beam.md
FIRE_TMAX = 10                       # LAMMPS's default: FIRE's step grows up to tmax x timestep


def commands(lmp, text):
    for line in text.strip().splitlines():
        lmp.command(line.strip())


def common(mat=UNIT):
    """Pair style, mass, neighbors, computes and the minimizer for a material (D, a, m).

    FIRE's step grows up to FIRE_TMAX x the timestep, and it must stay below the
    velocity-Verlet bound 2/omega_max = 2/sqrt(6 C/m), C = 72 D/a^2 (0.096 at D = a = m = 1),
    or the stiffest modes go unstable: each blow-up makes FIRE's power F.v negative, which
    zeroes the velocities and halves the step, and the slow bending mode of a long span then
    creeps (no inertia) instead of converging. So the timestep is set here, at 0.005
    a sqrt(m/D) (FIRE's largest step 0.52 of the bound), never inherited: read_restart
    restores the step of the run that wrote it, the deck's stage-1 dt_stack = 0.02, with which
    FIRE did not converge in 1e6 iterations (docs/beam.md).
    """
    D, a, m = mat["D"], mat["a"], mat["m"]
    return f"""
pair_style lj/break
pair_coeff * * {D!r} {a!r}
mass * {m!r}
timestep {0.005 * a * math.sqrt(m / D)!r}
neighbor {0.3 * a!r} bin
neigh_modify every 1 delay 0 check yes exclude type 2 2
compute net all pair lj/break
thermo_style custom step pe pxx vol fnorm c_net[1] c_net[2]
thermo_modify norm no
group free type 1
group held type 2
fix hold held setforce 0.0 0.0 0.0
fix e2d all enforce2d
min_style fire
min_modify tmax {FIRE_TMAX}
"""


def y_of(lmp, wanted):
    """y of the atoms with IDs ``wanted`` (IDs have gaps once the gap is removed)."""
    nlocal = lmp.extract_global("nlocal")
    x = lmp.numpy.extract_atom("x")[:nlocal]
    ids = lmp.numpy.extract_atom("id")[:nlocal]
    order = np.argsort(ids)
    return x[order[np.searchsorted(ids[order], wanted)], 1].copy()


def midspan(lmp, xc, a=1.0):
    """IDs of the free atoms within a/2 of x = xc, and all atoms' x and type in ID order."""
    nlocal = lmp.extract_global("nlocal")
    ids = lmp.numpy.extract_atom("id")[:nlocal]
    order = np.argsort(ids)
    x = lmp.numpy.extract_atom("x")[:nlocal][order]
    types = lmp.numpy.extract_atom("type")[:nlocal][order]
    return ids[order][(types == 1) & (np.abs(x[:, 0] - xc) < 0.51 * a)], x, types


def open_gap(lmp, xlo, xhi):
    """Delete the held (obstacle) atoms with xlo < x < xhi, keeping the other IDs."""
    commands(lmp, f"""
region gap block {xlo} {xhi} INF INF INF INF units box
group gapall region gap
group gapobs intersect gapall held
delete_atoms group gapobs compress no
""")


def gap_drop(lmp, mid, xlo, xhi, load):
    """Midspan drop when the obstacle under xlo..xhi goes, from the relaxed complete state.

    Returns the drop, the relaxation iterations used, and the intact and the broken bonds
    of the relaxed complete state."""
    it = minimize(lmp, load)
    y0 = y_of(lmp, mid)
    bonds, broken = lmp.extract_compute("net", 0, 1)[:2]
    open_gap(lmp, xlo, xhi)
    it += minimize(lmp, load)
    return float(np.mean(y0 - y_of(lmp, mid))), it, bonds, broken


def add_gravity(lmp, g, m=1.0):
    """Weight m g on the free atoms, as a force whose energy the minimizer sees.

    (fix addforce adds a force, whatever the mass: hence m g, not g.)"""
    lmp.command(f"fix grav free addforce 0.0 {-m * g!r} 0.0")
    lmp.command("fix_modify grav energy yes")


def minimize(lmp, load):
    """Relax until |F| < REL_TOL x load (the applied force); returns the iterations used.

    A relative tolerance: FIRE's round-off floor grows with the number of atoms (it sits
    near 1e-10 for 4,000 atoms), so an absolute one either stalls or is too loose.
    """
    ftol = REL_TOL * load
    start = int(lmp.get_thermo("step"))
    lmp.command(f"minimize 0.0 {ftol!r} {MAX_ITER} {10 * MAX_ITER}")
    if lmp.get_thermo("fnorm") > ftol:
        UNCONVERGED.append(lmp.get_thermo("fnorm") / ftol)
        print(f"[beam] WARNING: minimize stopped at |F| = {lmp.get_thermo('fnorm'):.3g} > {ftol:.3g}",
              file=sys.stderr, flush=True)
    return int(lmp.get_thermo("step")) - start


def lattice_beam(n, L, support, load_factor=1.0, extra=""):
    """Sag of an n-row lattice layer over a gap L (integer, in a) for a support.

    ``extra``: commands after the common ones (studies/fire_step.py: other FIRE steps)."""
    h = n * S_ROW
    g = gravity_for(L, h, n) * load_factor
    lmp = new_lmp()
    xtop = (n - 1) * S_ROW + 0.1
    if support == "clamped":
        c, x0 = 3, 0.25
        box = f"{x0 - c - 1} {x0 + L + c + 1} -1 {xtop + 1}"
        bnd, below = "s s p", -0.1
    else:
        sup = max(L, 10 * round(h))          # support length in all (both sides)
        W = L + sup
        x0 = (W - L) / 2 + 0.25
        box = f"0 {W} {-2 * S_ROW - 1} {xtop + 1}"
        bnd, below = "p s p", -2 * S_ROW - 0.1
    commands(lmp, f"""
units lj
dimension 2
atom_style atomic
atom_modify map array sort 0 0.0
boundary {bnd}
lattice hex {2 / SQ3!r}
region box block {box} -0.5 0.5 units box
create_box 2 box
region body block INF INF {below} {xtop} INF INF units box
create_atoms 1 region body
""")
    if support == "clamped":
        commands(lmp, f"""
region outside block {x0} {x0 + L} INF INF INF INF side out units box
set region outside type 2
""")
    else:
        commands(lmp, """
region under block INF INF INF -0.1 INF INF units box
set region under type 2
""")
    commands(lmp, common() + extra)
    natoms = lmp.get_natoms()
    mid, _, types = midspan(lmp, x0 + L / 2)
    add_gravity(lmp, g)
    load = g * int(np.count_nonzero(types == 1))
    if support == "clamped":
        y0 = y_of(lmp, mid)
        it = minimize(lmp, load)
        sag = float(np.mean(y0 - y_of(lmp, mid)))
    else:                                # against the layer relaxed on the complete obstacle
        sag, it, _, _ = gap_drop(lmp, mid, x0, x0 + L, load)
    broken = lmp.extract_compute("net", 0, 1)[1]
    lmp.close()
    q = n * g
    w_eb, w_t = sag_theory(q, L, h)
    return dict(support=support, rows=n, L=L, h=h, L_over_h=L / h, g=g, q=q, sag=sag,
                w_eb=w_eb, w_t=w_t, ratio_eb=sag / w_eb, ratio_t=sag / w_t, iterations=it,
                broken=broken, natoms=natoms)


def axial_force(lmp):
    """Tensile force carried by the layer across a vertical cut (T = 0: the virial)."""
    lmp.command("run 0")
    lo, hi = lmp.extract_box()[:2]
    return -lmp.get_thermo("pxx") * lmp.get_thermo("vol") / (hi[0] - lo[0])


def layer_stiffness(lmp, eps=1e-3, a=1.0):
    """Axial stiffness E h of a periodic layer with free faces, by central +-eps strains.

    The layer is relaxed (``minimize``) before and after each affine x strain, so the
    lateral contraction and any internal relaxation of a disordered packing are included.
    """
    load = 1e-3 * E_LAT * eps * lmp.get_natoms() * a * a    # scales with the layer's area
    minimize(lmp, load)
    forces = []
    for e in (eps, -eps):
        lmp.command(f"change_box all x scale {1 + e!r} remap units box")
        minimize(lmp, load)
        forces.append(axial_force(lmp))
        lmp.command(f"change_box all x scale {1 / (1 + e)!r} remap units box")
    return (forces[0] - forces[1]) / (2 * eps)


# ----------------------------------------------------------------------------- packing
def stage1_packing(work, seed, **deck):
    """The deck's stage-1 packing for a jitter seed and the deck's -var values ``deck``.

    The deck's own cache (``-var cache``, DIR/stage1-cache) holds it: its file name is the
    key of every stage-1 parameter and the LAMMPS version, and the deck checks its SHA-256
    on reuse, so a changed stage 1 gets a new packing, never an old one. The deck's
    record names the restart it computed or reused.
    """
    args = dict(deck, seed=seed)
    tag = "-".join(f"{k}{v}" for k, v in args.items())
    outdir = work / "stage1-runs" / tag
    shutil.rmtree(outdir, ignore_errors=True)           # the deck refuses an outdir it ran in
    outdir.parent.mkdir(parents=True, exist_ok=True)    # the deck makes one level only
    log = outdir.parent / f"{tag}.log"
    run = run_deck(dict(stage=1, outdir=outdir, cache=work / "stage1-cache", **args), log, timeout=1800)
    restart = run.record.stage1
    if run.rc != 0 or not run.record.completed or not restart:
        sys.exit(f"beam: stage 1 of the deck failed (rc {run.rc}), see {outdir}/log.lammps:\n{run.out[-500:]}")
    return Path(restart)


def read_packing(restart):
    """A LAMMPS instance holding a stage-1 packing at rest."""
    lmp = new_lmp()
    commands(lmp, f"""
atom_modify map array sort 0 0.0
read_restart {restart}
velocity all set 0 0 0
""")
    return lmp


def packing_layer_stiffness(restart, mat=UNIT):
    """E h of the stacked layer alone (obstacle deleted)."""
    lmp = read_packing(restart)
    commands(lmp, """
group obst type 2
delete_atoms group obst compress no
""")
    commands(lmp, common(mat))
    eh = layer_stiffness(lmp, a=mat["a"])
    lmp.close()
    return eh


def removal_drop(restart, gap, g, g_tol, mat):
    """Midspan drop when the obstacle under the gap goes, with gravity g (may be 0).

    The relaxations stop relative to the weight under gravity g_tol."""
    a = mat["a"]
    lmp = read_packing(restart)
    commands(lmp, common(mat))
    lo, hi = lmp.extract_box()[:2]
    # stage 1's box ends just below the obstacle: room for the sag (boundary f in y)
    lmp.command(f"change_box all y final {lo[1] - gap / 4!r} {hi[1]!r} units box")
    xc = (hi[0] + lo[0]) / 2
    mid, x, types = midspan(lmp, xc, a)
    soil = types == 1
    # thickness: per a-wide column over the span, top - bottom centre + one row spacing
    cols = np.floor((x[soil, 0] - (xc - gap / 2)) / a).astype(int)
    ys = x[soil, 1]
    spans = [ys[cols == k] for k in range(int(gap / a))]
    geo = dict(W=hi[0] - lo[0], nsoil=int(soil.sum()),
               h=float(np.mean([c.max() - c.min() for c in spans]) + S_ROW * a))
    add_gravity(lmp, g, mat["m"])
    drop, it, geo["bonds0"], before = gap_drop(lmp, mid, xc - gap / 2, xc + gap / 2,
                                       g_tol * mat["m"] * geo["nsoil"])
    broken = (before, lmp.extract_compute("net", 0, 1)[1])
    lmp.close()
    return drop, it, broken, geo


def packing_beam(restart, gap, g, eh, mat=UNIT):
    """Sag of the stacked layer over a gap (centred) due to its weight.

    Removing the obstacle also releases the packing's self-stress (its bonds were formed
    at the stage-1 contact distances, not at a), which moves the layer whatever g is. In
    the linear regime the weight's share is the difference of the drops at g and at 0.
    Near-critical bonds of a fresh network may break as it relaxes (before and after the
    removal: broken_relax, broken_open); breaks_match says whether as many broke at g as
    at 0, i.e. whether both drops are of the same network.
    eh is the layer's axial stiffness (:func:`packing_layer_stiffness`). The lattice's
    E and G hold for any a when D and m scale as a^2 (the material of ``mat``).
    """
    dropped, it, broken, geo = removal_drop(restart, gap, g, g, mat)
    prestress, it0, broken0, _ = removal_drop(restart, gap, 0.0, g, mat)
    sag = dropped - prestress
    h, W, nsoil = geo["h"], geo["W"], geo["nsoil"]
    e_layer = eh / h
    q = nsoil * mat["m"] * g / W
    w_eb, w_t = sag_theory(q, gap, h)
    return dict(support="packing", L=gap, W=W, nsoil=nsoil, h=h, h_mass=nsoil * S_ROW * mat["a"] ** 2 / W,
                L_over_h=gap / h, E_layer=e_layer, ratio_eb_layer=sag / w_eb * e_layer / E_LAT,
                ratio_t_layer=sag / sag_theory(q, gap, h, e_layer)[1],
                g=g, q=q, sag=sag, prestress_drop=prestress, w_eb=w_eb, w_t=w_t,
                ratio_eb=sag / w_eb, ratio_t=sag / w_t, iterations=it + it0,
                broken=max(broken[1], broken0[1]), broken_relax=broken[0], broken_open=broken[1] - broken[0],
                breaks_match=broken == broken0, bonds_per_soil=2 * geo["bonds0"] / nsoil)


def mean_sd(values):
    v = np.asarray(values, float)
    return dict(mean=float(v.mean()), sd=float(v.std(ddof=1)) if len(v) > 1 else 0.0, n=len(v))


def progress(t0, text):
    print(f"[beam {time.time() - t0:5.0f} s] {text}", file=sys.stderr, flush=True)


def write_results(res, stem, markdown, plot):
    """STEM-<LAMMPS version>.{json,md} and STEM.png; returns the markdown."""
    from lammps import lammps
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    res["lammps_version"] = lmp.version()
    lmp.close()
    base = f"{stem.name}-{res['lammps_version']}"
    stem.with_name(base + ".json").write_text(json.dumps(res, indent=1))
    md = markdown(res)
    stem.with_name(base + ".md").write_text(md)
    plot(res, stem.with_name(stem.name + ".png"))
    return md
