#!/usr/bin/env python3
"""Validation of lj/break against lattice theory, and numerical stability stress tests.

    scripts/with-lammps debian  python studies/validate.py [--quick] [--out DIR]
    scripts/with-lammps current python studies/validate.py [--quick] [--out DIR]

Writes DIR/validation-<lammps version>.{json,md} and PNG plots (default DIR =
build/validation). Sections: lattice elasticity (C11, C12, C66, E, nu, K,
wave speeds), ideal strength, energy drift against dt, largest stable dt, hostile runs.

Every LAMMPS run that may fail (stability, hostile runs) runs in a child process
(``--job JSON``) so that a LAMMPS error (Debian's 2021 library has no exceptions and
exits) is caught and reported with its message.

Theory (2D triangular lattice, spacing a, nearest-neighbour bonds of stiffness
C = Pi''(a) = 72 D/a^2, area per atom A0 = sqrt(3)/2 a^2):
    C11 = C22 = 3 sqrt(3)/4 C,  C12 = C66 = sqrt(3)/4 C,
    K = (C11 + C12)/2 = sqrt(3)/2 C,  E = (C11^2 - C12^2)/C11 = 2C/sqrt(3),  nu = C12/C11 = 1/3,
    c_L = sqrt(C11 A0/m) = a sqrt(9C/8m),  c_T = sqrt(C66 A0/m) = a sqrt(3C/8m).
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

from ljbreak.lab.common import new_lmp, report_check, run_deck
from ljbreak.lab.lattice import ideal_strength_theory
from ljbreak.logio import log_text, parse_log
from ljbreak.potential import bond_force as force
from ljbreak.record import read_record

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
SQ3 = math.sqrt(3.0)


# ----------------------------------------------------------------------------- theory
def Pi2(r, D=1.0, a=1.0):
    s = a / r
    return D / a ** 2 * (156 * s ** 14 - 84 * s ** 8)


def stiffness(D=1.0, a=1.0):
    return 72.0 * D / a ** 2


def T0(D=1.0, a=1.0, m=1.0):
    return 2 * math.pi * math.sqrt(m / stiffness(D, a))


def theory_elastic(D=1.0, a=1.0, m=1.0):
    C = stiffness(D, a)
    return dict(C=C, C11=3 * SQ3 / 4 * C, C12=SQ3 / 4 * C, C66=SQ3 / 4 * C,
                E=2 * C / SQ3, nu=1.0 / 3.0, K=SQ3 / 2 * C,
                cL=a * math.sqrt(9 * C / (8 * m)), cT=a * math.sqrt(3 * C / (8 * m)))


NEIGH = [(math.cos(t), math.sin(t)) for t in np.arange(6) * math.pi / 3]


def omega_lattice(k, pol, D=1.0, a=1.0, m=1.0):
    """Exact lattice dispersion for k along x (the bond direction): pol 'L' or 'T'."""
    C = stiffness(D, a)
    if pol == "L":
        return math.sqrt(C / m * (2 * (1 - math.cos(k * a)) + (1 - math.cos(k * a / 2))))
    return math.sqrt(C / m * 3 * (1 - math.cos(k * a / 2)))


def omega_max(r0=1.0, D=1.0, a=1.0, m=1.0, ngrid=121):
    """Highest phonon frequency of a triangular lattice of spacing r0 (bonds at r0 carry
    the pair stiffness Pi''(r0) along and -f(r0)/r0 across the bond), over the zone."""
    kpar, kperp = Pi2(r0, D, a), -force(r0, D, a) / r0
    best = 0.0
    b1 = np.array([2 * math.pi / r0, -2 * math.pi / (SQ3 * r0)])
    b2 = np.array([0.0, 4 * math.pi / (SQ3 * r0)])
    for u in np.linspace(0, 1, ngrid):
        for v in np.linspace(0, 1, ngrid):
            k = u * b1 + v * b2
            Dm = np.zeros((2, 2))
            for nx, ny in NEIGH:
                n = np.array([nx, ny])
                K = kpar * np.outer(n, n) + kperp * (np.eye(2) - np.outer(n, n))
                Dm += K * (1 - math.cos(r0 * (k @ n)))
            best = max(best, np.linalg.eigvalsh(Dm / m).max())
    return math.sqrt(best)


def dt_bound(D=1.0, a=1.0, m=1.0):
    """Velocity-Verlet bound 2/omega_max, omega_max = sqrt(6 C/m) (the M point)."""
    return 2.0 / math.sqrt(6 * stiffness(D, a) / m)


def check_dt(dt, D=1.0, a=1.0, m=1.0):
    """The script's dt diagnosis (as the soil-layer deck does): None, or a warning."""
    bound = dt_bound(D, a, m)
    if dt >= bound:
        return f"WARNING: dt = {dt:.4g} >= velocity-Verlet bound 2/omega_max = {bound:.4g} (D={D}, a={a}, m={m}): unstable"
    if dt > 0.1 * bound:
        return f"WARNING: dt = {dt:.4g} > 0.1 of the bound {bound:.4g}: energies drift"
    return None


