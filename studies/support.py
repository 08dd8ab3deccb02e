"""Bending stress at the supports, measured on the deck's own stacked layer.

    scripts/with-lammps FLAVOR python studies/support.py [--size small] [--seed-list 1001-1020]
                                                         [--gaps 12,18,24,36] [--window 90]
                                                         [--split N] [--check-D4 3] [--out DIR]
                                                         [--quick]
    scripts/with-lammps FLAVOR python studies/support.py --table docs/data/packings.csv
                                                         --tension T.json [--tension-slow T2.json]
                                                         --shear S.json [--shear-slow S2.json]
                                                         [--shear-wide S3.json] --support P.json

The state is the deck's own (inputs/soil_layer.in run to just past t_remove, one run per
jitter seed and D): its ``t_remove.restart``, the lj/break network formed at t = 0 on the
stacked layer with its whole obstacle, under gravity g, at rest. From it the obstacle
particles with |x - W/2| <= gap/2 are deleted (as the deck does) and the bending moment
through the vertical section at each gap edge x_e = W/2 -+ gap/2 is measured,

    M = sum over the soil-soil pairs crossing x = x_e of T (y_x - y_c),

with T the pair's force on its support-side atom along the direction of the span (> 0 in
tension), y_x the height where the pair crosses the plane and y_c the mean of those heights
(the section's centroid); a hogging moment (top in tension) is positive. The largest
bending stress of a beam of thickness H is sigma = 6 M / H^2, with H the height of the
highest soil particle above the obstacle's top row (studies/tension.py's thickness); the
per-pair forces come from ``compute pair/local``, the positions through the ``lammps``
module. The two edges are averaged.

No bond breaks: the restart's network is re-specified with b = 1.5 a (lj/break continues
a restart's network when its coefficients are given again before the first run); the force
law below the deck's b is unchanged.

* static: fix viscous on the soil (drag 0.5 m, about critical for the spans' lowest bending
  modes) until the kinetic energy per particle is below 1e-12 D, on the whole obstacle
  (M before the removal: the uniformly supported layer's own moment in that section), then
  after the removal (M static).
* dynamic: undamped NVE after the sudden removal, as the deck's stage 2 does, for
  ``--window`` (90: two bending periods at gap 36, small size); the peak of |M(t)| and its
  time after the removal, over the whole run and over the deck's own t_end - t_remove, and
  the dynamic factor peak / static.

The stresses are not proportional to g alone. The deck settles the packing with lj/cut at
eps = D under g and forms the network on it, so every force is, to first order, g times a
pattern plus D times the packing's self-stress at no load: sigma(D) = sigma_load +
D sigma_self. The runs at D = 1 and 2 (``--split``, default every seed) give both parts,
those at D = 4 (``--check-D4`` seeds) test the straight line. A packing of strength D s_1
(s_1 from studies/tension.py at D = 1, which holds the same self-stress at zero strain) then
cracks at the support for D < sigma_load / (s_1 - sigma_self). Equilibrium check: the
vertical forces through the two sections (all pairs, soil-obstacle ones too) carry the
span's weight. Writes DIR/support-<lammps version>.{json,md} (and support-partial.json
after each seed); --table joins this script's JSON with tension.py's and shear.py's into
the per-packing CSV (docs/data/packings.md). --quick: one seed, gap 24, window 30, at
D = 1, 2 and 4.
"""

import argparse
import csv
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from ljbreak.lab.common import new_lmp, report_check, run_deck
from ljbreak.lab.packing import add_packing_args, seeds_of, write_results
from ljbreak.record import read_record

GAPS = (12, 18, 24, 36)
DECK_WINDOW = {"small": 50.0, "default": 100.0}     # the deck's t_end - t_remove, 100 s
B_UNBREAKABLE = 1.5


