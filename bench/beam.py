#!/usr/bin/env python3
"""Beam under self-weight against Euler-Bernoulli and Timoshenko theory (issue 5).

    scripts/with-lammps debian  python bench/beam.py [--quick] [--out DIR]
    scripts/with-lammps current python bench/beam.py [--quick] [--out DIR]

A layer of n rows of the triangular lattice (spacing a, row spacing s = sqrt(3)/2 a,
nearest-neighbour lj/break bonds) spans a gap of width L and carries its own weight
q = n m g / a per unit length. Its static midspan sag is found by energy minimisation
(``min_style fire``: cg's line-search steps broke a near-critical bond of the packing and
then stopped at the energy jump; gravity as ``fix addforce`` with ``fix_modify energy yes``, so that the
minimised energy includes it) at a load small enough that the largest bending strain is
1e-3 (linear regime: checked by doubling the load). Theory, with the lattice's
E = 2C/sqrt(3), G = sqrt(3)/4 C (C = 72 D/a^2) and the thickness h = n s (the layer's
area per unit length: each atom stands for A0 = s a; the layer's measured axial stiffness
is E n s):

* clamped ends (Euler-Bernoulli):   w_EB = q L^4 / (384 E I),  I = h^3 / 12;
* plus shear (Timoshenko, kappa = 5/6): w_T = w_EB + q L^2 / (8 kappa G h);
* n discrete rows ("row theory"): EI = E s^3 n (n^2 - 1) / 12, clamped at the mean
  last held atom, a/2 beyond each end of the nominal span.

Three support conditions are compared:

``clamped``
    the layer continues over rigid clamps: its atoms beyond the span are held fixed.
``bonded``
    the soil-layer deck's support: the layer is periodic in x and lies on two rows of
    fixed obstacle particles outside the gap, held only by its bonds to them (its bottom
    face); the sag is measured against the same layer relaxed on the complete obstacle.
``packing``
    the deck itself: the stage-1 packing of ``inputs/soil_layer.in`` (stacked under
    gravity, i.e. with vacancies and grain boundaries), bonded by lj/break as in stage 2,
    the central obstacle removed for gaps of several widths; thickness measured from the
    particle positions.

Writes DIR/beam-<version>.{json,md} and DIR/beam.png (default DIR = build/beam); results
and their reading in docs/beam.md.
"""

import argparse
import json
import math
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from benchlib import DECK, REPO, new_lmp, report_check, run_lmp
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


def sag_lattice_theory(q, L, n, delta):
    """Timoshenko sag of n discrete rows clamped at a distance delta beyond each span end.

    The layer's axial stiffness is E s per row (measured: E h = E n s exactly), so its
    bending stiffness is that of n rows at spacing s about the middle one,
    E I = E s^3 n (n^2 - 1) / 12, i.e. (n^2 - 1)/n^2 of the continuum h^3/12.
    """
    h, span = n * S_ROW, L + 2 * delta
    ei = E_LAT * S_ROW ** 3 * n * (n * n - 1) / 12
    return q * span ** 4 / (384 * ei) + q * span ** 2 / (8 * KAPPA * G_LAT * h)


def fit_clamp_offset(rows, n, min_lh=5.0):
    """delta (in a) that best explains the sags with L/h >= min_lh, and the residuals."""
    use = [r for r in rows if r["L_over_h"] >= min_lh]
    grid = np.linspace(0.0, 10.0, 10001)
    cost = [sum(math.log(r["sag"] / sag_lattice_theory(r["q"], r["L"], n, d)) ** 2 for r in use)
            for d in grid]
    delta = float(grid[int(np.argmin(cost))])
    for r in rows:
        r["ratio_fit"] = r["sag"] / sag_lattice_theory(r["q"], r["L"], n, delta)
    return delta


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
    """Pair style, mass, neighbours, computes and the minimiser for a material (D, a, m).

    FIRE's step grows up to FIRE_TMAX x the timestep, and it must stay below the
    velocity-Verlet bound 2/omega_max = 2/sqrt(6 C/m), C = 72 D/a^2 (0.096 at D = a = m = 1),
    or the stiffest modes go unstable: each blow-up makes FIRE's power F.v negative, which
    zeroes the velocities and halves the step, and the slow bending mode of a long span then
    creeps (no inertia) instead of converging. So the timestep is set here, at 0.005
    a sqrt(m/D) (FIRE's largest step 0.52 of the bound), never inherited: read_restart
    restores the step of the run that wrote it, since issue 12 the deck's stage-1 dt_stack =
    0.02, with which FIRE did not converge in 1e6 iterations (docs/beam.md).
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
    """Weight m g on the free atoms, as a force whose energy the minimiser sees.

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

    ``extra``: commands after the common ones (bench/fire_step.py: other FIRE steps)."""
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


def lattice_layer_stiffness(n, W=40):
    lmp = new_lmp()
    commands(lmp, f"""