# ----------------------------------------------------------------------------- LAMMPS
def setup_lattice(lmp, nx, ny, D=1.0, a=1.0, m=1.0, triclinic=False, skin=0.3):
    rho = 2.0 / (SQ3 * a * a)
    for c in ["units lj", "dimension 2", "boundary p p p", "atom_style atomic",
              "atom_modify map array", f"lattice hex {rho!r}",
              f"region box {'prism' if triclinic else 'block'} 0 {nx} 0 {ny} -0.5 0.5"
              + (" 0 0 0" if triclinic else ""),
              "create_box 1 box", "create_atoms 1 box", f"mass 1 {m!r}",
              "pair_style lj/break", f"pair_coeff 1 1 {D!r} {a!r}",
              f"neighbor {skin} bin", "neigh_modify every 1 delay 0 check yes",
              "compute net all pair lj/break",
              "thermo_style custom step ke pe pxx pyy pxy c_net[1] c_net[2] c_net[3]",
              "thermo_modify norm no"]:
        lmp.command(c)


def stress(lmp):
    lmp.command("run 0")
    p = lmp.extract_compute("thermo_press", 0, 1)
    return -p[0], -p[1], -p[3]          # sigma = -P (T = 0: pure virial), force/length


def thermo(lmp, name):
    return lmp.get_thermo(name)


def strained(nx, ny, exx=0.0, eyy=0.0, gxy=0.0, D=1.0, a=1.0):
    """sigma_xx, sigma_yy, sigma_xy, PE per reference area after an affine strain."""
    lmp = new_lmp()
    setup_lattice(lmp, nx, ny, D, a, triclinic=gxy != 0.0)
    lmp.command("run 0")
    lx, ly = [lmp.extract_box()[1][i] - lmp.extract_box()[0][i] for i in (0, 1)]
    area0 = lx * ly
    if exx or eyy:
        lmp.command(f"change_box all x scale {1 + exx!r} y scale {1 + eyy!r} remap units box")
    if gxy:
        lmp.command(f"change_box all xy final {gxy * ly!r} remap units box")
    s = stress(lmp)
    pe = thermo(lmp, "pe")
    broken = lmp.extract_compute("net", 0, 1)[1]
    lmp.close()
    return s + (pe / area0, broken)


# ----------------------------------------------------------------------------- 1. elasticity
def elasticity(quick):
    th = theory_elastic()
    res = {"theory": th, "amplitude": [], "size": []}
    amps = [1e-4, 1e-3, 1e-2] if quick else [1e-4, 3e-4, 1e-3, 3e-3, 1e-2]
    nx, ny = 6, 4
    W0 = strained(nx, ny)[3]
    for e in amps:
        p = strained(nx, ny, exx=e)
        mneg = strained(nx, ny, exx=-e)
        bi = strained(nx, ny, exx=e, eyy=e)
        bineg = strained(nx, ny, exx=-e, eyy=-e)
        sh = strained(nx, ny, gxy=e)
        row = dict(eps=e,
                   C11_oneside=p[0] / e, C12_oneside=p[1] / e,
                   C11=(p[0] - mneg[0]) / (2 * e), C12=(p[1] - mneg[1]) / (2 * e),
                   C11_energy=(p[3] + mneg[3] - 2 * W0) / e ** 2,
                   K=(bi[0] - bineg[0]) / (4 * e), K_oneside=bi[0] / (2 * e),
                   K_energy=(bi[3] + bineg[3] - 2 * W0) / (4 * e ** 2),
                   C66=sh[2] / e)
        row["E"] = (row["C11"] ** 2 - row["C12"] ** 2) / row["C11"]
        row["nu"] = row["C12"] / row["C11"]
        row["E_oneside"] = (row["C11_oneside"] ** 2 - row["C12_oneside"] ** 2) / row["C11_oneside"]
        row["nu_oneside"] = row["C12_oneside"] / row["C11_oneside"]
        row["relerr"] = {k: row[k] / th[k.split("_")[0]] - 1 for k in
                         ["C11", "C12", "C11_oneside", "C11_energy", "K", "K_oneside", "K_energy",
                          "C66", "E", "nu", "E_oneside", "nu_oneside"]}
        res["amplitude"].append(row)
    e = 1e-3
    for n in ([(3, 2), (12, 8)] if quick else [(3, 2), (6, 4), (12, 8), (24, 16)]):
        p, q = strained(*n, exx=e), strained(*n, exx=-e)
        c11 = (p[0] - q[0]) / (2 * e)
        res["size"].append(dict(nx=n[0], ny=n[1], atoms=2 * n[0] * n[1], C11=c11,
                                relerr=c11 / th["C11"] - 1))
    res["uniaxial_stress"] = uniaxial_stress(quick)
    return res


def uniaxial_stress(quick):
    """Direct tension test: strain x by eps, relax y to zero stress (fix box/relax y 0 +
    minimize); E = sigma_xx/eps, nu = -eps_y/eps (central differences over +-eps)."""
    th = theory_elastic()
    out = []
    for e in ([1e-3] if quick else [1e-4, 1e-3, 1e-2]):
        got = {}
        for sgn in (1, -1):
            lmp = new_lmp()
            setup_lattice(lmp, 6, 4)
            lmp.command("run 0")
            ly0 = lmp.extract_box()[1][1] - lmp.extract_box()[0][1]
            lmp.command(f"change_box all x scale {1 + sgn * e!r} remap units box")
            lmp.command("fix rel all box/relax y 0.0 vmax 1e-4 nreset 1")
            lmp.command("min_modify line quadratic")
            lmp.command("minimize 0 1e-13 20000 200000")
            lmp.command("unfix rel")
            sx, sy, _ = stress(lmp)
            ly = lmp.extract_box()[1][1] - lmp.extract_box()[0][1]
            got[sgn] = (sx, ly / ly0 - 1, sy)
            lmp.close()
        E = (got[1][0] - got[-1][0]) / (2 * e)
        nu = -(got[1][1] - got[-1][1]) / (2 * e)
        out.append(dict(eps=e, E=E, nu=nu, residual_syy=max(abs(got[1][2]), abs(got[-1][2])),
                        relerr_E=E / th["E"] - 1, relerr_nu=nu / th["nu"] - 1))
    return out


