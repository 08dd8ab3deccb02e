#!/usr/bin/env python3
"""Domain-decomposition counts of the soil-layer deck on 2-64 ranks, measured oversubscribed.

    scripts/with-lammps debian  python bench/decomposition.py [--quick] [--out DIR] [--cache DIR]
    scripts/with-lammps current python bench/decomposition.py [--quick] [--out DIR] [--cache DIR]

Counts need no cores: every case is one ``lmp`` process on P ranks (the mpirun of the
environment, Open MPI with --oversubscribe or MPICH with ljbreak.mpirun.MPICH_YIELD) that reads
a restart and does ``run 0``; LAMMPS's end-of-run statistics give, per rank,
Nlocal (owned atoms), Nghost (ghost atoms) and Neighs (half-list pairs: the pair work,
which is not uniform because obstacle-obstacle pairs are excluded), ave/max/min and the
10-bin histogram; ``balance`` prints its initial/final imbalance factor and the x cuts.

1. Settled packing (stage-1 restart, stage-2 box with the 52 a pit, lj/break, skin 0.3):
   the default layer (W 200, H 20, 5,000 atoms) on P = 2..32 and a wide layer
   (W 800, 19,600 atoms; --wide) on P = 2..64, ``processors * 1 1`` against LAMMPS's
   default grid. The ghost count is compared with docs/scaling.md's model n_g = 2 H delta rho
   (bench/scaling.py ``model``) and with 2 delta N/W (the measured line density).
2. Fracture (``-var preset weak``, D = 0.2, deck run to t_end on 2 ranks, dump_bonds no):
   t0, t_remove with the gap removed, and the deck's restarts at t = 30, 60, 90, 120, on
   slabs at P = 4..32 (gap 70..130: the default width only): uniform slabs; the cuts that
   ``balance 1.0 shift x 20 1.01`` chose at t_remove kept (``balance 1.0 x <cuts>``: what
   one balance after the removal gives later); and re-balanced at that state, from uniform
   slabs, by each of BALANCE (``shift x 10 1.1``, ``shift x 20 1.01``, the latter with
   ``weight neigh 1.0``: pair work instead of atoms), i.e. what ``fix balance`` can reach.
3. ``fix balance 1000 1.1 shift x 10 1.1`` and ``fix balance 1000 1.05 shift x 20 1.01``
   through the whole fracture run (t_remove -> t_end, 20,000 steps, the deck's fixes) on
   8 and 16 slabs, against none (not in --quick; ~3 min).

Writes DIR/decomposition.json (every case, every statistic) and DIR/decomposition.md
(default DIR = build/decomposition). Full run ~4-5 min (Debian), ~7 min (PyPI/MPICH);
--quick (the suite's smoke test): default layer only, P = 2 and 16, the states t_remove and
t_end on 4 and 16 slabs, no fix balance (~40 s).
"""

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

from ljbreak.deck import LOAD_LINE
from ljbreak.lab.common import REPO, report_check, run_error
from ljbreak.lab.scaling import B, SKIN, model, run_case, run_deck_case
from ljbreak.logio import log_text, timings
from ljbreak.mpirun import MPICH_YIELD, mpirun_prefix

DELTA = B + SKIN
PIT = 52.0           # default pit, g (t_end - t_remove)^2 / 2 + 2 a
#: balance variants tried on each fractured state, each from uniform slabs
BALANCE = {"shift 10 1.1": "balance 1.0 shift x 10 1.1",
           "shift 20 1.01": "balance 1.0 shift x 20 1.01",
           "shift 20 1.01 weight neigh": "balance 1.0 shift x 20 1.01 weight neigh 1.0"}
KEEP = 1             # the variant whose t_remove cuts are kept for the later states
FIXBAL = {"none": "", "fix balance 1000 1.1 shift x 10 1.1": "fix bal all balance 1000 1.1 shift x 10 1.1",
          "fix balance 1000 1.05 shift x 20 1.01": "fix bal all balance 1000 1.05 shift x 20 1.01"}
GEN = """{load}
{grid}
atom_modify  map array
read_restart {restart}
{prep}
neighbor     {skin} bin
neigh_modify every 1 delay 0 check yes exclude type 2 2
pair_style   lj/break
pair_coeff   * * {D} 1.0
thermo_modify norm no
run          0
{after}
"""
REMOVE = """group obstacle type 2
region gapr block 70 130 INF INF INF INF units box
group gapall region gapr
group gapobs intersect gapall obstacle
delete_atoms group gapobs compress no"""
DYN = """group soil type 1
timestep 0.005
fix e2d all enforce2d
fix nve soil nve
fix floor soil wall/reflect ylo EDGE
fix grav soil gravity 0.01 vector 0 -1 0
{fixbal}
thermo 1000
run {n}"""