def removal_state(work, size, seed, D=1.0):
    """The deck's ``t_remove.restart`` for a size, seed and D, and the deck's parameters (its
    record's: the -var values as given, and the derived ones: ``box_width``, the periodic
    window, ``N``, ...).

    Computed once into work/deck-<size>-seed<seed>[-D<D>]; the stage-1 cache is
    studies/tension.py's (work/cache/<size>-seed<seed>), so both scripts stack each packing once.
    """
    tag = f"{size}-seed{seed}"
    outdir = work / (f"deck-{tag}" + (f"-D{D:g}" if D != 1 else ""))
    if not read_record(outdir).completed:
        # t_end just past t_remove: the deck writes t_remove.restart before the removal
        run = run_deck(dict(size=size, seed=seed, D=f"{D:g}", t_end=20.05, outdir=outdir, cache=work / "cache" / tag,
                            dump_bonds="no", restart_dt=0), outdir.with_suffix(".log"), timeout=3600)
        if run.rc != 0 or not run.record.completed:
            sys.exit(f"support: the deck failed (rc {run.rc}) for seed {seed}, see {outdir}:\n{run.out[-500:]}")
    record = read_record(outdir)
    params = {**record.given, **record.derived}
    if float(params["t_remove"]) != 20.0 or float(params["D"]) != D:
        sys.exit(f"support: {outdir}: expected t_remove = 20 and D = {D:g}, found {params}")
    return outdir / "t_remove.restart", params


def open_state(restart, log, D, g, dt, drag=0.0):
    """A LAMMPS instance at ``restart`` with unbreakable bonds, gravity g and NVE on the soil."""
    lmp = new_lmp(str(log))
    lmp.commands_string(f"""
atom_modify map array
read_restart {restart}
neighbor 0.3 bin
neigh_modify every 1 delay 0 check yes exclude type 2 2
pair_style lj/break
pair_coeff * * {D!r} 1.0 {B_UNBREAKABLE!r}
timestep {dt!r}
fix e2d all enforce2d
fix nve soil nve
fix grav soil gravity {g!r} vector 0 -1 0
compute net all pair lj/break
compute pl all pair/local dist fx fy
compute prl all property/local patom1 patom2
variable kea equal ke/atoms
thermo_style custom step ke pe c_net[1] c_net[2]
thermo_modify norm no lost ignore
thermo 1000
""")
    if drag > 0:
        lmp.command(f"fix drag soil viscous {drag!r}")
    lmp.command("run 0")
    return lmp


def remove_gap(lmp, xmid, gap):
    """Delete the obstacle particles with |x - xmid| <= gap/2, as the deck does at t_remove."""
    lmp.commands_string(f"""
region gapr block {xmid - gap / 2!r} {xmid + gap / 2!r} INF INF INF INF units box
group gapall region gapr
group gapobs intersect gapall obstacle
delete_atoms group gapobs compress no
group gapall delete
group gapobs delete
""")


def settle(lmp, ke_rest=1e-12, chunk=1000, tmax_steps=200_000):
    """Run in chunks until the kinetic energy per atom is below ke_rest; return the steps run."""
    steps = 0
    while steps < tmax_steps:
        lmp.command(f"run {chunk} pre no post no")
        steps += chunk
        if lmp.extract_variable("kea", None, 0) < ke_rest:
            return steps
    sys.exit(f"support: not at rest after {steps} steps (KE/atom {lmp.extract_variable('kea', None, 0):.3g})")


def section_forces(lmp, edges, width):
    """Moment, axial force and centroid of the soil pairs through each plane, and the shear.

    ``edges`` lists (x_e, s): the plane and the side of the span (s = +1: x > x_e). Returns
    one dict per edge: M (soil-soil pairs, about their centroid y_c), N (their axial force,
    > 0 in tension), V (the vertical force on the support side from every pair through the
    plane, soil-obstacle ones too; the span's weight pulls it negative), npairs.
    """
    from lammps import LMP_STYLE_LOCAL, LMP_TYPE_ARRAY
    lmp.command("run 0 post no")        # pair/local and the positions of one step
    pl = lmp.numpy.extract_compute("pl", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)
    ids = lmp.numpy.extract_compute("prl", LMP_STYLE_LOCAL, LMP_TYPE_ARRAY).astype(int)
    nlocal = lmp.extract_global("nlocal")
    x = lmp.numpy.extract_atom("x")[:nlocal]
    tag = lmp.numpy.extract_atom("id")[:nlocal]
    typ = lmp.numpy.extract_atom("type")[:nlocal]
    index = np.zeros(tag.max() + 1, dtype=int)
    index[tag] = np.arange(nlocal)
    i, j = index[ids[:, 0]], index[ids[:, 1]]
    xi, yi = x[i, 0], x[i, 1]
    dx = x[j, 0] - xi
    dx -= width * np.round(dx / width)          # minimum image along the periodic x
    dy = x[j, 1] - yi
    fx, fy = pl[:, 1], pl[:, 2]                 # the force on i from j
    soil = (typ[i] == 1) & (typ[j] == 1)
    res = []
    for xe, s in edges:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(dx != 0, (xe - xi) / dx, -1.0)
        cross = (t > 0) & (t < 1)
        ycross = yi + t * dy
        on_support = s * (xi - xe) < 0
        fx_sup, fy_sup = np.where(on_support, fx, -fx), np.where(on_support, fy, -fy)
        tension = s * fx_sup
        ss = cross & soil
        yc = ycross[ss].mean()
        res.append(dict(M=float(np.sum(tension[ss] * (ycross[ss] - yc))), N=float(np.sum(tension[ss])),
                        V=float(np.sum(fy_sup[cross])), yc=float(yc), npairs=int(ss.sum())))
    return res