# ----------------------------------------------------------------------------- waves
def wave_period(ncells, pol, amp=1e-4, periods=2.0, ny=2):
    """Standing wave u = amp sin(2 pi x/L) (pol L: along x, T: along y) in a periodic strip
    of ncells x ny hex cells (L = ncells a); returns omega from zero crossings of the
    mode amplitude Q(t) = sum u sin(kx)."""
    th = theory_elastic()
    L = float(ncells)
    k = 2 * math.pi / L
    c = th["cL"] if pol == "L" else th["cT"]
    Tp = L / c
    dt = T0() / 100
    nsteps = int(periods * Tp / dt) + 1
    tmp = tempfile.mkdtemp(prefix="ljb-wave-")
    lmp = new_lmp()
    setup_lattice(lmp, ncells, ny)
    lmp.command("fix x0 all store/state 0 x")
    lmp.command("compute d all displace/atom")
    lmp.command(f"variable dx atom {amp!r}*sin({k!r}*x)")
    lmp.command(f"displace_atoms all move {'v_dx 0 0' if pol == 'L' else '0 v_dx 0'} units box")
    lmp.command(f"variable q atom c_d[{1 if pol == 'L' else 2}]*sin({k!r}*f_x0)")
    lmp.command("compute q all reduce sum v_q")
    lmp.command("fix nve all nve")
    lmp.command(f"timestep {dt!r}")
    lmp.command(f"fix out all ave/time 1 1 1 c_q file {tmp}/q.txt")
    lmp.command(f"run {nsteps}")
    lmp.close()
    q = np.loadtxt(os.path.join(tmp, "q.txt"))
    t, Q = q[:, 0] * dt, q[:, 1]
    # Q(t) = Q0 cos(omega t): displacements are relative to the perfect lattice
    idx = np.where(np.sign(Q[:-1]) != np.sign(Q[1:]))[0]
    zc = [t[i] + (t[i + 1] - t[i]) * Q[i] / (Q[i] - Q[i + 1]) for i in idx]
    if len(zc) >= 2:
        half = np.diff(zc).mean()
        omega = math.pi / half
    else:
        omega = float("nan")
    return dict(ncells=ncells, pol=pol, wavelength=L, ka=k, omega=omega,
                c=omega / k, c_theory=c, relerr=omega / k / c - 1,
                omega_lattice=omega_lattice(k, pol),
                relerr_vs_lattice=omega / omega_lattice(k, pol) - 1)


def waves(quick):
    ns = [8, 16, 32] if quick else [4, 8, 16, 32, 64, 128]
    return [wave_period(n, p) for p in ("L", "T") for n in ns]


# ----------------------------------------------------------------------------- 2. ideal strength
def ideal_strength(quick):
    out = {}
    for d in ("x", "y"):
        th, sigma = ideal_strength_theory(d)
        idx = 0 if d == "x" else 1
        kw = (lambda e: dict(exx=e)) if d == "x" else (lambda e: dict(eyy=e))
        scan = []
        for e in np.arange(0.0, th["eps_fail"] + 0.02, 0.005 if quick else 0.0025):
            s = strained(6, 4, **kw(float(e)))
            scan.append((float(e), s[idx], s[4], sigma(float(e))))
        lo, hi = 0.0, th["eps_fail"] + 0.02
        for _ in range(18 if quick else 30):
            mid = 0.5 * (lo + hi)
            if strained(6, 4, **kw(mid))[4] > 0:
                hi = mid
            else:
                lo = mid
        s_lo = strained(6, 4, **kw(lo))
        intact = [r for r in scan if r[2] == 0]
        peak = max(intact, key=lambda r: r[1])
        out[d] = dict(theory=th, eps_fail=lo, relerr_eps_fail=lo / th["eps_fail"] - 1,
                      sigma_at_fail=s_lo[idx], relerr_sigma_at_fail=s_lo[idx] / th["sigma_at_fail"] - 1,
                      sigma_peak_scan=peak[1], eps_peak_scan=peak[0],
                      sigma_after_fail=strained(6, 4, **kw(hi))[idx],
                      scan=scan)
    return out


# ----------------------------------------------------------------------------- child jobs
_JOB_WARN = [None]