def log(msg):
    print(f"decomposition: {msg}", file=sys.stderr, flush=True)


def parse(text):
    """Per run block: Nlocal/Nghost/Neighs (ave, max, min, hist); balance lines; grid."""
    blocks = [t.histograms for t in timings(text)]
    bal = [dict(initial=float(m[1]), final=float(m[2]), xcuts=[float(x) for x in m[3].split()])
           for m in re.finditer(r"initial/final [\w ]*?imbalance factor\s*=\s*(\S+)\s+(\S+)\s*\n"
                                r"\s*x cuts:([^\n]*)", text)]
    grid = re.findall(r"(\d+) by (\d+) by (\d+) MPI processor grid", text)
    return blocks, bal, [int(x) for x in grid[-1]] if grid else None


def lmp_case(work, tag, P, restart, grid="slab", prep="", after="", D=1.0):
    """One generated deck on P ranks; returns dict(blocks, balance, grid, rc)."""
    deck = work / f"{tag}.in"
    deck.write_text(GEN.format(load=LOAD_LINE, grid="processors * 1 1" if grid == "slab" else "",
                               restart=restart, prep=prep, skin=SKIN, D=D, after=after))
    rc, out, wall, d = run_case(work, tag, P, ["-nocite", "-in", str(deck)], 900)
    text = log_text(d / "log.lammps")
    blocks, bal, pgrid = parse(text)
    res = dict(tag=tag, P=P, rc=rc, wall=round(wall, 1), blocks=blocks, balance=bal, grid=pgrid)
    if rc != 0:
        res["error"] = run_error(text, out)
        log(f"{tag}: rc {rc}: {res['error']}")
    return res


def deck_run(work, tag, cache, n, timeout=1200, **extra):
    """inputs/soil_layer.in on n ranks; returns its outdir and the stage-1 restart it used."""
    o = work / tag / "o"
    run, _ = run_deck_case(work, tag, n, dict(outdir=o, cache=cache, **extra), timeout)
    if run.rc != 0:
        sys.exit(f"decomposition: {tag} failed: {run.out[-500:]}")
    log(f"{tag} done ({run.wall:.0f} s)")
    return o, run.record.stage1


def ratio(b, key):
    s = b.get(key)
    return s["max"] / s["ave"] if s and s["ave"] > 0 else None


def settled(work, s1, W, Ps):
    """Item 1: slabs vs auto grid on the settled packing s1 of width W."""
    prep = f"change_box all y final $(bound(all,ymin)-{PIT:g}) $(yhi) units box"
    rows = []
    for P in Ps:
        for grid in ("slab", "auto"):
            r = lmp_case(work, f"settled-W{W}-{grid}-np{P}", P, s1, grid, prep)
            b = r["blocks"][0] if r["blocks"] else {}
            natoms = b["Nlocal"]["ave"] * P if b else 0
            r.update(layer=f"W {W}", W=W, grid_kind=grid, natoms=natoms,
                     model_ng=model(natoms, W, 20.0, P, 3.6e-8, grid="slab")["ghosts"],
                     line_ng=2 * DELTA * natoms / W)
            rows.append(r)
        log(f"settled W {W}: P = {P} done")
    return rows


def fracture(work, frac, Ps, states):
    """Item 2: slab imbalance during fracture: uniform, kept t_remove cuts, each BALANCE variant."""
    rows, cuts = [], {}
    for name, f in states:
        prep = REMOVE if name == "t_remove" else ""
        for P in Ps:
            keep = f"balance 1.0 x {' '.join(f'{c:.9g}' for c in cuts[P][1:-1])}\nrun 0\n" if P in cuts else ""
            after = keep + "".join(f"balance 1.0 x uniform\nrun 0\n{v}\nrun 0\n" for v in BALANCE.values())
            r = lmp_case(work, f"frac-{name}-np{P}", P, frac / f, "slab", prep, after, D=0.2)
            r.update(state=name, kept=bool(keep))
            bal = r["balance"][1 if keep else 0:]
            if len(bal) == 2 * len(BALANCE) and len(r["blocks"]) == 1 + bool(keep) + 2 * len(BALANCE):
                r["variants"] = {k: dict(factor=bal[2 * i + 1], **r["blocks"][2 + bool(keep) + 2 * i])
                                 for i, k in enumerate(BALANCE)}
                if name == "t_remove":
                    cuts[P] = bal[2 * KEEP + 1]["xcuts"]
            rows.append(r)
        log(f"fracture state {name} done")
    return rows


