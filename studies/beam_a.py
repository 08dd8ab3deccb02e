#!/usr/bin/env python3
"""The stacked layer's static sag as a -> 0 with D = m = a^2.

    scripts/with-lammps debian python studies/beam_a.py [--a 0.5,0.7,1,1.4] [--seeds 6]
                                                       [-j 2] [--docs] [--out DIR] [--quick]

--quick (the suite's smoke test): a = 1 and 1.4, one seed, W 100, gap 40.

Scaling D and m with a^2 keeps the lattice's E, the density and the ideal strength (the
same material, resolved finer or coarser: tests/test_scaling_a.py), so at one geometry in
length units the elastic sag under self-weight must converge as a -> 0. For each a and
stage-1 seed (tension.SEEDS) this stacks the deck's packing (inputs/soil_layer.in, stage 1
at the small size's g, default W 200, H 12.12 (a whole number of rows at every a), with a,
m = D_stack = a^2 and ke_rest = 1e-12 a^2, as inputs/sweeps/a_scaled_small.toml) and
measures, as studies/beam.py's packing series does, statically (FIRE): the weight's share of the midspan drop when the obstacle under the gap
goes (drop at g minus drop at 0, which removes the self-stress release), the layer's own
axial stiffness E_layer and its thickness, and compares with clamped Timoshenko theory with
the lattice's E and with E_layer. g is fixed (a bending strain of 1e-3 at the clamps for the
nominal H, gap 80 by default), so the sags of all a are comparable in absolute terms.

Writes DIR/beam_a-<version>.{json,md} and DIR/beam_a.png (default DIR = build/beam_a;
--docs: the figure into docs/beam_a.png); results in docs/regime_map.md ("What a means").
"""

import argparse
import math
import multiprocessing
import platform
import sys
import time
from pathlib import Path

import numpy as np

from ljbreak.lab import beam
from ljbreak.lab.beam import (S_ROW, gravity_for, mean_sd, packing_beam, packing_layer_stiffness, progress,
                              stage1_packing, write_results)
from ljbreak.lab.common import REPO, report_check
from ljbreak.lab.packing import SEEDS

KEYS = ("sag", "ratio_t", "ratio_t_layer", "E_layer", "h", "prestress_drop")


def material(a):
    return dict(D=a * a, a=a, m=a * a)


def one_case(job):
    """Stage-1 packing, E_layer and static sag of one (a, seed)."""
    a, seed, geo, work, max_iter = job
    beam.UNCONVERGED.clear()
    beam.MAX_ITER = max_iter
    t = time.time()
    mat = material(a)
    restart = stage1_packing(Path(work), seed, size="small", W=geo["W"], H=geo["H"], a=a, m=mat["m"],
                             D_stack=mat["D"], ke_rest=1e-12 * a * a)
    t1 = time.time()
    eh = packing_layer_stiffness(restart, mat)
    r = packing_beam(restart, geo["gap"], geo["g"], eh, mat)
    r.update(a=a, seed=seed, stage1_s=t1 - t, beam_s=time.time() - t1, unconverged=list(beam.UNCONVERGED))
    return r


def summary(rows, avals):
    out = []
    for a in avals:
        sel = [r for r in rows if r["a"] == a]
        row = dict(a=a, n=len(sel), natoms=sel[0]["nsoil"], broken=mean_sd([r["broken"] for r in sel]),
                   breaks_match=all(r["breaks_match"] for r in sel))
        for k in KEYS:
            ms = mean_sd([r[k] for r in sel])
            row[k] = dict(ms, se=ms["sd"] / math.sqrt(ms["n"]))
        out.append(row)
    return out