units lj
dimension 2
atom_style atomic
atom_modify map array
boundary p s p
lattice hex {2 / SQ3!r}
region box block 0 {W} -1 {n * S_ROW + 1} -0.5 0.5 units box
create_box 2 box
region body block INF INF -0.1 {(n - 1) * S_ROW + 0.1} INF INF units box
create_atoms 1 region body
""")
    commands(lmp, common())
    eh = layer_stiffness(lmp)
    lmp.close()
    return eh


# ----------------------------------------------------------------------------- packing
def stage1_packing(work, seed, **deck):
    """The deck's stage-1 packing for a jitter seed and the deck's -var values ``deck``.

    The deck's own cache (``-var cache``, DIR/stage1-cache) holds it: its file name is the
    key of every stage-1 parameter and the LAMMPS version, and the deck checks its SHA-256
    on reuse, so a changed stage 1 gets a new packing, never an old one. The deck's
    COMPLETED names the restart it computed or reused.
    """
    args = dict(deck, seed=seed)
    tag = "-".join(f"{k}{v}" for k, v in args.items())
    outdir = work / "stage1-runs" / tag
    shutil.rmtree(outdir, ignore_errors=True)           # the deck refuses an outdir it ran in
    outdir.parent.mkdir(parents=True, exist_ok=True)    # the deck makes one level only
    log = outdir.parent / f"{tag}.log"
    rc, out, _ = run_lmp(["-nocite", "-in", str(DECK), "-var", "stage", "1", "-var", "outdir", str(outdir),
                          "-var", "cache", str(work / "stage1-cache")]
                         + [x for k, v in args.items() for x in ("-var", k, str(v))], log, timeout=1800)
    done = outdir / "COMPLETED"
    named = [line.split("=", 1)[1] for line in done.read_text().splitlines()
             if line.startswith("stage1=")] if done.exists() else []
    if rc != 0 or not named:
        sys.exit(f"beam: stage 1 of the deck failed (rc {rc}), see {outdir}/log.lammps:\n{out[-500:]}")
    return Path(named[0])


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


def _removal_drop(restart, gap, g, g_tol, mat):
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
    dropped, it, broken, geo = _removal_drop(restart, gap, g, g, mat)
    prestress, it0, broken0, _ = _removal_drop(restart, gap, 0.0, g, mat)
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


# ----------------------------------------------------------------------------- report
def fmt(x, p=4):
    return "—" if x is None else (f"{x:.{p}g}" if isinstance(x, float) else str(x))


def table(rows, extra=()):
    cols = ["L", "h", "L_over_h", "g", "sag", "w_eb", "w_t", "ratio_eb", "ratio_t"] + list(extra) + [
        "iterations", "broken"]
    head = "| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n"
    return head + "".join("| " + " | ".join(fmt(r[c]) for c in cols) + " |\n" for r in rows)


def plot(res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.3))
    lh = np.geomspace(1.8, 45, 100)
    lattice = {k: v for k, v in res["series"].items() if "packing" not in k}
    for key, rows in lattice.items():
        x = [r["L_over_h"] for r in rows]
        ax.plot(x, [r["ratio_eb"] for r in rows], "o" if "clamped" in key else "s", label=key)
        if "clamped" in key:
            n = rows[0]["rows"]
            ln = lh * n * S_ROW
            w_eb = ln ** 4 / (384 * E_LAT * (n * S_ROW) ** 3 / 12)
            ax.plot(lh, sag_lattice_theory(1.0, ln, n, 0.5) / w_eb, ":", color="grey")
    ax.plot(lh, 1 + 4 * E_LAT / (KAPPA * G_LAT) / lh ** 2, "k--", label="Timoshenko / EB (continuum)")
    ax.plot([], [], ":", color="grey", label="n discrete rows, clamp at the held row ends")
    ax.axhline(1.0, color="grey", lw=0.8)
    ax.set(xscale="log", yscale="log", xlabel="span / thickness  L/h",
           ylabel="midspan sag / Euler-Bernoulli (clamped, lattice E)",
           title="Perfect lattice layer, small load")
    ax.legend(fontsize=7)
    summ = res["packing_summary"]
    x = [r["L_over_h"] for r in summ]
    for col, lab, m in [("ratio_t", "with the lattice E", "^"), ("ratio_t_layer", "with the layer's measured E", "v")]:
        bx.errorbar(x, [r[col]["mean"] for r in summ], yerr=[r[col]["sd"] for r in summ], fmt=m + "-",
                    capsize=3, label=f"sag / Timoshenko {lab}")
    bonded = lattice["bonded, 8 rows"]
    bx.plot([r["L_over_h"] for r in bonded], [r["ratio_t"] for r in bonded], "s:", color="C2",
            label="perfect lattice on the same bonded support (8 rows)")
    bx.axhline(1.0, color="grey", lw=0.8)
    bx.set(xscale="log", yscale="log", xlabel="span / thickness  L/h",
           ylabel="midspan sag / theory (clamped)",
           title=f"Deck packing (stage 1), mean ± sd over {res['packing_seeds']} packings")
    bx.legend(fontsize=7)
    from matplotlib.ticker import ScalarFormatter, NullFormatter
    for a in (ax, bx):
        for axis in (a.xaxis, a.yaxis):
            axis.set_major_formatter(ScalarFormatter())
            axis.set_minor_formatter(NullFormatter())
        a.set_xticks([2, 3, 5, 10, 20, 30])
        a.set_yticks([1, 1.5, 2, 3, 5, 8])
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def mean_sd(values):
    v = np.asarray(values, float)
    return dict(mean=float(v.mean()), sd=float(v.std(ddof=1)) if len(v) > 1 else 0.0, n=len(v))


def progress(t0, text):
    print(f"[beam {time.time() - t0:5.0f} s] {text}", file=sys.stderr, flush=True)


def lattice_series(res, spans_lh, t0):
    for support, n in [("clamped", 4), ("clamped", 8), ("bonded", 8)]:
        key = f"{support}, {n} rows"
        rows = []
        for lh in spans_lh:
            r = lattice_beam(n, max(2, round(lh * n * S_ROW)), support)
            r["ratio_row"] = r["sag"] / sag_lattice_theory(r["q"], r["L"], n, 0.5)
            rows.append(r)
            progress(t0, f"{key:16s} L/h {r['L_over_h']:6.2f}  sag/EB {r['ratio_eb']:.4f}  "
                     f"sag/Timoshenko {r['ratio_t']:.4f}  sag/row theory {r['ratio_row']:.4f}  "
                     f"({r['iterations']} FIRE it)")
        res["series"][key] = rows
        res["clamp_offset"][key] = fit_clamp_offset(rows, n)
    L = round(12 * 8 * S_ROW)
    ref = [r for r in res["series"]["clamped, 8 rows"] if r["L"] == L]
    if ref:
        res["linearity"] = dict(L=L, ratio_2g=lattice_beam(8, L, "clamped", 2.0)["sag"] / (2 * ref[0]["sag"]))
    res["layer_stiffness"] = {n: lattice_layer_stiffness(n) / (n * S_ROW * E_LAT) for n in (4, 8)}


LINEARITY_GAPS = (64, 128)           # where the packing's sag is also taken at 2 g and 4 g


def packing_linearity(restart, r):
    """(d(k g) - d(0)) / (k (d(g) - d(0))) for k = 2, 4: 1 if the weight's share is linear."""
    return {k: (_removal_drop(restart, r["L"], k * r["g"], r["g"], UNIT)[0] - r["prestress_drop"])
            / (k * r["sag"]) for k in (2, 4)}


