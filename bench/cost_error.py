#!/usr/bin/env python3
"""Run time against error for the soil-layer scenario (docs/cost_error.md).

    scripts/with-lammps current python bench/cost_error.py [--quick | --fewer] [--out DIR]
        [--seeds N] [--D D] [--size small|default]

--fewer: 5 seeds and fewer settings (~1 min); --quick: the suite's smoke test (2 seeds, four
dt values, one skin and one rebuild setting, one stage-1 variant; well under a minute): its
numbers show the script works, not the trade-off.

--D sets the bond energy of the scene (default 1, "strong"; 0.2 is the "weak" preset) and
--size the deck size (default small; "default" is the 4,600-particle layer, W 200, gap 60,
t_end 120). dt values are fractions of T0, which scales as 1/sqrt(D).

What it does (all runs serial, one ``lmp`` process each, ``-screen none``):

1. Runs inputs/soil_layer.in once, size small (N = 1200 soil particles, W = 100,
   H ~ 10, gap 30, t_remove 20, t_end 70, D = 1: the "strong" bond energy),
   dt = 0.005. Its ``t_remove.restart`` (the settled, bonded layer just before the
   removal) is the common start of every setting below, so that all settings see the
   same packing (the deck's stage-1 key contains dt: changing dt in the deck itself
   changes the packing, which would mix packing and integration error).
2. Records what the deck itself says for dt beyond its bounds (WARNING / ERROR lines).
3. For every setting, a generated stage-2 deck (same fixes as the shipped deck's 2b:
   lj/break D = a = 1, gravity, nve on the soil, enforce2d, reflecting floor, obstacle
   pairs excluded) removes the central obstacle, runs 5 time units (the elastic beam:
   the first bond breaks at t ~ 29 in this layer) and then to t_end (fracture).
   * beam quantity: midspan sag at t = t_remove + 5, error against dt_ref = 0.005/16
     (same start, seed 0 = no perturbation);
   * fracture statistic: broken-bond fraction c_net[2]/c_net[4] at t_end, averaged over
     seeds (seed k > 0: the start velocities get a Gaussian kick of temperature 1e-8,
     i.e. |v| ~ 1e-4, which decorrelates the chaotic fracture); its error is the
     difference of ensemble means from the ensemble at the smallest dt, with the standard
     error of that difference;
   * cost: wall time per simulated T0 and ns per atom-step (loop time of both runs), and
     steps per CPU-second ("% CPU use"), median and min-max over the seeds (the settings
     are run interleaved: seed loop outside, settings inside).
4. Stage-1 strategy: the deck fixes stage 1 to reversible lj/cut stacking (lj/break can
   not stack: it bonds only at its first setup); what it exposes is the stacking
   tolerance ke_rest and the stacking factor. Full deck runs (small) with ke_rest
   1e-12 (shipped) ... 1e-6 and stack_factor 10 / 3: stage-1 wall time, sag at
   t = 25 and broken fraction at t_end against the shipped packing.

Writes DIR/cost_error.json, DIR/cost_error.md and DIR/cost_error_pareto.png
(default DIR = build/cost_error).
"""

import argparse
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from ljbreak.deck import LOAD_LINE
from ljbreak.lab.common import REPO, fmt_spread as fmt, med, parse_runs, report_check, run_deck, run_lmp
from ljbreak.logio import error_lines, log_text, parse_log, timings
from ljbreak.potential import B_OVER_A

T_REMOVE, T_BEAM = 20.0, 25.0
DT_DEFAULT = 0.005
DT_REF = DT_DEFAULT / 16
SCALES = dict(small=0.5, default=1.0)
# the scene, set by configure(): bond energy, deck size and what follows from them
T0 = DT_STAB = D_BOND = SIZE = G = W = GAP = T_END = None


def configure(D, size):
    """Bond energy D (a = m = 1) and deck size: the deck's own scaling rules."""
    global T0, DT_STAB, D_BOND, SIZE, G, W, GAP, T_END
    s = SCALES[size]
    D_BOND, SIZE = D, size
    T0 = 2 * math.pi * math.sqrt(1.0 / (72.0 * D))        # 0.74048 for D = 1
    DT_STAB = 2.0 / math.sqrt(6 * 72.0 * D)                # velocity-Verlet bound
    G, W, GAP, T_END = 0.01 / s, 200 * s, 60 * s, T_REMOVE + 100 * s