def both_edges(xmid, gap):
    """The two gap edges as (x_e, side of the span)."""
    return [(xmid - gap / 2, +1), (xmid + gap / 2, -1)]


def mean_moment(sections):
    """The two edges' mean moment (they bend alike; their difference is the packing's asymmetry)."""
    return statistics.mean(s["M"] for s in sections)


def layer_height(lmp):
    """The highest soil particle above the obstacle's top row (y = 0): studies/tension.py's H."""
    lmp.command("variable hsoil equal bound(soil,ymax)")
    return lmp.extract_variable("hsoil", None, 0)


def span_weight(lmp, xmid, gap, m, g):
    """Weight of the soil between the gap edges."""
    lmp.command("variable nspan equal count(soil,gapspan)")
    lmp.command(f"region gapspan block {xmid - gap / 2!r} {xmid + gap / 2!r} INF INF INF INF units box")
    return lmp.extract_variable("nspan", None, 0) * m * g


def static_test(restart, params, gap, log, drag=0.5):
    """Static moments at the gap's edges, before and after the removal, at rest under drag."""
    W, g, dt, m, D = (float(params[k]) for k in ("box_width", "g", "dt", "m", "D"))
    xmid = W / 2
    lmp = open_state(restart, log, D, g, dt, drag)
    edges = both_edges(xmid, gap)
    ke_start = lmp.extract_variable("kea", None, 0)
    # at rest on the whole obstacle first (the deck's state at t_remove is, to KE/atom ~1e-13)
    pre_steps = settle(lmp)
    before = section_forces(lmp, edges, W)
    H = layer_height(lmp)
    remove_gap(lmp, xmid, gap)
    lmp.command("run 0")
    steps = settle(lmp)
    after = section_forces(lmp, edges, W)
    weight = span_weight(lmp, xmid, gap, m, g)
    broken = lmp.extract_compute("net", 0, 1)[1]
    lmp.close()
    return dict(D=D, KE_start=ke_start, H=H, M_before=mean_moment(before), M=mean_moment(after), before=before, after=after,
                settle_steps=pre_steps + steps, span_weight=weight,
                weight_carried=-(after[0]["V"] + after[1]["V"]) / weight, broken=broken)


def dynamic_test(restart, params, gap, log, duration, deck_window, every=10):
    """M(t) after the sudden removal, undamped, for ``duration`` (time units).

    The peak of |M| and its time over the whole run and over the deck's own window
    (t_end - t_remove, ``deck_window``): an undamped span keeps ringing, and beating modes
    can raise |M| after the deck has stopped.
    """
    W, g, dt = (float(params[k]) for k in ("box_width", "g", "dt"))
    xmid = W / 2
    lmp = open_state(restart, log, float(params["D"]), g, dt)
    edges = both_edges(xmid, gap)
    before = section_forces(lmp, edges, W)
    remove_gap(lmp, xmid, gap)
    lmp.command("run 0")
    t, M = [0.0], [mean_moment(before)]
    for k in range(int(round(duration / dt / every))):
        lmp.command(f"run {every} pre no post no")
        t.append((k + 1) * every * dt)
        M.append(mean_moment(section_forces(lmp, edges, W)))
    broken = lmp.extract_compute("net", 0, 1)[1]
    lmp.close()
    k = int(np.argmax(np.abs(M)))
    n = int(np.searchsorted(t, deck_window, side="right"))
    kd = int(np.argmax(np.abs(M[:n])))
    return dict(M_before=M[0], M_peak=abs(M[k]), t_peak=t[k], M_peak_deck=abs(M[kd]), t_peak_deck=t[kd],
                broken=broken, t=t, M=M)