def fit_power(summ, key):
    """Weighted least squares of s(a) = s0 + c a^p on the means (weights 1/se^2).

    Returns p free (if the data fix it) and p = 1, 2 (the orders a discretisation error
    of the clamp position or the rows would have), each with s0, its standard error and
    chi^2 per degree of freedom."""
    from scipy.optimize import curve_fit
    a = np.array([r["a"] for r in summ])
    y = np.array([r[key]["mean"] for r in summ])
    se = np.array([r[key]["se"] for r in summ])
    fits = {}
    if len(a) < 3 or not np.all(se > 0):
        return fits                      # one seed, or fewer values of a than a line needs
    for p in (1.0, 2.0):
        A = np.vstack([np.ones_like(a), a ** p]).T / se[:, None]
        coef, *_ = np.linalg.lstsq(A, y / se, rcond=None)
        cov = np.linalg.inv(A.T @ A)
        chi2 = float(np.sum(((A @ coef) - y / se) ** 2)) / max(1, len(a) - 2)
        fits[f"p={p:g}"] = dict(s0=float(coef[0]), s0_se=float(math.sqrt(cov[0, 0])), c=float(coef[1]),
                                c_se=float(math.sqrt(cov[1, 1])), p=p, chi2_dof=chi2)
    try:
        popt, pcov = curve_fit(lambda x, s0, c, p: s0 + c * x ** p, a, y, p0=[y[0], y[-1] - y[0], 1.0],
                               sigma=se, absolute_sigma=True, maxfev=20000)
        perr = np.sqrt(np.diag(pcov))
        chi2 = float(np.sum(((popt[0] + popt[1] * a ** popt[2]) - y) ** 2 / se ** 2)) / max(1, len(a) - 3)
        fits["p free"] = dict(s0=float(popt[0]), s0_se=float(perr[0]), c=float(popt[1]), p=float(popt[2]),
                              p_se=float(perr[2]), chi2_dof=chi2)
    except (RuntimeError, ValueError) as exc:
        fits["p free"] = dict(error=str(exc))
    return fits


def slope_se(fit):
    """The standard error of a fit's slope c, scaled by sqrt(chi^2/dof) where that exceeds 1:
    means that scatter more than their own errors allow do not make a trend."""
    return fit["c_se"] * math.sqrt(max(1.0, fit["chi2_dof"]))