def dt_for(ratio, span=T_BEAM - T_REMOVE):
    """dt close to ratio*T0 that divides the beam span exactly."""
    n = max(1, round(span / (ratio * T0)))
    return span / n


STAGE2 = """{load}
atom_modify  map array
processors   * 1 1
read_restart {restart}
neighbor     {skin} bin
neigh_modify every {every} delay 0 check {check} exclude type 2 2
timestep     {dt}
group        soil type 1
group        obstacle type 2
fix          e2d all enforce2d
fix          nve soil nve
fix          floor soil wall/reflect ylo EDGE
region       gapr block {glo} {ghi} INF INF INF INF units box
group        gapall region gapr
group        gapobs intersect gapall obstacle
delete_atoms group gapobs compress no
pair_style   lj/break{cutoff}
pair_coeff   * * {D} 1.0
fix          grav soil gravity {g} vector 0 -1 0
fix_modify   grav energy yes
{velocity}
compute      net all pair lj/break
region       midr block {mlo} {mhi} INF INF INF INF units box
group        midall region midr
group        mid intersect midall soil
variable     ymid0 equal $(xcm(mid,y))
variable     sag equal v_ymid0-xcm(mid,y)
reset_timestep 0
thermo_style custom step c_net[1] c_net[2] c_net[4] v_sag
thermo_modify norm no
thermo       {nthermo}
run          {nbeam}
print        "BEAM sag=$(v_sag:%.10g) intact=$(c_net[1]) broken=$(c_net[2])"
run          {nfrac}
print        "END sag=$(v_sag:%.10g) intact=$(c_net[1]) broken=$(c_net[2]) formed=$(c_net[4])"
"""


def run_setting(work, name, s, seed, restart, timeout):
    dt = s["dt"]
    nbeam = round((T_BEAM - T_REMOVE) / dt)
    nfrac = round((T_END - T_BEAM) / dt) if s.get("fracture", True) else 0
    d = work / f"{name}-s{seed}"
    shutil.rmtree(d, ignore_errors=True)
    d.mkdir(parents=True)
    vel = (f"velocity soil create 1e-8 {1000 + seed} dist gaussian mom yes loop geom"
           if seed > 0 else "")
    deck = STAGE2.format(load=LOAD_LINE, restart=restart, skin=s["skin"], every=s["every"],
                         check=s["check"], dt=repr(dt), glo=(W - GAP) / 2, ghi=(W + GAP) / 2,
                         cutoff=(f" cutoff {s['cutoff']}" if s.get("cutoff") else ""),
                         D=D_BOND, g=G, velocity=vel, mlo=W / 2 - 1, mhi=W / 2 + 1,
                         nthermo=max(1, round(0.5 / dt)), nbeam=nbeam, nfrac=nfrac)
    (d / "in.lmp").write_text(deck)
    rc, out, wall = run_lmp(["-in", "in.lmp"], d / "log.lammps", timeout=timeout, cwd=d)
    text = log_text(d / "log.lammps")
    r = dict(setting=name, seed=seed, rc=rc, wall=wall)
    m = re.search(r"^BEAM sag=(\S+)", text, re.M)
    r["sag_beam"] = float(m.group(1)) if m else None
    m = re.search(r"^END sag=(\S+) intact=(\S+) broken=(\S+) formed=(\S+)", text, re.M)
    if m:
        r["sag_end"] = float(m.group(1))
        r["fbroken"] = float(m.group(3)) / float(m.group(4))
    if re.search(r"^[ \t]*\d+[ \t].*\b(nan|inf)\b", text, re.I | re.M) or re.search(r"sag=(nan|inf|-nan)", text, re.I):
        r["nan"] = True
    dangerous = [t.dangerous_builds for t in timings(text) if t.dangerous_builds is not None]
    r["dangerous"] = sum(dangerous) if dangerous else None
    err = error_lines(text) + error_lines(out)
    r["error"] = err[0][:160] if err else (None if rc == 0 else f"rc={rc}")
    runs = parse_runs(text)
    if runs and rc == 0:
        loop = sum(x["loop"] for x in runs)
        steps = sum(x["steps"] for x in runs)
        atoms = runs[-1]["atoms"]
        cpu = sum(x["cpu"] * x["loop"] for x in runs) / loop
        simt = steps * dt
        r.update(loop=loop, steps=steps, atoms=atoms, cpu=cpu,
                 wall_per_T0=loop / (simt / T0), cpu_per_T0=loop * cpu / 100.0 / (simt / T0),
                 ns_atom_step=loop * 1e9 / (steps * atoms),
                 steps_per_cpu_s=steps / (loop * cpu / 100.0))
    if rc == 0 and "nan" not in r:
        shutil.rmtree(d, ignore_errors=True)    # keep only failed runs
    return r