def sigma(M, H):
    """The largest bending stress of a beam of thickness H under the moment M, 6 M / H^2."""
    return 6 * M / H ** 2


def measure(work, size, seed, gaps, window, D=1.0):
    """Every gap's static and dynamic moments for one packing, from the deck's state at D."""
    restart, params = removal_state(work, size, seed, D)
    rows = []
    for gap in gaps:
        t = time.time()
        tag = f"{size}-{seed}-D{D:g}-{gap}"
        st = static_test(restart, params, gap, work / f"support-static-{tag}.log")
        dy = dynamic_test(restart, params, gap, work / f"support-dynamic-{tag}.log", window,
                          DECK_WINDOW[size])
        H = st["H"]
        row = dict(seed=seed, D=D, gap=gap, H=H, N=int(params["N"]), W=float(params["box_width"]), m=float(params["m"]),
                   g=float(params["g"]), M_before=st["M_before"], M_static=st["M"], M_dynamic=dy["M_peak"],
                   t_peak=dy["t_peak"], sigma_pre=sigma(st["M_before"], H), sigma_static=sigma(st["M"], H),
                   sigma_dynamic=sigma(dy["M_peak"], H), dynamic_factor=dy["M_peak"] / st["M"],
                   sigma_dynamic_deck=sigma(dy["M_peak_deck"], H), t_peak_deck=dy["t_peak_deck"],
                   weight_carried=st["weight_carried"], broken_static=st["broken"], broken_dynamic=dy["broken"],
                   edges_static=[e["M"] for e in st["after"]], edges_before=[e["M"] for e in st["before"]],
                   curve=[dy["t"][::5], dy["M"][::5]])
        rows.append(row)
        print(f"support: seed {seed} D {D:g} gap {gap}: sigma pre {row['sigma_pre']:.4f} static "
              f"{row['sigma_static']:.4f} dynamic {row['sigma_dynamic']:.4f} (t {row['t_peak']:.2f}; to the deck's "
              f"t_end {row['sigma_dynamic_deck']:.4f} at {row['t_peak_deck']:.2f}) D/a^2, "
              f"weight carried {row['weight_carried']:.5f} ({time.time() - t:.0f} s)", flush=True)
    return rows


def split_by_D(rows):
    """Per (seed, gap): the stresses' load part (independent of D) and self-stress part (per unit D).

    The deck forms the network on a packing that lj/cut at eps = D settled under g, so every
    force is (to first order) g times a pattern plus D times the packing's self-stress at no
    load: sigma(D) = sigma_load + D sigma_self, from the runs at D = 1 and D = 2; a run at
    D = 4 (where there is one) tests the straight line.
    """
    by = {}
    for r in rows:
        by.setdefault((r["seed"], r["gap"]), {})[r["D"]] = r
    split = {}
    for key, runs in by.items():
        if 1.0 not in runs or 2.0 not in runs:
            continue
        parts = {}
        for name in ("sigma_static", "sigma_dynamic", "sigma_dynamic_deck"):
            s1, s2 = runs[1.0][name], runs[2.0][name]
            parts[f"{name}_self"], parts[f"{name}_load"] = s2 - s1, 2 * s1 - s2
            if 4.0 in runs:
                predicted = parts[f"{name}_load"] + 4 * parts[f"{name}_self"]
                parts[f"{name}_D4_error"] = (runs[4.0][name] - predicted) / runs[4.0][name]
        split[key] = parts
    return split