def fixbal(work, frac, P, n):
    """Item 3: the fracture run t_remove -> t_end with and without fix balance."""
    rows = []
    for i, (tag, fb) in enumerate(FIXBAL.items()):
        fb += "\nthermo_style custom step f_bal[1] f_bal[3] f_bal" if fb else ""
        r = lmp_case(work, f"fixbal-{i}-np{P}", P, frac / "t_remove.restart", "slab", REMOVE,
                     DYN.format(fixbal=fb, n=n), D=0.2)
        text = log_text(work / r["tag"] / "log.lammps")
        r["thermo"] = [[float(x) for x in m.groups()] for m in
                       re.finditer(r"^\s*(\d+)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s*$", text, re.M)] if fb else []
        r.update(variant=tag, steps=n)
        rows.append(r)
        log(f"fix balance {tag} done ({r['wall']} s)")
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="default layer, P = 2 and 16, 2 states (~40 s)")
    ap.add_argument("--out", default=str(REPO / "build" / "decomposition"))
    ap.add_argument("--cache", default=None, help="stage-1 cache folder (default OUT/cache)")
    ap.add_argument("--wide", type=int, default=800, help="width of the wide layer (stage 1 ~45 s at 800)")
    a = ap.parse_args()
    out = Path(a.out).resolve()
    work = out / "work"
    work.mkdir(parents=True, exist_ok=True)
    cache = Path(a.cache).resolve() if a.cache else out / "cache"
    flavor = os.environ.get("LJBREAK_FLAVOR", "?")
    if flavor == "current":
        os.environ.update(MPICH_YIELD)           # 64 ranks on 2 cores: MPICH must yield
    t0 = time.time()
    widths = [200] if a.quick else [200, a.wide]
    s1 = {W: deck_run(work, f"stage1-W{W}", cache, 1, stage=1, W=W)[1] for W in widths}
    frac = deck_run(work, "weak", cache, 2, stage=2, preset="weak", dump_bonds="no")[0]
    S = []
    for W in widths:
        S += settled(work, s1[W], W, [2, 16] if a.quick else
                     ([2, 4, 8, 16, 32] if W == 200 else [2, 4, 8, 16, 32, 64]))
    states = [("t0", "t0.restart"), ("t_remove", "t_remove.restart"), ("t30", "restart.6000"),
              ("t60", "restart.12000"), ("t90", "restart.18000"), ("t120", "final.restart")]
    if a.quick:
        states = [states[i] for i in (1, 5)]
    F = fracture(work, frac, [4, 16] if a.quick else [4, 8, 16, 32], states)
    FB = [] if a.quick else [r for P in (8, 16) for r in fixbal(work, frac, P, 20000)]
    meta = dict(date=time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()), flavor=flavor,
                quick=a.quick, mpirun=" ".join(mpirun_prefix(2)), runtime_s=round(time.time() - t0),
                lammps=subprocess.run(["lmp", "-h"], capture_output=True, text=True).stdout.split("\n")[1:3],
                delta=DELTA, command=" ".join(["python", "bench/decomposition.py"] + sys.argv[1:]))
    json.dump(dict(meta=meta, settled=S, fracture=F, fixbal=FB), open(out / "decomposition.json", "w"),
              indent=1)
    write_md(out, meta, S, F, FB)
    log(f"wrote {out}/decomposition.md ({time.time() - t0:.0f} s)")
    return report_check(out, "decomposition", *expected(S, F, FB))


def expected(S, F, FB):
    """Every case ran; on the settled slabs the ghost model is within a factor 2 of the count
    (docs/scaling.md: 0.9-1.1) and the busiest rank holds between 1 and P times the average;
    each ``balance`` ends with a factor between 1 and P (not always below its start: the shift
    method can overshoot, docs/decomposition.md)."""
    failed = [f"{r['tag']}: rc {r['rc']}: {r.get('error', '')}" for r in S + F + FB if r["rc"] != 0]
    values = {}
    for r in S:
        if r["blocks"] and r["grid_kind"] == "slab":
            b = r["blocks"][0]
            values[f"{r['tag']}: model/measured ghosts"] = (r["model_ng"] / b["Nghost"]["ave"], 0.5, 2.0)
            values[f"{r['tag']}: Nlocal max/avg"] = (ratio(b, "Nlocal"), 1.0, r["P"])
    for r in F:
        if "variants" not in r:
            failed.append(f"{r['tag']}: no balance statistics")
            continue
        for k, v in r["variants"].items():
            values[f"{r['tag']} {k}: final factor"] = (v["factor"]["final"], 1.0, r["P"])
    return values, failed


def f2(x, f="{:.2f}"):
    return f.format(x) if x is not None else "—"