def deck_dt_messages(work, ratios):
    """What the shipped deck says for dt = ratio*T0 (stops before writing anything?)."""
    res = []
    for r in ratios:
        dt = r * T0
        d = work / f"deckdt-{r}"
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
        run = run_deck(dict(outdir=d / "o", cache=d / "nocache", size=SIZE, D=D_BOND, stage=2, dt=f"{dt:.6g}"),
                       d / "log.txt", timeout=60)
        rc, out = run.rc, run.out
        text = log_text(d / "log.txt")
        # the folder names hold "dt" too: judge the message without them
        msgs = [l.strip().replace(str(d), "DIR") for l in (text + out).splitlines()]
        msgs = [l for l in msgs if l.startswith(("WARNING", "ERROR")) and re.search(r"\bdt\b|stab", l)]
        res.append(dict(ratio=r, dt=dt, rc=rc, messages=msgs[:3]))
        shutil.rmtree(d, ignore_errors=True)
    return res


def deck_run(work, name, timeout=300, **extra):
    """One full deck run into a fresh cache (so that its stage 1 is computed, and timed)."""
    d = work / f"deck-{name}"
    shutil.rmtree(d, ignore_errors=True)
    shutil.rmtree(work / f"cache-{name}", ignore_errors=True)
    run = run_deck(dict(outdir=d, cache=work / f"cache-{name}", size=SIZE, D=D_BOND, dump_bonds="no",
                        restart_dt=0, **extra), "none", timeout=timeout)
    text = log_text(d / "log.lammps")
    record = run.record
    r = dict(name=name, extra=extra, rc=run.rc, wall=run.wall)
    if run.rc == 0 and record.stage1_computed:
        stage1 = parse_runs(text)[:2]       # the run computed stage 1 first: 1a, 1b at dt_stack
        r["stage1_loop"] = sum(x["loop"] for x in stage1)
        r["stage1_steps"] = sum(x["steps"] for x in stage1)
    # the midspan sag at t = 25, in the stage-2 thermo that has it (after the removal at 20)
    sag = [row[block.columns.index("v_sag")] for block in parse_log(text).blocks if "v_sag" in block.columns
           for row in block.data.tolist() if abs(row[block.columns.index("Time")] - 25) < 1e-9]
    r["sag_beam"] = sag[0] if sag else None
    if record.result:
        r["fbroken"] = record.result["broken_fraction"]
    rest = record.rest("1b")
    r["t_stack"] = rest["t"] if rest else None
    return r, d


def settings_for(a, D):
    """The settings to compare (name -> dict) for the command line ``a``, from the defaults
    ``D``, and the dt/T0 ratios among them."""
    settings = {"default": dict(D, group="default")}
    ratios = ([0.005, 0.02, 0.05, 0.13] if a.quick else [0.005, 0.01, 0.02, 0.05, 0.075, 0.1, 0.13, 0.2]
              if a.fewer else [0.005, 0.01, 0.02, 0.03, 0.05, 0.075, 0.1, 0.12, 0.13, 0.15, 0.2])
    for r in ratios:
        settings[f"dt/T0={r}"] = dict(D, dt=dt_for(r), group="dt")
    for sk in ([0.1] if a.quick else [0.1, 0.6] if a.fewer else [0.1, 0.2, 0.5, 0.8]):
        settings[f"skin={sk}"] = dict(D, skin=sk, group="skin")
    for ev, ch in ([(5, "yes")] if a.quick else [(5, "yes"), (20, "no")] if a.fewer
                   else [(5, "yes"), (10, "yes"), (10, "no"), (20, "no")]):
        settings[f"every={ev},check={ch}"] = dict(D, every=ev, check=ch, group="rebuild")
    if not a.quick:
        for rc_ in ([1.5] if a.fewer else [1.25, 1.5]):
            settings[f"cutoff={rc_}"] = dict(D, cutoff=rc_, group="cutoff")
        # the shipped skin at the largest stable dt fraction and a cheaper combination
        settings["dt/T0=0.05,skin=0.1"] = dict(D, dt=dt_for(0.05), skin=0.1, group="combo")
    return settings, ratios