def write_table(path, tension, support, shear=None, slow=None, shear_slow=None, shear_wide=None):
    """One CSV row per packing: strengths, E_layer, tau and each gap's support stresses."""
    def by_seed(res):
        return {r["seed"]: r for r in res["runs"]} if res else {}
    ten, slo, she = by_seed(tension), by_seed(slow), by_seed(shear)
    she_slow, she_wide = by_seed(shear_slow), by_seed(shear_wide)
    split = split_by_D(support["runs"])
    sup = {}
    for r in support["runs"]:
        if r["D"] == 1.0:
            sup.setdefault(r["seed"], {})[r["gap"]] = r
    gaps = sorted({r["gap"] for r in support["runs"]})
    cols = ["seed", "N", "H", "w", "s1_rate3e-3", "s1_rate3e-4", "E_layer", "tau_1", "tau_1_rate3e-4", "tau_1_band4"]
    parts = ("sigma_static_load", "sigma_static_self", "sigma_dynamic_load", "sigma_dynamic_self",
             "sigma_dynamic_deck_load", "sigma_dynamic_deck_self")
    for g in gaps:
        cols += [f"sigma_pre_{g}", f"sigma_static_{g}", f"sigma_dynamic_{g}", f"t_peak_{g}",
                 f"sigma_dynamic_deck_{g}", f"t_peak_deck_{g}", f"rate_{g}"]
        cols += [f"{p}_{g}" for p in parts]

    def num(value, f="{:.4f}"):
        return "" if value is None else f.format(value)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(cols)
        for seed in sorted(sup):
            one = next(iter(sup[seed].values()))
            E = ten[seed]["E_layer"] if seed in ten else None
            row = [seed, one["N"], num(one["H"]), num(one["N"] * one["m"] * one["g"] / one["W"], "{:.6g}"),
                   num(ten.get(seed, {}).get("sigma_peak")), num(slo.get(seed, {}).get("sigma_peak")),
                   num(E, "{:.3f}"), num(she.get(seed, {}).get("tau")), num(she_slow.get(seed, {}).get("tau")),
                   num(she_wide.get(seed, {}).get("tau"))]
            for g in gaps:
                r = sup[seed].get(g)
                if r is None:
                    row += [""] * (7 + len(parts))
                    continue
                # the support's strain rate in the deck: the stress's rise to its peak within the
                # deck's window, over E_layer, over the time it took
                rise = r["sigma_dynamic_deck"] - r["sigma_pre"]
                rate = rise / E / r["t_peak_deck"] if E and r["t_peak_deck"] > 0 else None
                row += [num(r["sigma_pre"]), num(r["sigma_static"]), num(r["sigma_dynamic"]),
                        num(r["t_peak"], "{:.3f}"), num(r["sigma_dynamic_deck"]), num(r["t_peak_deck"], "{:.3f}"),
                        num(rate, "{:.3g}")]
                row += [num(split.get((seed, g), {}).get(p)) for p in parts]
            out.writerow(row)
    print(f"support: wrote {path} ({len(sup)} packings)")