def packing_series(res, work, seeds, gaps, t0):
    rows = []
    for seed in seeds:
        restart = stage1_packing(work, seed, W=400, H=8)
        eh = packing_layer_stiffness(restart)
        for gap in gaps:
            r = packing_beam(restart, gap, gravity_for(gap, 8.0, 8.0 / S_ROW), eh)
            r["seed"] = seed
            if gap in LINEARITY_GAPS:
                r["linearity"] = packing_linearity(restart, r)
            rows.append(r)
            progress(t0, f"packing seed {seed} gap {gap:4d}  L/h {r['L_over_h']:6.2f}  "
                     f"sag/Timoshenko {r['ratio_t']:.3f} (lattice E), {r['ratio_t_layer']:.3f} "
                     f"(E_layer {r['E_layer']:.2f})" + "".join(
                         f", linearity {k}g {v:.4f}" for k, v in r.get("linearity", {}).items()))
    res["series"]["packing (deck stage 1, W 400, H 8)"] = rows
    res["packing_seeds"] = len(seeds)
    res["packing_summary"] = [
        dict(L=gap, L_over_h=float(np.mean([r["L_over_h"] for r in rows if r["L"] == gap])),
             **{c: mean_sd([r[c] for r in rows if r["L"] == gap])
                for c in ("ratio_t", "ratio_t_layer", "E_layer", "prestress_drop", "sag")})
        for gap in gaps]