def setting_row(name, s, results, sag_ref, fref):
    """One setting's row of the table: its runs' medians, the sag error against the dt/16
    reference, the broken fraction against the smallest dt's."""
    rs = [r for r in results if r["setting"] == name]
    ok = [r for r in rs if r["rc"] == 0 and not r.get("nan") and r.get("fbroken") is not None]
    row = dict(setting=name, group=s["group"], dt=s["dt"], dt_T0=s["dt"] / T0,
               skin=s["skin"], every=s["every"], check=s["check"],
               cutoff=s["cutoff"] or B_OVER_A, n_ok=len(ok), n=len(rs),
               errors=sorted({r["error"] for r in rs if r.get("error")}),
               nan=any(r.get("nan") for r in rs),
               dangerous=max([r["dangerous"] or 0 for r in ok], default=None))
    for key in ("wall_per_T0", "cpu_per_T0", "ns_atom_step", "steps_per_cpu_s", "cpu"):
        row[key] = med([r.get(key) for r in ok])
    s0 = [r for r in ok if r["seed"] == 0]
    if s0 and sag_ref:
        row["sag_beam"] = s0[0]["sag_beam"]
        row["sag_err_rel"] = abs(s0[0]["sag_beam"] - sag_ref) / abs(sag_ref)
    f = [r["fbroken"] for r in ok]
    if len(f) >= 2 and len(fref) >= 2:
        row["fbroken_mean"] = statistics.mean(f)
        row["fbroken_sd"] = statistics.stdev(f)
        se = math.sqrt(statistics.variance(f) / len(f) + statistics.variance(fref) / len(fref))
        row["fbroken_diff"] = statistics.mean(f) - statistics.mean(fref)
        row["fbroken_diff_se"] = se
    return row


def mark_pareto(table):
    """Mark the Pareto front on (CPU s per T0 median, relative sag error), and the points
    within timing noise of it: dominated only by points whose cost is within the min-max
    spread of their own."""
    pts = [r for r in table if r.get("sag_err_rel") is not None and r["cpu_per_T0"]]
    for r in pts:
        c, e = r["cpu_per_T0"]["median"], max(r["sag_err_rel"], 1e-12)
        r["pareto"] = not any((q["cpu_per_T0"]["median"] <= c and max(q["sag_err_rel"], 1e-12) <= e
                               and (q["cpu_per_T0"]["median"] < c or max(q["sag_err_rel"], 1e-12) < e))
                              for q in pts)
        lo = r["cpu_per_T0"]["min"]
        r["near_front"] = r["pareto"] or not any(
            q["cpu_per_T0"]["max"] < lo and max(q["sag_err_rel"], 1e-12) <= e for q in pts)


