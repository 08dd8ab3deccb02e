#!/usr/bin/env python3
"""MPI scaling of lj/break: measured 1 -> 2 ranks, and a model for a cluster (docs/scaling.md).

    scripts/with-lammps current python bench/scaling.py [--quick] [--out DIR] [--cache DIR]
    scripts/with-lammps debian  python bench/scaling.py --large --cache DIR   # size large only

Measured (the mpirun of the environment: MPICH on "current", Open MPI with
--oversubscribe on "debian"; OMP_NUM_THREADS=1; repeats interleaved 1,2,1,2,...):

* strong, deck: inputs/soil_layer.in, default size (5,000 particles), stage 2 only
  (the stage-1 restart is computed once into --cache if missing), dump_bonds no,
  restart_dt 0: the run to t_remove (elastic) and the fracture run to t_end
  (24,000 steps in all), on 1 and 2 ranks; loop time, parallel efficiency
  E = T1 / (2 T2) and the Pair / Neigh / Comm / Modify / Output shares.
* strong, lattice: the "large" layer stands in as a lj/break triangular lattice of
  1000 x 50 cells = 100,000 atoms (W = 1000 a, H = 86.6 a, p f p, bottom two rows held,
  gravity 0.002 = g of size large, T = 1e-4), a few hundred steps. The deck itself at
  size large is --large: its stage-1 packing (14 min on 2 ranks) must be in --cache; then
  stage 2 to t = 30 (6,000 steps) on 1 and 2 ranks.
* weak, lattice: 50,000 atoms per rank (500 x 50 cells on 1 rank, 1000 x 50 on 2).

Model (printed and plotted): t_step(P) = t_a N / P + t_comm(P), with t_a the measured
serial cost per atom-step, t_comm = m (alpha + bytes / beta) per step for slab or 2D
decomposition; see docs/scaling.md.
Writes DIR/scaling.json, DIR/scaling.md, DIR/scaling_model.png (default build/scaling).
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from ljbreak.deck import LOAD_LINE
from ljbreak.lab.common import REPO, SECTIONS, fmt_spread as fmt, med, parse_runs, report_check, run_error
from ljbreak.lab.scaling import ALPHA, BETA, SKIN, model, run_case, run_deck_case
from ljbreak.logio import log_text
from ljbreak.mpirun import mpirun_prefix



LATTICE = """{load}
units lj
dimension 2
atom_style atomic
atom_modify map array
boundary p f p
processors * 1 1
lattice hex 1.1547005383792515
region box block 0 {nx} -0.5 {nyb} -0.5 0.5
create_box 1 box
region atoms block 0 {nx} 0 {ny} -0.5 0.5
create_atoms 1 region atoms
mass 1 1.0
pair_style lj/break
pair_coeff 1 1 1.0 1.0
neighbor {skin} bin
neigh_modify every 1 delay 0 check yes
timestep 0.005
region base block INF INF INF 1.0 INF INF
group base region base
group mobile subtract all base
velocity mobile create 1e-4 4928459 loop geom
fix nve mobile nve
fix hold base setforce 0 0 0
fix grav mobile gravity 0.002 vector 0 -1 0
fix e2d all enforce2d
compute net all pair lj/break
thermo_style custom step pe ke c_net[1] c_net[2]
thermo_modify norm no
thermo {nthermo}
run 50
run {nsteps}
"""


def deck_case(work, tag, n, cache, timeout, **extra):
    outdir = work / tag / "o"
    run, d = run_deck_case(work, tag, n, dict(outdir=outdir, cache=cache, stage=2, dump_bonds="no", restart_dt=0,
                                              **extra), timeout)
    text = log_text(outdir / "log.lammps")
    runs = parse_runs(text)
    res = dict(tag=tag, ranks=n, rc=run.rc, wall=run.wall, runs=runs[-2:], ghosts=[r["ghosts"] for r in runs[-2:]])
    if run.rc != 0:
        res["error"] = run_error(text, run.out)
    shutil.rmtree(d, ignore_errors=True)
    return res


def lattice_case(work, tag, n, nx, ny, nsteps, timeout):
    d = work / tag
    d.mkdir(parents=True, exist_ok=True)
    (work / f"{tag}.in").write_text(LATTICE.format(load=LOAD_LINE, nx=nx, ny=ny, nyb=ny + 3,
                                                   skin=SKIN, nsteps=nsteps, nthermo=nsteps))
    rc, out, wall, d = run_case(work, tag, n, ["-in", str(work / f"{tag}.in")], timeout)
    text = log_text(d / "log.lammps")
    runs = parse_runs(text)
    res = dict(tag=tag, ranks=n, nx=nx, ny=ny, rc=rc, wall=wall, runs=runs[-1:],
               ghosts=[r["ghosts"] for r in runs[-1:]])
    if rc != 0:
        res["error"] = run_error(text, out)
    shutil.rmtree(d, ignore_errors=True)
    return res


def summarize(cases, which):
    """Per ranks: median loop time of run `which` (index), shares, CPU use."""
    out = {}
    for n in sorted({c["ranks"] for c in cases}):
        cs = [c for c in cases if c["ranks"] == n and c["rc"] == 0 and len(c["runs"]) > which]
        if not cs:
            continue
        rr = [c["runs"][which] for c in cs]
        s = dict(ranks=n, loop=med([r["loop"] for r in rr]), cpu=med([r["cpu"] for r in rr]),
                 steps=rr[0]["steps"], atoms=rr[0]["atoms"],
                 ghosts=med([c["ghosts"][which] for c in cs if len(c["ghosts"]) > which]))
        for sec in SECTIONS:
            s[sec] = med([r[sec]["pct"] for r in rr if sec in r])
            s[sec + "_max_s"] = med([r[sec]["max"] for r in rr if sec in r])
        s["ns_atom_step"] = s["loop"]["median"] * 1e9 * n / (s["steps"] * s["atoms"])  # core-ns
        out[n] = s
    return out


def efficiencies(S, keys):
    """Speed-up and parallel efficiency 1 -> 2 ranks (wall and CPU-normalised) per case."""
    eff = {}
    for k in keys:
        s = S[k]
        if 1 in s and 2 in s:
            eff[k] = dict(speedup=s[1]["loop"]["median"] / s[2]["loop"]["median"],
                          eff=s[1]["loop"]["median"] / (2 * s[2]["loop"]["median"]),
                          eff_cpu=(s[1]["loop"]["median"] * s[1]["cpu"]["median"]) /
                          (2 * s[2]["loop"]["median"] * s[2]["cpu"]["median"]) if s[2]["cpu"] else None)
    return eff


LARGE_TITLES = dict(large_elastic="deck, size large, run 0 → t_remove (elastic)",
                    large_removed="deck, size large, t_remove → t = 30 (gap open)")


def large_only(out, work, cache, reps):
    """The deck itself at size large (117,000 particles), stage 2 to t = 30, 1 and 2 ranks.

    Its stage-1 packing must already be in the cache (about 25 min on 2 cores:
    lmp -in inputs/soil_layer.in -var size large -var stage 1 -var cache DIR)."""
    t0 = time.time()
    cases = []
    for rep in range(reps):
        for n in ([1, 2] if rep % 2 == 0 else [2, 1]):
            cases.append(deck_case(work, f"large-np{n}-r{rep}", n, cache, 1800, size="large", t_end=30))
            print(f"scaling: large, {n} rank(s), repeat {rep}: rc {cases[-1]['rc']} "
                  f"({time.time() - t0:.0f} s)", flush=True)
    S = {k: summarize(cases, i) for i, k in enumerate(LARGE_TITLES)}
    eff = efficiencies(S, LARGE_TITLES)
    meta = dict(date=time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()), load=os.getloadavg(),
                repeats=reps, mpirun=" ".join(mpirun_prefix(2)), runtime_s=time.time() - t0)
    json.dump(dict(meta=meta, summary=S, efficiency=eff, cases=cases),
              open(out / "scaling-large.json", "w"), indent=1, default=str)
    L = [f"# scaling, size large ({meta['date']}, load {meta['load'][0]:.2f}, {reps} repeats, "
         f"`{meta['mpirun']}`)", ""] + case_table(S, LARGE_TITLES) + [""] + eff_table(eff, LARGE_TITLES)
    (out / "scaling-large.md").write_text("\n".join(L) + "\n")
    print("\n".join(L))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true",
                    help="smoke test: 1 repeat, 200 lattice steps (~40 s); --repeats 2 as before")
    ap.add_argument("--large", action="store_true",
                    help="only the deck at size large, stage 2 to t = 30 (its stage-1 packing in --cache)")
    ap.add_argument("--out", default=str(REPO / "build" / "scaling"))
    ap.add_argument("--cache", default=None, help="stage-1 cache folder (default OUT/cache)")
    ap.add_argument("--repeats", type=int, default=None)
    a = ap.parse_args()
    out = Path(a.out).resolve()
    work = out / "work"
    work.mkdir(parents=True, exist_ok=True)
    cache = Path(a.cache).resolve() if a.cache else out / "cache"
    reps = a.repeats or (1 if a.quick else 3)
    nsteps = 200 if a.quick else 500
    if a.large:
        return large_only(out, work, cache, reps)
    t0 = time.time()

    # stage 1 of the default deck, once
    run, _ = run_deck_case(work, "stage1", 1, dict(outdir=work / "stage1" / "o", cache=cache, stage=1), 1200)
    if run.rc != 0:
        sys.exit(f"stage 1 failed: {run.out[-500:]}")
    print(f"scaling: stage 1 ready ({run.wall:.0f} s)", flush=True)

    deck, strong, weak = [], [], []
    for rep in range(reps):
        order = [1, 2] if rep % 2 == 0 else [2, 1]
        for n in order:
            deck.append(deck_case(work, f"deck-np{n}-r{rep}", n, cache, 600))
            strong.append(lattice_case(work, f"lat100k-np{n}-r{rep}", n, 1000, 50, nsteps, 600))
            weak.append(lattice_case(work, f"weak-np{n}-r{rep}", n, 500 * n, 50, nsteps, 600))
        print(f"scaling: repeat {rep} done ({time.time() - t0:.0f} s)", flush=True)

    S = dict(deck_elastic=summarize(deck, 0), deck_fracture=summarize(deck, 1),
             lattice_strong=summarize(strong, 0), lattice_weak=summarize(weak, 0))
    eff = efficiencies(S, ("deck_elastic", "deck_fracture", "lattice_strong"))
    s = S["lattice_weak"]
    if 1 in s and 2 in s:
        eff["lattice_weak"] = dict(eff=s[1]["loop"]["median"] / s[2]["loop"]["median"])

    # model: t_a from the serial 100k lattice (CPU-normalised: loop * cpu%)
    sl = S["lattice_strong"].get(1)
    t_a = sl["loop"]["median"] * (sl["cpu"]["median"] / 100.0) / (sl["steps"] * sl["atoms"]) if sl else 1.0e-7
    layers = [("large: W 1000, H 100 (N ~ 1.15e5)", 115000, 1000.0, 100.0),
              ("4x wide: W 4000, H 100 (4.6e5)", 460000, 4000.0, 100.0),
              ("W 4000, H 400 (1.8e6)", 1840000, 4000.0, 400.0),
              ("W 16000, H 400 (7.4e6)", 7400000, 16000.0, 400.0)]
    Ps = [1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024]
    M = []
    for name, N, W, H in layers:
        for grid in ("slab", "best"):
            rows = [model(N, W, H, P, t_a, grid=grid) for P in Ps]
            below = [r["P"] for r in rows if r["eff"] < 0.8]
            M.append(dict(layer=name, N=N, W=W, H=H, grid=grid, rows=rows, first_below_80=below[0] if below else None))

    meta = dict(date=time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()), load=os.getloadavg(),
                quick=a.quick, repeats=reps, lattice_steps=nsteps, t_a=t_a, alpha=ALPHA, beta=BETA,
                mpirun=" ".join(mpirun_prefix(2)), runtime_s=time.time() - t0,
                lammps=subprocess.run(["lmp", "-h"], capture_output=True, text=True).stdout.split("\n")[1:3])
    json.dump(dict(meta=meta, summary=S, efficiency=eff, model=M, deck=deck, strong=strong, weak=weak),
              open(out / "scaling.json", "w"), indent=1, default=str)
    write_md(out, meta, S, eff, M)
    plot(out, M, meta)
    print(f"scaling: wrote {out}/scaling.md ({time.time() - t0:.0f} s)")
    values, failed, smoke = expected(S, eff, M, t_a, deck + strong + weak)
    return report_check(out, "scaling", values, failed, smoke=smoke)


def expected(S, eff, M, t_a, cases):
    """What is checked (:func:`ljbreak.lab.common.report_check`) and what is only reported.

    Checked: every case ran on 1 and 2 ranks; the lattices hold their nx (2 ny + 1) atoms on
    every rank count (2 per cell of the hex lattice, and the plane at y = ny, which the
    region includes across the non-periodic y: the strong case nx = 1000, the weak one
    nx = 500 n on n ranks, ny = 50); the
    model's efficiencies lie in (0, 1] and fall with P. The serial cost per atom-step and the
    measured 1 -> 2 rank efficiencies are wall-clock numbers of a shared machine, with no
    bound to derive: a smoke run, reported (docs/scaling.md has the measured ones)."""
    failed = [f"{c['tag']}: rc {c['rc']} {c.get('error', '')}" for c in cases if c["rc"] != 0]
    failed += [f"{k}: no runs on {n} rank(s)" for k, by_n in S.items() for n in (1, 2) if n not in by_n]
    smoke = {"t_a (s per atom-step)": t_a, **{f"{k}: efficiency 1 -> 2 (wall)": e["eff"] for k, e in eff.items()}}
    values = {}
    for case, nx in (("lattice_strong", lambda n: 1000), ("lattice_weak", lambda n: 500 * n)):
        for n, s in S[case].items():
            atoms = nx(n) * (2 * 50 + 1)
            values[f"{case} np{n}: atoms"] = (s["atoms"], atoms, atoms)
    for m in M:
        effs = [r["eff"] for r in m["rows"]]
        values[f"model {m['layer']} {m['grid']}: min efficiency"] = (min(effs), 1e-6, 1.0)
        values[f"model {m['layer']} {m['grid']}: efficiency falls with P"] = (
            float(all(x >= y - 1e-12 for x, y in zip(effs, effs[1:]))), 1, 1)
    return values, failed, smoke


def case_table(S, titles):
    L = ["| case | ranks | steps | atoms | loop s, median (min–max) | CPU % | core-ns/atom-step | ghosts/rank | Pair % | Neigh % | Comm % | Modify % | Output % | Other % |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for k, t in titles.items():
        for n, s in sorted(S[k].items()):
            L.append(f"| {t} | {n} | {s['steps']} | {s['atoms']} | {fmt(s['loop'])} | {fmt(s['cpu'], '{:.0f}')} | "
                     f"{s['ns_atom_step']:.0f} | {fmt(s['ghosts'], '{:.0f}')} | "
                     + " | ".join(fmt(s[x], '{:.1f}') for x in ["Pair", "Neigh", "Comm", "Modify", "Output", "Other"]) + " |")
    return L


def eff_table(eff, titles):
    L = ["| case | speed-up 1→2 | efficiency (wall) | efficiency (CPU-normalised) |", "|---|---|---|---|"]
    for k, e in eff.items():
        L.append(f"| {titles[k]} | {e.get('speedup', float('nan')):.2f} | {e['eff']:.2f} | "
                 f"{e['eff_cpu']:.2f} |" if e.get("eff_cpu") else f"| {titles[k]} | — | {e['eff']:.2f} | — |")
    return L


def write_md(out, meta, S, eff, M):
    L = [f"# scaling results ({meta['date']}, load {meta['load'][0]:.2f}, {'quick, ' if meta['quick'] else ''}"
         f"{meta['repeats']} repeats, `{meta['mpirun']}`)", ""]
    titles = dict(deck_elastic="deck, default size, run 0 → t_remove (elastic)",
                  deck_fracture="deck, default size, t_remove → t_end (fracture)",
                  lattice_strong="lattice 100,000 atoms (strong)", lattice_weak="lattice 50,000 atoms per rank (weak)")
    L += case_table(S, titles) + [""] + eff_table(eff, titles)
    L += ["", f"Model: t_a = {meta['t_a'] * 1e9:.0f} ns per atom-step (serial 100k lattice, CPU-normalised), "
          f"latency {meta['alpha'] * 1e6:g} µs, bandwidth {meta['beta'] / 1e9:g} GB/s.", "",
          "| layer | grid | " + " | ".join(f"P={r['P']}" for r in M[0]["rows"]) + " | first P < 80 % |",
          "|---|---|" + "---|" * len(M[0]["rows"]) + "---|"]
    for m in M:
        L.append(f"| {m['layer']} | {m['grid']} | " + " | ".join(
            f"{r['eff']:.2f}" + (f" ({r['px']}×{r['py']})" if m['grid'] == 'best' and r['py'] > 1 else "")
            for r in m["rows"]) + f" | {m['first_below_80']} |")
    (out / "scaling.md").write_text("\n".join(L) + "\n")


def plot(out, M, meta):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.2))
    for i, m in enumerate(M):
        ax.plot([r["P"] for r in m["rows"]], [r["eff"] for r in m["rows"]],
                ("-" if m["grid"] == "best" else "--"), color=f"C{i // 2}", marker="o", ms=3,
                label=f"{m['layer']}, {'best grid' if m['grid'] == 'best' else 'slabs * 1 1'}")
    ax.axhline(0.8, color="0.5", lw=0.8)
    ax.set_xscale("log", base=2)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("MPI ranks P")
    ax.set_ylabel("modelled parallel efficiency")
    ax.set_title(f"t_a = {meta['t_a'] * 1e9:.0f} ns/atom-step, 2 µs, 10 GB/s")
    ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / "scaling_model.png", dpi=90)


if __name__ == "__main__":
    sys.exit(main())