def markdown(res):
    md = [f"# Beam under self-weight ({res['started']}, LAMMPS {res['lammps_version']}, "
          f"{res['seconds']:.0f} s)\n\n"
          + (f"**{len(res['unconverged'])} relaxations stopped above their tolerance** (|F| / tolerance "
             f"up to {max(res['unconverged']):.3g})\n" if res["unconverged"] else
             "Every relaxation reached its tolerance.\n")]
    for key, rows in res["series"].items():
        md.append(f"\n## {key}\n\n")
        if key in res["clamp_offset"]:
            md.append(f"fitted clamp offset delta = {res['clamp_offset'][key]:.3f} a per end "
                      "(ratio_fit: sag / discrete-row Timoshenko over L + 2 delta; "
                      "ratio_row: the same with delta = a/2)\n\n")
            md.append(table(rows, extra=("ratio_row", "ratio_fit")))
        else:
            md.append(table(rows, extra=("seed", "prestress_drop", "h_mass", "bonds_per_soil",
                                         "E_layer", "ratio_t_layer", "broken_relax", "breaks_match")))
    md.append("\n## packing, mean ± sd over packings\n\n| L | L/h | sag/Timoshenko (lattice E) | "
              "sag/Timoshenko (layer E) | E_layer |\n|---|---|---|---|---|\n")
    for r in res["packing_summary"]:
        md.append(f"| {r['L']} | {r['L_over_h']:.2f} | " + " | ".join(
            f"{r[c]['mean']:.3f} ± {r[c]['sd']:.3f}" for c in ("ratio_t", "ratio_t_layer", "E_layer"))
            + " |\n")
    if res.get("linearity"):
        md.append(f"\nlinearity (clamped, 8 rows, L = {res['linearity']['L']}): sag(2g) / (2 sag(g)) = "
                  f"{res['linearity']['ratio_2g']:.8f}\n")
    lin = [r for r in res["series"]["packing (deck stage 1, W 400, H 8)"] if "linearity" in r]
    if lin:
        md.append("\npacking linearity, (d(kg) - d(0)) / (k (d(g) - d(0))): " + "; ".join(
            f"seed {r['seed']} L = {r['L']}: " + ", ".join(f"k = {k} {v:.4f}" for k, v in r["linearity"].items())
            for r in lin) + "\n")
    md.append("\nlattice layers, E h / (E_lattice n s): " + ", ".join(
        f"{n} rows {v:.8f}" for n, v in res["layer_stiffness"].items()) + "\n")
    return "".join(md)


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


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer spans, one packing")
    ap.add_argument("--out", default=str(REPO / "build" / "beam"))
    args = ap.parse_args()
    out = Path(args.out).resolve()
    (out / "work").mkdir(parents=True, exist_ok=True)
    res = dict(series={}, clamp_offset={},
               started=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    t0 = time.time()
    lattice_series(res, [3, 8, 20] if args.quick else [2, 3, 5, 8, 12, 20, 30], t0)
    packing_series(res, out / "work", [1] if args.quick else [1, 2, 3],
                   [32, 96] if args.quick else [24, 32, 48, 64, 96, 128, 160], t0)
    res["seconds"] = time.time() - t0
    res["unconverged"] = list(UNCONVERGED)
    print(write_results(res, out / "beam", markdown, plot))
    return report_check(out, "beam", *expected(res))


def expected(res):
    """What every run must show (benchlib.report_check): each relaxation converged; the
    lattice broke nothing, a packing at most one bond per 100 particles; the lattice sags
    within 25 % of the fitted clamped-Timoshenko line (docs/beam.md: within 2 % beyond the
    shortest spans, 15 % at the bonded L/h = 3); the packing's sag is 0.3-3 times clamped
    Timoshenko with the layer's own modulus (docs/beam.md: 0.89-1.83), whose E is positive
    and at most the lattice's."""
    failed = [f"relaxation did not converge: {u}" for u in res["unconverged"]]
    values = {}
    for name, rows in res["series"].items():
        for r in rows:
            tag = f"{name}, L {r['L']}"
            # the perfect lattice breaks nothing; a packing's bonds born near b may break
            packing = "nsoil" in r
            values[f"{tag}: broken bonds per particle"] = (
                r["broken"] / (r["nsoil"] if packing else r["natoms"]), 0, 0.01 if packing else 0)
            if r.get("ratio_fit") is not None:
                values[f"{tag}: sag / fit"] = (r["ratio_fit"], 0.75, 1.25)
            if r.get("ratio_t_layer") is not None:
                values[f"{tag}: sag / Timoshenko (layer E)"] = (r["ratio_t_layer"], 0.3, 3.0)
                values[f"{tag}: layer E"] = (r["E_layer"], 1e-3, 83.2)   # at most the lattice's
            if r.get("breaks_match") is False:
                failed.append(f"{tag}: breaks in the relaxation and the opening disagree")
    return values, failed


if __name__ == "__main__":
    sys.exit(main())