def stage1_strategies(a, few):
    """(name, the deck's -var values) of the stage-1 strategies to compare with the shipped one."""
    s1list = [("ke_rest=1e-6", dict(ke_rest="1e-6"))]
    if not a.quick:
        s1list[:0] = [("ke_rest=1e-9", dict(ke_rest="1e-9"))]
        s1list.append(("stack_factor=3", dict(stack_factor=3)))
    if not few:
        s1list.insert(1, ("ke_rest=1e-10", dict(ke_rest="1e-10")))
        s1list.append(("stack_factor=1", dict(stack_factor=1)))
    return s1list


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fewer", action="store_true", help="5 seeds, fewer settings (~1 min)")
    ap.add_argument("--quick", action="store_true", help="smoke test: 2 seeds, the fewest settings")
    ap.add_argument("--out", default=str(REPO / "build" / "cost_error"))
    ap.add_argument("--seeds", type=int, default=None,
                    help="seeds per setting (default 12; 5 with --fewer, 2 with --quick)")
    ap.add_argument("--D", type=float, default=1.0, help="bond energy (default 1; weak preset 0.2)")
    ap.add_argument("--size", choices=sorted(SCALES), default="small")
    a = ap.parse_args()
    configure(a.D, a.size)
    out = Path(a.out).resolve()
    work = out / "work"
    work.mkdir(parents=True, exist_ok=True)
    nseeds = a.seeds or (2 if a.quick else 5 if a.fewer else 12)
    few = a.fewer or a.quick
    t_start = time.time()

    print(f"cost_error: reference deck run ({SIZE}, D = {D_BOND}, dt 0.005) ...", flush=True)
    ref, refdir = deck_run(work, "shipped")
    if ref["rc"] != 0:
        sys.exit(f"deck run failed: {ref}")
    restart = refdir / "t_remove.restart"

    D = dict(dt=DT_DEFAULT, skin=0.3, every=1, check="yes", cutoff=None)
    settings, ratios = settings_for(a, D)

    print("cost_error: dt/16 reference for the beam ...", flush=True)
    refbeam = run_setting(work, "ref-dt16", dict(D, dt=DT_REF, fracture=False), 0, restart, 600)
    sag_ref = refbeam["sag_beam"]

    results = []
    for seed in range(nseeds):
        names = list(settings)
        k = seed % len(names)
        for name in names[k:] + names[:k]:
            s = settings[name]
            r = run_setting(work, name.replace("/", "_").replace(",", "_").replace("=", ""),
                            s, seed, restart, timeout=120)
            r["setting"] = name
            results.append(r)
        print(f"cost_error: seed {seed} done ({time.time() - t_start:.0f} s)", flush=True)

    # ensemble reference: smallest dt
    refname = f"dt/T0={ratios[0]}"
    def ens(name):
        v = [r["fbroken"] for r in results if r["setting"] == name and r.get("fbroken") is not None
             and not r.get("nan")]
        return v
    fref = ens(refname)
    table = [setting_row(name, st, results, sag_ref, fref) for name, st in settings.items()]
    mark_pareto(table)

    print("cost_error: stage-1 strategy (full deck runs) ...", flush=True)
    stage1 = [dict(ref, name="ke_rest=1e-12,stack_factor=10 (shipped)")]
    for name, extra in stage1_strategies(a, few):
        r, d = deck_run(work, name.replace("=", ""), **extra)
        r["name"] = name
        stage1.append(r)
        shutil.rmtree(d, ignore_errors=True)

    print("cost_error: deck messages for large dt ...", flush=True)
    deckmsg = deck_dt_messages(work, [0.01, 0.13] if a.quick else [0.01, 0.1, 0.13, 0.2])

    meta = dict(date=time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()), D=D_BOND, size=SIZE,
                load=os.getloadavg(), quick=a.quick, fewer=a.fewer, seeds=nseeds, T0=T0, dt_stab=DT_STAB,
                dt_ref=DT_REF, sag_ref=sag_ref, fbroken_ref=fref, refname=refname,
                lammps=subprocess.run(["lmp", "-h"], capture_output=True, text=True).stdout.split("\n")[1:3],
                runtime_s=time.time() - t_start)
    json.dump(dict(meta=meta, table=table, runs=results, stage1=stage1, deck_dt=deckmsg,
                   refbeam=refbeam), open(out / "cost_error.json", "w"), indent=1, default=str)
    write_md(out, meta, table, stage1, deckmsg)
    plot(out, table, meta)
    print(f"cost_error: wrote {out}/cost_error.md, .json, _pareto.png ({time.time() - t_start:.0f} s)")
    return report_check(out, "cost_error", *expected(table, stage1, deckmsg))