def write_md(out, meta, S, F, FB):
    cell = lambda b: f"{f2(ratio(b, 'Nlocal'), '{:.3f}')}, {f2(ratio(b, 'Neighs'), '{:.3f}')}"  # noqa: E731
    L = [f"# decomposition counts ({meta['date']}, {meta['flavor']}: {' '.join(meta['lammps']).strip()}, "
         f"`{meta['mpirun']}`, {'quick, ' if meta['quick'] else ''}{meta['runtime_s']} s)", "",
         f"`scripts/with-lammps {meta['flavor']} {meta['command']}`", "",
         "## Settled packing: slabs against LAMMPS's default grid", "",
         f"Model n_g = 2 H δ ρ (H = 20, δ = {DELTA:.3f}, ρ = 1.155); line = 2 δ N/W.", "",
         "| layer | grid | P | Px×Py | Nlocal ave / max / min | max/avg | Nghost ave / max | model n_g | "
         "model/measured | line/measured | Neighs max/avg |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in S:
        b = r["blocks"][0] if r["blocks"] else None
        if not b:
            L.append(f"| {r['layer']} | {r['grid_kind']} | {r['P']} | failed: {r.get('error', '')} |")
            continue
        n, g = b["Nlocal"], b["Nghost"]
        L.append(f"| {r['layer']} | {r['grid_kind']} | {r['P']} | {'×'.join(map(str, r['grid'][:2]))} | "
                 f"{n['ave']:.0f} / {n['max']:.0f} / {n['min']:.0f} | {ratio(b, 'Nlocal'):.3f} | "
                 f"{g['ave']:.1f} / {g['max']:.0f} | {r['model_ng']:.1f} | {r['model_ng'] / g['ave']:.2f} | "
                 f"{r['line_ng'] / g['ave']:.2f} | {ratio(b, 'Neighs'):.3f} |")
    L += ["", "## Fracture (preset weak, W 200), slabs: max/avg of Nlocal (atoms), Neighs (pairs)", "",
          "Each `balance` starts from uniform slabs; factor = LAMMPS's \"initial/final imbalance factor\" "
          "(atoms; weighted by neighbours for `weight neigh`). \"t_remove cuts kept\": "
          f"the cuts `{BALANCE[list(BALANCE)[KEEP]]}` chose at t_remove, applied to the later state.", "",
          "| state | P | atoms/rank | uniform | t_remove cuts kept | "
          + " | ".join(f"`{v}`: factor; Nlocal, Neighs" for v in BALANCE.values()) + " |",
          "|---|---|---|---|---|" + "---|" * len(BALANCE)]
    for r in F:
        bl = r["blocks"]
        if "variants" not in r:
            L.append(f"| {r['state']} | {r['P']} | failed: {r.get('error', '')} |")
            continue
        L.append(f"| {r['state']} | {r['P']} | {bl[0]['Nlocal']['ave']:.0f} | {cell(bl[0])} | "
                 f"{cell(bl[1]) if r['kept'] else '—'} | " + " | ".join(
                     f"{v['factor']['initial']:.3f}→{v['factor']['final']:.3f}; {cell(v)}"
                     for v in r["variants"].values()) + " |")
    if FB:
        L += ["", f"## Fracture run t_remove → t_end ({FB[0]['steps']} steps) on slabs, with fix balance", "",
              "Checks every 1000 steps (21): max atoms/rank ÷ average (f_bal[1] P/N, after the check's "
              "rebalance if any): worst and last; rebalances = checks where f_bal[3] (imbalance before "
              "the last rebalance) changed.", "",
              "| P | variant | end: Nlocal, Neighs max/avg | Nghost ave | checks: worst, last | rebalances | "
              "last rebalance: before → after |", "|---|---|---|---|---|---|---|"]
        for r in FB:
            b = r["blocks"][-1] if r["blocks"] else {}
            th, n = r["thermo"], (b["Nlocal"]["ave"] * r["P"] if b else 1)
            imb = [max(x[1] * r["P"] / n, x[2]) for x in th]
            nreb = sum(1 for x, y in zip([[0, 0, 0, 0]] + th, th) if y[2] != x[2])
            L.append(f"| {r['P']} | {r['variant']} | {cell(b) if b else 'failed'} | "
                     f"{b.get('Nghost', {}).get('ave', float('nan')):.1f} | "
                     + (f"{max(imb):.3f}, {th[-1][1] * r['P'] / n:.3f} | {nreb} | {th[-1][2]:.3f} → {th[-1][3]:.3f}" if th
                        else "— | — | —") + " |")
    (out / "decomposition.md").write_text("\n".join(L) + "\n")


if __name__ == "__main__":
    sys.exit(main())
