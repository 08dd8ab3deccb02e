#!/usr/bin/env python3
"""Beam under self-weight against Euler-Bernoulli and Timoshenko theory.

    scripts/with-lammps debian  python studies/beam.py [--quick] [--out DIR]
    scripts/with-lammps current python studies/beam.py [--quick] [--out DIR]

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
import math
import sys
import time
from pathlib import Path

import numpy as np

from ljbreak.lab.beam import (E_LAT, G_LAT, KAPPA, S_ROW, SQ3, UNCONVERGED, UNIT, commands, common, gravity_for,
                              lattice_beam, layer_stiffness, mean_sd, packing_beam, packing_layer_stiffness,
                              progress, removal_drop, stage1_packing, write_results)
from ljbreak.lab.common import REPO, new_lmp, report_check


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
    return {k: (removal_drop(restart, r["L"], k * r["g"], r["g"], UNIT)[0] - r["prestress_drop"])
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
    """What every run must show (ljbreak.lab.common.report_check): each relaxation converged; the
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