def summary(rows, gaps):
    """Markdown: every run, then per gap the mean ± sd of each stress at D = 1 and of its parts."""
    def ms(v):
        return f"{statistics.mean(v):.4f} ± {statistics.stdev(v) if len(v) > 1 else 0:.4f} (n = {len(v)})"
    md = ["| seed | D | gap | H | sigma before | sigma static | sigma dynamic | t_peak | sigma dynamic to t_end "
          "| its t_peak | dynamic factor | weight carried | broken (static, dynamic) |",
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    md += [f"| {r['seed']} | {r['D']:g} | {r['gap']} | {r['H']:.3f} | {r['sigma_pre']:.4f} | {r['sigma_static']:.4f} | "
           f"{r['sigma_dynamic']:.4f} | {r['t_peak']:.2f} | {r['sigma_dynamic_deck']:.4f} | {r['t_peak_deck']:.2f} | "
           f"{r['dynamic_factor']:.3f} | {r['weight_carried']:.5f} | "
           f"{r['broken_static']:.0f}, {r['broken_dynamic']:.0f} |" for r in rows]
    split = split_by_D(rows)
    for g in gaps:
        sel = [r for r in rows if r["gap"] == g and r["D"] == 1.0]
        md.append("")
        for name in ("sigma_pre", "sigma_static", "sigma_dynamic", "t_peak", "sigma_dynamic_deck", "t_peak_deck",
                     "dynamic_factor"):
            md.append(f"gap {g}, D = 1: {name} {ms([r[name] for r in sel])}")
        parts = [v for (seed, gap), v in split.items() if gap == g]
        for name in sorted({k for v in parts for k in v}):
            md.append(f"gap {g}: {name} {ms([v[name] for v in parts if name in v])}")
    return md


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_packing_args(ap, "support")
    ap.add_argument("--gaps", default=",".join(map(str, GAPS)), help="gap widths, comma-separated")
    ap.add_argument("--window", type=float, default=90.0,
                    help="dynamic run after the removal (time; 90 is two bending periods at gap 36, small)")
    ap.add_argument("--split", type=int, default=None,
                    help="the D = 2 runs (load and self-stress parts) on the first N seeds (default all)")
    ap.add_argument("--check-D4", type=int, default=3, help="the D = 4 runs (the straight line's test) on the first N seeds")
    ap.add_argument("--quick", action="store_true", help="one seed, gap 24, window 30, at D = 1, 2 and 4")
    ap.add_argument("--table", help="write the per-packing CSV here from --tension, --shear, --support")
    ap.add_argument("--tension", help="studies/tension.py's JSON at the deck's rate (for --table)")
    ap.add_argument("--tension-slow", help="studies/tension.py's JSON at the slow rate (for --table)")
    ap.add_argument("--shear", help="studies/shear.py's JSON at the deck's rate, band 2a (for --table)")
    ap.add_argument("--shear-slow", help="studies/shear.py's JSON at the slow rate (for --table)")
    ap.add_argument("--shear-wide", help="studies/shear.py's JSON with the band 4a (for --table)")
    ap.add_argument("--support", help="this script's JSON (for --table)")
    args = ap.parse_args()
    if args.table:
        def load(p):
            return json.loads(Path(p).read_text()) if p else None
        write_table(args.table, load(args.tension), load(args.support), load(args.shear), load(args.tension_slow),
                    load(args.shear_slow), load(args.shear_wide))
        return 0
    if args.quick:
        args.seeds, args.seed_list, args.gaps, args.window, args.split, args.check_D4 = 1, None, "24", 30.0, 1, 1
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    gaps = [float(g) if "." in g else int(g) for g in args.gaps.split(",")]
    seeds = seeds_of(args)
    n_split = len(seeds) if args.split is None else args.split
    rows = []
    for k, seed in enumerate(seeds):
        for D in (1.0, 2.0, 4.0):
            if D == 1.0 or (D == 2.0 and k < n_split) or (D == 4.0 and k < min(n_split, args.check_D4)):
                rows += measure(out, args.size, seed, gaps, args.window, D)
        # the runs so far, in case a later one fails (minutes of runs per seed)
        (out / "support-partial.json").write_text(json.dumps(dict(size=args.size, gaps=gaps, runs=rows)))
    res = dict(size=args.size, gaps=gaps, window=args.window, b_unbreakable=B_UNBREAKABLE, runs=rows)
    md = [f"size {args.size}, g = {rows[0]['g']}, dynamic window {args.window}; "
          "sigma = 6 M / H^2 in D/a^2 (mean of the two edges)", ""] + summary(rows, gaps)
    write_results(out, "support", res, md)
    # physics: the sections carry the span's weight (equilibrium, to the residual motion); the
    # static test breaks nothing (b = 1.5 a); a sudden load overshoots its static response by a
    # factor of 1-2.5 for an undamped elastic beam (gap 12, about H, is no beam: its moment is
    # near zero and its factor is not bounded); sigma(D) is a straight line in D to 10 %
    values = {}
    for r in rows:
        name = f"seed {r['seed']} D {r['D']:g} gap {r['gap']}"
        values[f"{name}: weight carried by the sections"] = (r["weight_carried"], 0.99, 1.01)
        values[f"{name}: bonds broken in the static test"] = (r["broken_static"], 0, 0)
        if r["gap"] >= 24:
            values[f"{name}: dynamic factor"] = (r["dynamic_factor"], 1.0, 3.0)
    for (seed, gap), parts in split_by_D(rows).items():
        if gap >= 24 and "sigma_static_D4_error" in parts:
            values[f"seed {seed} gap {gap}: static sigma at D = 4 off the line in D"] = (
                parts["sigma_static_D4_error"], -0.1, 0.1)
    return report_check(out, "support", values)


if __name__ == "__main__":
    sys.exit(main())