def plot(res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    summ, rows = res["summary"], [r for r in res["cases"] if not r["unconverged"]]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.3))
    a = np.array([r["a"] for r in summ])
    for k, lab, m, col in [("ratio_t", "Timoshenko with the lattice E", "^", "C0"),
                           ("ratio_t_layer", "Timoshenko with the layer's own E", "v", "C1")]:
        ax.plot([r["a"] for r in rows], [r[k] for r in rows], m, color=col, alpha=0.3, ms=4)
        ax.errorbar(a, [r[k]["mean"] for r in summ], yerr=[r[k]["se"] for r in summ], fmt=m + "-",
                    color=col, capsize=3, label=f"sag / {lab}")
    ax.axhline(1.0, color="grey", lw=0.8)
    geo = res["geometry"]
    ax.set(xlabel="particle size a  (D = m = a²)", ylabel="static sag / clamped theory", xlim=(0, 1.5),
           ylim=(0, None),
           title=f"W {geo['W']:g}, H {geo['H']:g}, gap {geo['gap']:g}: mean ± s.e. (dots: each packing)")
    ax.legend(fontsize=7)
    bx.plot([r["a"] for r in rows], [r["sag"] for r in rows], "o", color="C2", alpha=0.3, ms=4)
    bx.errorbar(a, [r["sag"]["mean"] for r in summ], yerr=[r["sag"]["se"] for r in summ], fmt="o-",
                color="C2", capsize=3, label="static sag (weight's share)")
    fit = res["fits"]["sag"].get("p=1")
    # a trend line only where the data show one: slope c beyond two standard errors
    if fit and abs(fit["c"]) > 2 * slope_se(fit):
        xs = np.linspace(0, 1.5, 50)
        bx.plot(xs, fit["s0"] + fit["c"] * xs, "--", color="grey",
                label=f"fit s0 + c a: s0 = {fit['s0']:.4f} ± {fit['s0_se']:.4f}")
    elif fit:
        bx.plot([], [], " ", label=f"no trend: slope c = {fit['c']:.3g} ± {slope_se(fit):.2g} (fit s0 + c a)")
    bx.set(xlabel="particle size a  (D = m = a²)", ylabel=f"midspan sag at g = {geo['g']:.3g}",
           xlim=(0, 1.5), title="absolute sag, mean ± s.e. (dots: each packing)")
    bx.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def markdown(res):
    geo = res["geometry"]
    md = [f"# Static sag against a, D = m = a² ({res['started']}, LAMMPS {res['lammps_version']}, "
          f"{res['machine']}, {res['seconds']:.0f} s, -j {res['jobs']})\n\n"
          f"W {geo['W']}, H {geo['H']}, gap {geo['gap']}, g = {geo['g']:.6g}; seeds {res['seed_list']}\n\n"
          + ("".join(f"**Left out: a {u['a']:g} seed {u['seed']}**: {len(u['f_over_tol'])} relaxations stopped "
                     f"above their tolerance after {res['max_iter']} iterations (|F| / tolerance "
                     f"{', '.join(f'{v:.3g}' for v in u['f_over_tol'])})\n\n" for u in res["unconverged"])
             or "Every relaxation reached its tolerance.\n\n")
          + "| a | packings | soil particles | sag (mean ± sd) | s.e. | sag ÷ Timoshenko (lattice E) | "
          "sag ÷ Timoshenko (E_layer) | E_layer | h | self-stress drop | bonds broken (same at g and 0) |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|\n"]
    for r in res["summary"]:
        md.append(f"| {r['a']:g} | {r['n']} | {r['natoms']} | {r['sag']['mean']:.4f} ± {r['sag']['sd']:.4f} | "
                  f"{r['sag']['se']:.4f} | " + " | ".join(
                      f"{r[k]['mean']:.3f} ± {r[k]['sd']:.3f}" for k in KEYS[1:])
                  + f" | {r['broken']['mean']:.1f} ({('no', 'yes')[r['breaks_match']]}) |\n")
    md.append("\nFits s(a) = s0 + c a^p (weights 1/s.e.²):\n\n| quantity | fit | s0 | c | p | χ²/dof |\n"
              "|---|---|---|---|---|---|\n")
    for key, fits in res["fits"].items():
        for name, f in fits.items():
            md.append(f"| {key} | {name} | " + ("—", f"{f['s0']:.4g} ± {f['s0_se']:.2g}")["s0" in f] + " | "
                      + (f"{f['c']:.4g} | {f['p']:.3g}" + (f" ± {f['p_se']:.2g}" if "p_se" in f else "")
                         + f" | {f['chi2_dof']:.3g}" if "s0" in f else f"— | — | {f['error']}") + " |\n")
    md.append("\nEvery case:\n\n| a | seed | sag | ÷ Timoshenko (lattice E) | ÷ (E_layer) | E_layer | h | "
              "self-stress drop | bonds per particle | broken (relaxing, at removal) | same at g and 0 | "
              "FIRE iterations | stage 1 s | beam s |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    for r in res["cases"]:
        md.append(f"| {r['a']:g} | {r['seed']} | {r['sag']:.4f} | {r['ratio_t']:.3f} | {r['ratio_t_layer']:.3f} | "
                  f"{r['E_layer']:.2f} | {r['h']:.3f} | {r['prestress_drop']:+.4f} | {r['bonds_per_soil']:.3f} | "
                  f"{r['broken_relax']:.0f}, {r['broken_open']:.0f} | {('no', 'yes')[r['breaks_match']]} | "
                  f"{r['iterations']} | {r['stage1_s']:.0f} | {r['beam_s']:.0f} |\n")
    return "".join(md)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--a", default="0.5,0.7,1,1.4", help="particle sizes (comma-separated)")
    ap.add_argument("--seeds", type=int, default=6, help=f"stage-1 seeds per a (at most {len(SEEDS)})")
    ap.add_argument("--W", type=float, default=200.0)
    ap.add_argument("--H", type=float, default=round(14 * S_ROW, 4),
                    help="nominal thickness; the default, 14 row spacings at a = 1, is a whole number of rows "
                    "(28, 20, 14, 10) at every default a, so that the deck's rounding to rows is the same for all")
    ap.add_argument("--gap", type=float, default=80.0)
    ap.add_argument("--max-iter", type=int, default=50000,
                    help="FIRE iterations per relaxation at most; a case with one that stops above its "
                    "tolerance is listed and left out of the statistics")
    ap.add_argument("-j", "--jobs", type=int, default=2, help="cases at once (one core each)")
    ap.add_argument("--docs", action="store_true", help="also write the figure to docs/beam_a.png")
    ap.add_argument("--out", default=str(REPO / "build" / "beam_a"))
    ap.add_argument("--quick", action="store_true", help="a = 1, 1.4; 1 seed; W 100, gap 40")
    args = ap.parse_args()
    if args.quick:
        args.a, args.seeds, args.W, args.gap = "1,1.4", 1, 100.0, 40.0
    avals = [float(x) for x in args.a.split(",")]
    out = Path(args.out).resolve()
    (out / "work").mkdir(parents=True, exist_ok=True)
    geo = dict(W=args.W, H=args.H, gap=args.gap, g=gravity_for(args.gap, args.H, args.H / S_ROW))
    seeds = list(SEEDS[:args.seeds])
    jobs = [(a, s, geo, str(out / "work"), args.max_iter) for a in sorted(avals) for s in seeds]  # dearest first
    res = dict(geometry=geo, seeds=len(seeds), seed_list=seeds, jobs=args.jobs, max_iter=args.max_iter,
               machine=f"{platform.node()} ({multiprocessing.cpu_count()} cores)",
               started=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    t0 = time.time()
    progress(t0, f"{len(jobs)} cases (a {avals} x {len(seeds)} seeds), W {args.W:g} H {args.H:g} "
             f"gap {args.gap:g}, g = {geo['g']:.4g}, -j {args.jobs}")
    rows = []
    with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
        for r in pool.imap_unordered(one_case, jobs):
            rows.append(r)
            progress(t0, f"[{len(rows)}/{len(jobs)}] a {r['a']:g} seed {r['seed']}: sag {r['sag']:.4f}  "
                     f"/Timoshenko {r['ratio_t']:.3f} (lattice E), {r['ratio_t_layer']:.3f} (E_layer "
                     f"{r['E_layer']:.2f}), h {r['h']:.2f}, broken {r['broken']:.0f}  "
                     f"(stage 1 {r['stage1_s']:.0f} s, beam {r['beam_s']:.0f} s)")
    rows.sort(key=lambda r: (r["a"], seeds.index(r["seed"])))
    res["cases"] = rows
    res["unconverged"] = [dict(a=r["a"], seed=r["seed"], f_over_tol=r["unconverged"]) for r in rows
                          if r["unconverged"]]
    res["summary"] = summary([r for r in rows if not r["unconverged"]], sorted(avals))
    res["fits"] = {k: fit_power(res["summary"], k) for k in ("sag", "ratio_t", "ratio_t_layer", "E_layer")}
    res["seconds"] = time.time() - t0
    md = write_results(res, out / "beam_a", markdown, plot)
    if args.docs:
        plot(res, REPO / "docs" / "beam_a.png")
    print(md)
    return report_check(out, "beam_a", *expected(res))


def expected(res):
    """Every case relaxed to its tolerance and broke at most one bond per 100 particles (bonds
    born within a few per cent of b break under any load: docs/regime.md); the sag is
    positive, below the
    thickness (an elastic sag), and 0.3-3
    times clamped Timoshenko with the layer's own E (docs/regime_map.md: 1.49 at a = 0.5), whose
    E is at most the lattice's, whatever a (the same material at every a)."""
    failed = [f"a {u['a']:g} seed {u['seed']}: {len(u['f_over_tol'])} relaxations stopped above their "
              f"tolerance (|F| up to {max(u['f_over_tol']):.3g} x tolerance)" for u in res["unconverged"]]
    values = {}
    for r in res["cases"]:
        tag = f"a {r['a']:g} seed {r['seed']}"
        values[f"{tag}: broken bonds per particle"] = (r["broken"] / r["nsoil"], 0, 0.01)
        values[f"{tag}: sag (below H)"] = (r["sag"], 1e-9, res["geometry"]["H"])
        values[f"{tag}: sag / Timoshenko (layer E)"] = (r["ratio_t_layer"], 0.3, 3.0)
        values[f"{tag}: layer E"] = (r["E_layer"], 1e-3, 83.2)
        if not r["breaks_match"]:
            failed.append(f"{tag}: breaks in the relaxation and the opening disagree")
    return values, failed


if __name__ == "__main__":
    sys.exit(main())