def expected(table, stage1, deckmsg):
    """The numbers that must hold and the runs that must not fail (ljbreak.lab.common.report_check).

    Below half the velocity-Verlet bound every run ends, with a finite sag whose error
    against dt/16 is below 1e-3 (measured 7e-6 to 9e-4 up to dt/T0 = 0.075, docs/cost_error.md)
    and a broken fraction in [0, 1]; the shipped stage 1 takes steps; the deck speaks up (a
    warning or an error naming dt) at and beyond the bound, and stays silent at dt/T0 = 0.01.
    The stage-1 loop time is not bounded (a wall clock), only reported with the results.
    """
    values, failed = {}, []
    for r in table:
        if r["dt"] > 0.5 * DT_STAB:
            continue
        if r["n_ok"] < r["n"] or r["nan"]:
            failed.append(f"{r['setting']}: {r['n'] - r['n_ok']} of {r['n']} runs failed "
                          f"({'; '.join(r['errors']) or 'NaN'})")
        values[f"{r['setting']}: sag rel. error"] = (r.get("sag_err_rel"), 0.0, 1e-3)
        values[f"{r['setting']}: broken fraction"] = (r.get("fbroken_mean"), 0.0, 1.0)
    shipped = stage1[0]
    if shipped["rc"] != 0:
        failed.append(f"stage 1 {shipped['name']}: rc {shipped['rc']}")
    values["shipped stage-1 steps"] = (shipped.get("stage1_steps"), 1, 1e8)
    for m in deckmsg:
        beyond = m["dt"] >= DT_STAB
        if beyond != bool(m["messages"]):
            failed.append(f"deck at dt/T0 = {m['ratio']}: " + (
                "no dt message beyond the bound" if beyond else f"unexpected {m['messages']}"))
    return values, failed