def job_md(spec):
    """A lattice MD run in NVE; spec keys: nx ny D a m dt_T0 kT ncycles compress
    overlap (distance of atom 1's neighbour in a), sample (points per T0), gravity."""
    nx, ny = spec.get("nx", 10), spec.get("ny", 6)
    D, a, m = spec.get("D", 1.0), spec.get("a", 1.0), spec.get("m", 1.0)
    t0 = T0(D, a, m)
    dt = spec["dt_T0"] * t0
    warn = check_dt(dt, D, a, m)
    if spec.get("overlap"):
        # the closest pair sets the bound: two masses m on a spring Pi''(r): omega^2 = 2 Pi''/m
        r = spec["overlap"] * a
        bnd = 2.0 / math.sqrt(2 * Pi2(r, D, a) / m)
        if dt >= bnd:
            warn = (f"WARNING: overlap r = {r:g}: dt = {dt:.4g} >= 2/omega of the closest pair "
                    f"= {bnd:.3g}: unstable")
    if warn:
        print("JOBWARN " + warn, flush=True)
    _JOB_WARN[0] = warn
    log = spec.get("log", "none")
    lmp = new_lmp(log)
    setup_lattice(lmp, nx, ny, D, a, m)
    if spec.get("compress"):
        f = 1 - spec["compress"]
        lmp.command(f"change_box all x scale {f!r} y scale {f!r} remap units box")
    if spec.get("overlap"):
        # move atom 2 (the +x neighbour of atom 1) to overlap atom 1 at distance overlap*a
        # (atom 1 sits at the origin; atom 2, moved from its site, leaves a vacancy)
        lmp.command(f"set atom 2 x {spec['overlap'] * a!r} y 0.0")
    if spec.get("kT", 0) > 0:
        lmp.command(f"velocity all create {spec['kT']!r} {spec.get('seed', 4928459)} mom yes dist gaussian")
    lmp.command("fix nve all nve")
    lmp.command(f"timestep {dt!r}")
    lmp.command("thermo 0")
    lmp.command("run 0")
    n = lmp.get_natoms()
    E0 = thermo(lmp, "ke") + thermo(lmp, "pe") - lmp.extract_compute("net", 0, 1)[2]
    ke0 = thermo(lmp, "ke")
    per = max(1, int(round(1.0 / spec["dt_T0"] / spec.get("sample", 4))))
    ncyc = spec.get("ncycles", 20)
    nchunks = int(math.ceil(ncyc * t0 / dt / per))
    ts, es, nb = [0.0], [E0], [0.0]
    nan = False
    t_start = time.time()
    for i in range(nchunks):
        lmp.command(f"run {per} pre no post no")
        ke, pe = thermo(lmp, "ke"), thermo(lmp, "pe")
        net = lmp.extract_compute("net", 0, 1)
        E = ke + pe - net[2]
        ts.append((i + 1) * per * dt / t0)
        es.append(E)
        nb.append(net[1])
        if not math.isfinite(E):
            nan = True
            break
        if spec.get("stop_factor") and abs(E - E0) > spec["stop_factor"] * max(abs(ke0), 1e-300) * 10:
            break
    wall = time.time() - t_start
    lmp.close()
    es = np.array(es)
    dev = np.abs(es - E0)
    ts = np.array(ts)
    slope = float(np.polyfit(ts, es, 1)[0]) if len(ts) > 2 and np.all(np.isfinite(es)) else float("nan")
    return dict(spec=spec, dt=dt, T0=t0, warning=warn, natoms=n, E0=E0, ke0=ke0,
                max_dev=float(dev.max()) if np.all(np.isfinite(dev)) else float("inf"),
                final_dev=float(es[-1] - E0), drift_per_T0=slope,
                broken=float(nb[-1]), nan=nan, t_end_T0=float(ts[-1]), wall=wall,
                steps=int(len(ts) - 1) * per, finished=True, error=None,
                series=[ts.tolist()[:: max(1, len(ts) // 200)], es.tolist()[:: max(1, len(ts) // 200)]])


def run_child(spec, timeout=600):
    """Run job_md(spec) in a child process; catch LAMMPS errors and crashes."""
    log = tempfile.mktemp(prefix="ljb-job-", suffix=".log")
    spec = dict(spec, log=log)
    t = time.time()
    try:
        p = subprocess.run([sys.executable, os.path.abspath(__file__), "--job", json.dumps(spec)],
                           capture_output=True, text=True, timeout=timeout)
        out, rc = p.stdout, p.returncode
        err = p.stderr
    except subprocess.TimeoutExpired:
        return dict(spec=spec, finished=False, error="timeout", rc=None, wall=time.time() - t)
    res = None
    early_warn = None
    for line in out.splitlines():
        if line.startswith("JOBWARN "):
            early_warn = line[len("JOBWARN "):]
        if line.startswith("JOBRESULT "):
            res = json.loads(line[len("JOBRESULT "):])
    if res is None:
        msg = None
        text = log_text(log) + "\n" + err + "\n" + out
        for line in text.splitlines():
            if "ERROR" in line or "Exception" in line:
                msg = line.strip()
                break
        res = dict(spec=spec, finished=False, error=msg or f"child exit {rc}", rc=rc,
                   warning=early_warn)
    res["wall_total"] = time.time() - t
    if os.path.exists(log):
        os.unlink(log)
    return res


# ----------------------------------------------------------------------------- 3. energy drift
def energy_drift(quick):
    dts = [0.005, 0.01, 0.02, 0.05, 0.1] if quick else [0.005, 0.01, 0.02, 0.035, 0.05, 0.07, 0.1]
    out = {"intact": [], "fracturing": []}
    for dtt in dts:
        r = run_child(dict(nx=10, ny=6, kT=0.01, dt_T0=dtt, ncycles=20 if quick else 50, sample=4))
        out["intact"].append(r)
        r = run_child(dict(nx=10, ny=6, kT=0.4, dt_T0=dtt, ncycles=10 if quick else 20, sample=4))
        out["fracturing"].append(r)
    for k in ("intact", "fracturing"):
        x = np.log([r["spec"]["dt_T0"] for r in out[k] if r.get("finished")])
        y1 = np.log([r["max_dev"] / r["natoms"] for r in out[k] if r.get("finished")])
        y2 = np.log([abs(r["final_dev"]) / r["natoms"] / r["t_end_T0"] + 1e-300
                     for r in out[k] if r.get("finished")])
        out[k + "_slope_maxdev"] = float(np.polyfit(x, y1, 1)[0])
        out[k + "_slope_drift"] = float(np.polyfit(x, y2, 1)[0])
    return out


# ----------------------------------------------------------------------------- 4. stability
def stable(spec, tol):
    r = run_child(spec)
    ok = (r.get("finished") and not r.get("nan") and r["max_dev"] <= tol * max(r["ke0"], 1e-300)
          and r.get("broken", 0) == 0)
    return bool(ok), r


def bisect_dt(base, tol, lo=0.05, hi=0.3, iters=8):
    hist = []
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        ok, r = stable(dict(base, dt_T0=mid), tol)
        hist.append(dict(dt_T0=mid, stable=ok, max_dev_over_ke0=r.get("max_dev", float("inf")) / max(r.get("ke0", 1), 1e-300),
                         broken=r.get("broken"), error=r.get("error"), nan=r.get("nan")))
        if ok:
            lo = mid
        else:
            hi = mid
    return dict(dt_T0_stable=lo, dt_T0_unstable=hi, history=hist)


def stability(quick):
    t0 = T0()
    out = {}
    ncyc = 50 if quick else 200
    base = dict(nx=10, ny=6, kT=1e-4, ncycles=ncyc, sample=2, stop_factor=10)
    it = 6 if quick else 9
    om = omega_max(1.0, ngrid=61)
    out["lattice"] = dict(theory_dt_T0=2 / om / t0, omega_max=om,
                          omega_max_formula=math.sqrt(6 * stiffness()),
                          blowup=bisect_dt(base, 10.0, iters=it),
                          energy1pc=bisect_dt(base, 0.01, lo=0.002, hi=0.2, iters=it))
    if not quick:
        for kT in (1e-6, 1e-2):
            out[f"lattice_kT{kT:g}"] = dict(theory_dt_T0=2 / om / t0, omega_max=om,
                                            blowup=bisect_dt(dict(base, kT=kT), 10.0, iters=it),
                                            energy1pc=bisect_dt(dict(base, kT=kT), 0.01, lo=0.002, hi=0.2, iters=it))
    omc = omega_max(0.97, ngrid=61)
    basec = dict(base, compress=0.03)
    out["compressed3pc"] = dict(theory_dt_T0=2 / omc / t0, omega_max=omc,
                                blowup=bisect_dt(basec, 10.0, iters=it),
                                energy1pc=bisect_dt(basec, 0.01, lo=0.002, hi=0.2, iters=it))
    return out


def soil_stage1(dt, stack_factor=None):
    """One stage-1 run of inputs/soil_layer.in, size small, in a child lmp process."""
    tmp = tempfile.mkdtemp(prefix="ljb-soil-")
    t = time.time()
    deck = dict(size="small", stage=1, dt=repr(dt), outdir=tmp + "/o", cache=tmp + "/c")
    if stack_factor is not None:
        deck["stack_factor"] = repr(stack_factor)
    rc = run_deck(deck, tmp + "/log.lammps", timeout=300).rc
    log = log_text(tmp + "/log.lammps") + log_text(tmp + "/o/log.lammps")
    parsed = parse_log(log)
    msgs = [line.strip() for line in log.splitlines() if line.strip() in parsed.warnings + parsed.errors]
    nan = any(not np.isfinite(block.data).all() for block in parsed.blocks)
    summ = [e for e in read_record(tmp + "/o").events if e["event"] in ("stage1", "rest")]
    return dict(dt=dt, dt_T0=dt / T0(), stack_factor=stack_factor if stack_factor is not None else 10,
                rc=rc, ok=rc == 0 and not nan, wall=time.time() - t, messages=msgs[:6],
                nan_in_log=nan, summary=summ[:4])


def soil_deck(quick):
    """Stage 1 of inputs/soil_layer.in at size small against dt (the deck checks dt), the
    largest dt that completes stage 1 (bisection), and large stacking factors."""
    dts = [0.005, 0.02, 0.05, 0.1] if quick else [0.005, 0.01, 0.02, 0.03, 0.05, 0.07, 0.09, 0.0962, 0.1]
    scan = [soil_stage1(dt) for dt in dts]
    ok = [r["dt"] for r in scan if r["ok"]]
    bad = [r["dt"] for r in scan if not r["ok"] and r["dt"] > max(ok)]
    lo, hi = max(ok), min(bad)
    hist = []
    for _ in range(2 if quick else 5):
        mid = 0.5 * (lo + hi)
        r = soil_stage1(mid)
        hist.append(r)
        if r["ok"]:
            lo = mid
        else:
            hi = mid
    stack = [soil_stage1(0.005, sf) for sf in ((100,) if quick else (30, 100, 300, 1000))]
    return dict(scan=scan, largest_dt=lo, smallest_failing_dt=hi, bisection=hist, stacking=stack)


# ----------------------------------------------------------------------------- hostile runs
def hostile(quick):
    bound = dt_bound() / T0()
    cases = [
        ("stiff D=100, dt=0.005 (dt/T0=0.0675)", dict(nx=10, ny=6, D=100.0, kT=0.01, dt_T0=0.005 / T0(100.0), ncycles=50)),
        ("stiff D=100, dt=0.02 (beyond bound)", dict(nx=10, ny=6, D=100.0, kT=0.01, dt_T0=0.02 / T0(100.0), ncycles=50)),
        ("weak D=0.01, dt=0.005, kT=1e-4", dict(nx=10, ny=6, D=0.01, kT=1e-4, dt_T0=0.005 / T0(0.01), ncycles=5)),
        ("weak D=0.01, dt=0.005, kT=0.01 (melts)", dict(nx=10, ny=6, D=0.01, kT=0.01, dt_T0=0.005 / T0(0.01), ncycles=5)),
        ("overlap 0.5a, dt=0.005", dict(nx=10, ny=6, overlap=0.5, dt_T0=0.005 / T0(), ncycles=20)),
        ("overlap 0.5a, dt=0.0005", dict(nx=10, ny=6, overlap=0.5, dt_T0=0.0005 / T0(), ncycles=20, sample=1)),
        ("overlap 0.5a, dt=0.0001", dict(nx=10, ny=6, overlap=0.5, dt_T0=0.0001 / T0(), ncycles=20, sample=0.2)),
        ("exploding dt = 3x bound", dict(nx=10, ny=6, kT=1e-4, dt_T0=3 * bound, ncycles=50)),
        ("exploding dt = 10x bound", dict(nx=10, ny=6, kT=1e-4, dt_T0=10 * bound, ncycles=50)),
    ]
    long_steps = 100000 if quick else 1000000
    cases.append((f"long run {long_steps} steps, 100 atoms, dt=0.05 T0",
                  dict(nx=10, ny=5, kT=0.01, dt_T0=0.05, ncycles=long_steps * 0.05, sample=0.01)))
    out = []
    for name, spec in cases:
        r = run_child(spec, timeout=900)
        r.pop("series", None)
        out.append(dict(name=name, **{k: r.get(k) for k in
                                      ("finished", "error", "warning", "nan", "max_dev", "final_dev",
                                       "ke0", "natoms", "broken", "steps", "wall_total", "drift_per_T0",
                                       "t_end_T0")}))
    return out


# ----------------------------------------------------------------------------- output
def plots(res, out, tag):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    files = []

    def save(fig, name):
        fig.tight_layout()
        f = os.path.join(out, f"validation_{name}-{tag}.png")
        fig.savefig(f, dpi=80)
        files.append(f)
        plt.close(fig)

    el = res.get("elasticity")
    if el:
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
        e = [r["eps"] for r in el["amplitude"]]
        for k in ("C11_oneside", "C11", "C11_energy", "K_oneside", "K", "E", "nu"):
            ax[0].loglog(e, [abs(r["relerr"][k]) + 1e-17 for r in el["amplitude"]], "o-", label=k)
        ax[0].set_xlabel("strain amplitude"); ax[0].set_ylabel("|relative error|")
        ax[0].legend(fontsize=7); ax[0].set_title("elastic constants")
        w = res.get("waves", [])
        for pol in ("L", "T"):
            rr = [r for r in w if r["pol"] == pol]
            ax[1].loglog([r["wavelength"] for r in rr], [abs(r["relerr"]) for r in rr], "o-", label=f"c_{pol} vs continuum")
            ax[1].loglog([r["wavelength"] for r in rr], [abs(r["relerr_vs_lattice"]) + 1e-17 for r in rr], "s--", label=f"omega_{pol} vs lattice dispersion")
        ax[1].set_xlabel("wavelength / a"); ax[1].legend(fontsize=7); ax[1].set_title("wave speeds")
        save(fig, "elastic")
    st = res.get("strength")
    if st:
        fig, ax = plt.subplots(figsize=(5, 3.5))
        for d in ("x", "y"):
            sc = np.array(st[d]["scan"])
            ax.plot(sc[:, 0], sc[:, 1], "o", ms=3, label=f"LAMMPS, strain {d}")
            ax.plot(sc[:, 0], sc[:, 3], "-", label=f"theory {d} (intact)")
        ax.set_xlabel("uniaxial strain"); ax.set_ylabel("stress sigma (force/length)"); ax.legend(fontsize=7)
        save(fig, "strength")
    en = res.get("energy")
    if en:
        fig, ax = plt.subplots(figsize=(5, 3.5))
        for k in ("intact", "fracturing"):
            rr = [r for r in en[k] if r.get("finished")]
            x = [r["spec"]["dt_T0"] for r in rr]
            ax.loglog(x, [r["max_dev"] / r["natoms"] for r in rr], "o-",
                      label=f"{k}: max|dE'|/N (slope {en[k + '_slope_maxdev']:.2f})")
            ax.loglog(x, [abs(r["final_dev"]) / r["natoms"] / r["t_end_T0"] + 1e-17 for r in rr], "s--",
                      label=f"{k}: |drift|/N per T0 (slope {en[k + '_slope_drift']:.2f})")
        ax.set_xlabel("dt / T0"); ax.set_ylabel("energy error per atom (D)"); ax.legend(fontsize=6)
        save(fig, "energy")
    return files


def fmt(x, p=4):
    if x is None:
        return "-"
    if isinstance(x, float):
        return f"{x:.{p}g}"
    return str(x)


def markdown_elasticity(el):
    """The elastic constants against theory, by strain amplitude and size."""
    th = el["theory"]
    L = ["## Elastic constants (affine strain, T = 0, periodic 6x4 cells)", "",
          "| strain | C11 (central) | rel.err | C11 one-sided | rel.err | C11 energy | rel.err | C12 | rel.err | C66 | rel.err | K | rel.err | E | rel.err | nu | rel.err |",
          "|---" * 17 + "|"]
    for r in el["amplitude"]:
        e = r["relerr"]
        L.append(f"| {r['eps']:g} | {r['C11']:.8g} | {e['C11']:.2e} | {r['C11_oneside']:.8g} | {e['C11_oneside']:.2e} | "
                 f"{r['C11_energy']:.8g} | {e['C11_energy']:.2e} | {r['C12']:.8g} | {e['C12']:.2e} | {r['C66']:.8g} | {e['C66']:.2e} | "
                 f"{r['K']:.8g} | {e['K']:.2e} | {r['E']:.8g} | {e['E']:.2e} | {r['nu']:.8g} | {e['nu']:.2e} |")
    L += ["", f"Theory: C11 = {th['C11']:.8g}, C12 = C66 = {th['C12']:.8g}, K = {th['K']:.8g}, E = {th['E']:.8g}, nu = 1/3.", "",
          "Size (strain 1e-3, central): " + ", ".join(f"{r['atoms']} atoms: {r['relerr']:.2e}" for r in el["size"]), "",
          "Uniaxial stress (box/relax y 0 + minimize, central): " +
          "; ".join(f"eps {r['eps']:g}: E = {r['E']:.8g} ({r['relerr_E']:.2e}), nu = {r['nu']:.8g} ({r['relerr_nu']:.2e}), |sigma_yy| left {r['residual_syy']:.1e}"
                    for r in el["uniaxial_stress"]), ""]
    return L


def markdown_waves(section):
    """The wave speeds against the continuum and the lattice's dispersion."""
    L = ["## Wave speeds (standing wave, periodic strip, NVE dt = T0/100, amplitude 1e-4 a)", "",
          "| pol | wavelength/a | c measured | c theory | rel.err vs continuum | rel.err vs lattice dispersion |", "|---|---|---|---|---|---|"]
    for r in section:
        L.append(f"| {r['pol']} | {r['wavelength']:g} | {r['c']:.6g} | {r['c_theory']:.6g} | {r['relerr']:.2e} | {r['relerr_vs_lattice']:.2e} |")
    return L + [""]


def section(title, header, rows):
    """A markdown section: its title, a table of ``rows`` under ``header``, a blank line."""
    return [f"## {title}", "", header, "|" + "---|" * (header.count("|") - 1), *rows, ""]


def markdown_strength(st):
    """The ideal strength along x and y against theory."""
    rows = []
    for d in ("x", "y"):
        s, t = st[d], st[d]["theory"]
        rows.append(f"| {d} | {t['eps_fail']:.6f} | {s['eps_fail']:.6f} | {s['relerr_eps_fail']:.1e} | "
                    f"{t['sigma_at_fail']:.6f} | {s['sigma_at_fail']:.6f} | {s['relerr_sigma_at_fail']:.1e} | "
                    f"{t['sigma_peak']:.6f} ({t['eps_peak']:.4f}) | {s['sigma_after_fail']:.4g} |")
    return section("Ideal strength (uniaxial strain, lateral box fixed, affine, T = 0)",
                   "| direction | eps_fail theory | measured | rel.err | sigma at fail theory | measured | rel.err "
                   "| peak theory (eps) | stress after fail |", rows)


def markdown_energy(en):
    """The energy error in NVE, intact and fracturing."""
    L = ["## Energy error in NVE (E' = KE + PE - c_net[3]), 120 atoms", "",
          "| case | dt/T0 | max abs(dE')/N | drift/N per T0 | broken | T0s |", "|---|---|---|---|---|---|"]
    for k in ("intact", "fracturing"):
        for r in en[k]:
            if r.get("finished"):
                L.append(f"| {k} | {r['spec']['dt_T0']} | {r['max_dev'] / r['natoms']:.3e} | {r['final_dev'] / r['natoms'] / r['t_end_T0']:.3e} | {r['broken']:g} | {r['t_end_T0']:.3g} |")
            else:
                L.append(f"| {k} | {r['spec']['dt_T0']} | FAILED: {r.get('error')} | | | |")
        L.append(f"| {k} slopes | | {en[k + '_slope_maxdev']:.2f} | {en[k + '_slope_drift']:.2f} | | |")
    return L + [""]


def markdown_stability(sb):
    """The largest stable dt (bisection) against 2/omega_max."""
    rows = [f"| {k} | {v['theory_dt_T0']:.4f} | {v['blowup']['dt_T0_stable']:.4f} .. "
            f"{v['blowup']['dt_T0_unstable']:.4f} | {v['energy1pc']['dt_T0_stable']:.4f} .. "
            f"{v['energy1pc']['dt_T0_unstable']:.4f} |" for k, v in sb.items()]
    return section("Largest stable dt (bisection)", "| system | theory 2/omega_max / T0 | no blow-up (max abs(dE') < "
                   "10 KE0, no break) | energy (max abs(dE') < 1% KE0) |", rows)


def markdown_soil(so):
    """The soil-layer deck's stage 1 against dt and the stacking factor."""
    L = ["## Soil-layer deck, stage 1, size small, against dt and stacking factor", "",
          "| dt | dt/T0 | stack_factor | rc | NaN in thermo | wall s | messages |", "|---|---|---|---|---|---|---|"]
    for r in so["scan"] + so["bisection"] + so["stacking"]:
        L.append(f"| {r['dt']:.5g} | {r['dt_T0']:.4f} | {r['stack_factor']} | {r['rc']} | {r['nan_in_log']} | {r['wall']:.1f} | {'<br>'.join(r['messages']) or '-'} |")
    L += ["", f"Largest dt completing stage 1: {so['largest_dt']:.5g} (dt/T0 = {so['largest_dt'] / T0():.4f}); "
          f"smallest failing: {so['smallest_failing_dt']:.5g} (dt/T0 = {so['smallest_failing_dt'] / T0():.4f}); "
          f"bound 2/omega_max = {dt_bound():.5g} (dt/T0 = {dt_bound() / T0():.4f}).", ""]
    return L


def markdown_hostile(section):
    """The hostile runs: what each did."""
    L = ["## Hostile runs", "", "| case | outcome | warning | max abs(dE')/KE0 | max abs(dE')/N (D) | drift/N per T0 (D) | broken | steps | wall s |", "|---|---|---|---|---|---|---|---|---|"]
    for r in section:
        if r["finished"]:
            oc = "NaN" if r["nan"] else "finished"
            rel = r["max_dev"] / r["ke0"] if r.get("ke0") else None
        else:
            oc = f"stopped: {r['error']}"
            rel = None
        pa = r["max_dev"] / r["natoms"] if r["finished"] else None
        dr = r["drift_per_T0"] / r["natoms"] if r["finished"] else None
        L.append(f"| {r['name']} | {oc} | {r.get('warning') or '-'} | {fmt(rel, 3)} | {fmt(pa, 3)} | {fmt(dr, 3)} | {fmt(r.get('broken'))} | {fmt(r.get('steps'))} | {fmt(r.get('wall_total'), 3)} |")
    return L + [""]


def markdown(res):
    L = [f"# lj/break validation ({res['lammps']}, {'quick' if res['quick'] else 'full'})", ""]
    for name in SECTIONS:
        if res.get(name):
            L += MARKDOWN[name](res[name])
    return "\n".join(L)


SECTIONS = ["elasticity", "waves", "strength", "energy", "stability", "soil", "hostile"]
MARKDOWN = {name: globals()[f"markdown_{name}"] for name in SECTIONS}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=os.path.join(REPO, "build", "validation"))
    ap.add_argument("--only", default=",".join(SECTIONS), help="comma-separated sections")
    ap.add_argument("--job", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.job:
        spec = json.loads(args.job)
        try:
            r = job_md(spec)
        except Exception as e:          # current LAMMPS: errors are exceptions
            r = dict(spec=spec, finished=False, error=f"{type(e).__name__}: {e}".splitlines()[0],
                     warning=_JOB_WARN[0])
        print("JOBRESULT " + json.dumps(r))
        sys.stdout.flush()
        os._exit(0)
    os.makedirs(args.out, exist_ok=True)
    lmp = new_lmp()
    ver = lmp.version()
    lmp.close()
    res = dict(lammps=f"LAMMPS {ver}", quick=args.quick)
    fns = dict(elasticity=elasticity, waves=waves, strength=ideal_strength, energy=energy_drift,
               stability=stability, soil=soil_deck, hostile=hostile)
    for s in args.only.split(","):
        t = time.time()
        res[s] = fns[s](args.quick)
        print(f"[validate] {s}: {time.time() - t:.1f} s", flush=True)
    tag = f"{ver}{'-quick' if args.quick else ''}"
    with open(os.path.join(args.out, f"validation-{tag}.json"), "w") as f:
        json.dump(res, f, indent=1, default=str)
    md = markdown(res)
    with open(os.path.join(args.out, f"validation-{tag}.md"), "w") as f:
        f.write(md + "\n")
    files = plots(res, args.out, tag)
    print(md)
    print("[validate] wrote", args.out, *[os.path.basename(f) for f in files])
    return report_check(args.out, "validate", *expected(res))


def expected(res):
    """Each section against its theory (ljbreak.lab.common.report_check), with margins far wider than
    docs/validation.md's measured errors (1e-7 to 1e-4) and far narrower than a wrong force or
    stiffness: elastic constants within 1e-3, long waves within 1 % of the lattice dispersion,
    the ideal strength within 1e-3, energy within 1 % of KE0 at dt/T0 = 0.005, the measured
    velocity-Verlet limit within 10 % of 2/omega_max; a finished run is never NaN."""
    values, failed = {}, []
    if "elasticity" in res:
        el = res["elasticity"]
        for k, v in el["amplitude"][0]["relerr"].items():
            if "oneside" not in k:
                values[f"elasticity {k} rel. error"] = (abs(v), 0.0, 1e-3)
        values["uniaxial E rel. error"] = (abs(el["uniaxial_stress"][0]["relerr_E"]), 0.0, 1e-3)
    for w in res.get("waves", []):
        values[f"wave {w['pol']} {w['ncells']} cells vs lattice"] = (abs(w["relerr_vs_lattice"]), 0.0, 1e-2)
    for d, st in res.get("strength", {}).items():
        values[f"strength {d} eps_fail rel. error"] = (abs(st["relerr_eps_fail"]), 0.0, 1e-3)
        values[f"strength {d} sigma_at_fail rel. error"] = (abs(st["relerr_sigma_at_fail"]), 0.0, 1e-3)
    if "energy" in res:
        r = res["energy"]["intact"][0]
        values["energy: intact max |dE|/KE0"] = (r["max_dev"] / r["ke0"] if r["finished"] else None, 0.0, 1e-2)
    if "stability" in res:
        lat = res["stability"]["lattice"]
        values["stable dt / 2/omega_max"] = (lat["blowup"]["dt_T0_stable"] / lat["theory_dt_T0"], 0.9, 1.0)
        values["unstable dt / 2/omega_max"] = (lat["blowup"]["dt_T0_unstable"] / lat["theory_dt_T0"], 1.0, 1.1)
    if "soil" in res:
        values["soil deck: largest stable dt"] = (res["soil"]["largest_dt"], 1e-4, 1.0)
    for h in res.get("hostile", []):
        if h["finished"] and h["nan"]:
            failed.append(f"hostile {h['name']}: finished with NaN")
    return values, failed


if __name__ == "__main__":
    sys.exit(main())