def write_md(out, meta, table, stage1, deckmsg):
    L = [f"# cost_error results (D = {D_BOND}, size {SIZE}; {meta['date']}, load {meta['load'][0]:.2f}, "
         f"{'quick, ' if meta['quick'] else ''}{meta['seeds']} seeds)", "",
         f"T0 = {T0:.5f}, velocity-Verlet bound 2/ω_max = {DT_STAB:.5f} = {DT_STAB / T0:.4f} T0. "
         f"Beam reference: dt = {DT_REF:g} (0.005/16), sag(t = 25) = {meta['sag_ref']:.6g}. "
         f"Fracture reference: the ensemble at {meta['refname']}, broken fraction "
         f"{statistics.mean(meta['fbroken_ref']):.5f} ± {statistics.stdev(meta['fbroken_ref']):.5f} (sd, "
         f"n = {len(meta['fbroken_ref'])})." if len(meta['fbroken_ref']) > 1 else "", "",
         "| setting | dt/T0 | skin | rebuild | cutoff | wall s per T0, median (min–max) | CPU s per T0 | ns/atom-step | steps per CPU-s | CPU % | sag(25) rel. error | broken fraction mean ± sd | Δ vs ref ± SE | front | notes |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        notes = []
        if r["errors"]:
            notes.append("; ".join(e.replace("|", "/") for e in r["errors"])[:120])
        if r["nan"]:
            notes.append("NaN")
        if r.get("dangerous"):
            notes.append(f"dangerous builds {r['dangerous']}")
        notes.append(f"{r['n_ok']}/{r['n']} ok")
        fb = (f"{r['fbroken_mean']:.4f} ± {r['fbroken_sd']:.4f}" if "fbroken_mean" in r else "—")
        dfb = (f"{r['fbroken_diff']:+.4f} ± {r['fbroken_diff_se']:.4f}" if "fbroken_diff" in r else "—")
        se = f"{r['sag_err_rel']:.2e}" if r.get("sag_err_rel") is not None else "—"
        front = "yes" if r.get("pareto") else ("≈ (noise)" if r.get("near_front") else "no")
        L.append(f"| {r['setting']} | {r['dt_T0']:.4f} | {r['skin']} | every {r['every']} check {r['check']} | "
                 f"{r['cutoff']:.4g} | {fmt(r['wall_per_T0'])} | {fmt(r['cpu_per_T0'])} | {fmt(r['ns_atom_step'])} | "
                 f"{fmt(r['steps_per_cpu_s'], '{:.0f}')} | {fmt(r['cpu'], '{:.0f}')} | {se} | {fb} | {dfb} | "
                 f"{front} | {', '.join(notes)} |")
    L += ["", f"## Stage-1 strategy (full deck runs, size {SIZE})", "",
          "| stage 1 | stage-1 loop s (runs 1a + 1b) | stage-1 steps (at dt_stack) | t_stack at rest | sag(25) | Δ sag vs shipped | broken fraction t_end |",
          "|---|---|---|---|---|---|---|"]
    s0 = stage1[0].get("sag_beam")
    for r in stage1:
        ds = (f"{(r['sag_beam'] - s0) / s0:+.2%}" if r.get("sag_beam") is not None and s0 else "—")
        L.append(f"| {r['name']} | {r.get('stage1_loop', float('nan')):.2f} | {r.get('stage1_steps', '—')} | "
                 f"{r.get('t_stack')} | {r.get('sag_beam')} | {ds} | {r.get('fbroken')} |"
                 + ("" if r["rc"] == 0 else f" rc={r['rc']}"))
    L += ["", "## What the shipped deck says for large dt", ""]
    for m in deckmsg:
        L.append(f"* dt/T0 = {m['ratio']} (dt = {m['dt']:.4g}): rc {m['rc']}; "
                 + (" / ".join(f"`{x[:200]}`" for x in m["messages"]) or "no dt message"))
    (out / "cost_error.md").write_text("\n".join(L) + "\n")


def plot(out, table, meta):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    colors = dict(default="k", dt="C0", skin="C1", rebuild="C2", cutoff="C3", combo="C4")
    pts = [r for r in table if r.get("sag_err_rel") is not None and r["cpu_per_T0"]]
    for g, c in colors.items():
        p = [r for r in pts if r["group"] == g]
        if not p:
            continue
        x = [r["cpu_per_T0"]["median"] for r in p]
        y = [max(r["sag_err_rel"], 1e-9) for r in p]
        xe = [[r["cpu_per_T0"]["median"] - r["cpu_per_T0"]["min"] for r in p],
              [r["cpu_per_T0"]["max"] - r["cpu_per_T0"]["median"] for r in p]]
        ax[0].errorbar(x, y, xerr=xe, fmt="*" if g == "default" else "o", color=c, ms=12 if g == "default" else 5,
                       label=g, capsize=2, zorder=3 if g == "default" else 2)
        for r in p:
            if g in ("dt", "combo"):
                ax[0].annotate(f"{r['dt_T0']:.3g}", (r["cpu_per_T0"]["median"], max(r["sag_err_rel"], 1e-9)),
                               fontsize=7, xytext=(3, 3), textcoords="offset points")
    front = sorted([r for r in pts if r.get("pareto")], key=lambda r: r["cpu_per_T0"]["median"])
    ax[0].step([r["cpu_per_T0"]["median"] for r in front], [max(r["sag_err_rel"], 1e-9) for r in front],
               where="post", color="0.5", lw=1, label="Pareto front")
    ax[0].set_xscale("log"); ax[0].set_yscale("log")
    ax[0].set_xlabel(f"CPU time per simulated T0 [s] (loop × CPU use; {SIZE} layer, D = {D_BOND}, 1 rank)")
    ax[0].set_ylabel("relative error of sag(t_remove + 5) vs dt/16")
    ax[0].set_title("elastic beam: cost vs error")
    ax[0].legend(fontsize=7)
    d = sorted([r for r in table if r["group"] in ("dt", "default") and "fbroken_mean" in r], key=lambda r: r["dt_T0"])
    ax[1].errorbar([r["dt_T0"] for r in d], [r["fbroken_mean"] for r in d],
                   yerr=[r["fbroken_sd"] for r in d], fmt="o-", capsize=3)
    ax[1].axvline(DT_STAB / T0, color="r", ls="--", lw=1, label="2/ω_max")
    if d:
        ax[1].set_xscale("log")
    ax[1].set_xlabel("dt / T0"); ax[1].set_ylabel("broken-bond fraction at t_end (mean ± sd over seeds)")
    ax[1].set_title("fracture statistic vs dt"); ax[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "cost_error_pareto.png", dpi=90)


if __name__ == "__main__":
    sys.exit(main())
