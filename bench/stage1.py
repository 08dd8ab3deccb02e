"""Stage 1 (stacking) of inputs/soil_layer.in: each way of making it cheaper, side by side.

    scripts/with-lammps FLAVOR python bench/stage1.py [--sizes small,default] [--seeds 3]
                                                       [--repeats 3] [--large NP] [--out DIR]
                                                       [--quick]

--quick (the suite's smoke test): size small, one seed, one repeat, the variants dt_stack
0.005, 0.02 and drag x0.5 only.

Stage 1's loop time against stage 2's, with packings as good. For each
size and jitter seed, every variant of stage 1 is run by the deck itself (`-var stage 1`
into a fresh cache, with the variant's -var), the variants interleaved within each repeat
(the machine is shared: compare ratios, never absolute seconds). Variants:

* dt_stack 0.005: the stage-2 step, which stage 1 used before (its trajectory is the old
  deck's, bit for bit); 0.01; 0.02 (shipped: 0.4 of the stage-1 bound, at most 0.02); 0.04;
* drag x0.5 and x2 at dt_stack 0.02: the deck's drag is the critical damping of the
  layer's slowest mode; is that the fastest?
* loose 1.12, jitter 0.07 at dt_stack 0.02: the densest start lattice that the deck admits
  (its pairs start beyond the cutoff, none closer than 0.9 a), a shorter fall.

Each packing is measured: relative density (the deck's line), the obstacle's reaction
against the weight, mean soil-soil coordination of the lj/break network it forms, and its
tensile strength (studies/tension.py). For the old and the shipped step, stage 2 of the three
presets runs on every packing: broken fraction and sag at t_end, and stage 2's own loop
time (strong preset: no stage 2a) for the ratio stage 1 / stage 2.

Two alternatives that are not deck variants are measured on the shipped packing, the same
task side by side: relaxing the packing after a change of gravity g -> stack_factor g (the
reverse of stage 1b) by the deck's damped dynamics to its rest criterion, and by
`min_style fire` to the same precision of the reaction. And the rest criterion "reaction =
weight" is read from stage 1a's thermo trace: when it would have stopped, and whether the
packing still moved afterwards.

Writes DIR/stage1-<lammps version>.{json,md} (default DIR = build/stage1).
"""

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

from ljbreak.lab.common import REPO, new_lmp, parse_runs, report_check, run_deck
from ljbreak.lab.packing import SEEDS, tension, thermo_rows
from ljbreak.logio import log_text

SIZES = {"small": 0.5, "default": 1.0}
SHIPPED = "dt_stack 0.02 (shipped)"
BEFORE = "dt_stack 0.005 (before)"
PRESETS = {"weak": 0.2, "medium": 0.7, "strong": 1.0}


def default_drag(scale):
    """The deck's drag, pi m c_t / H_eff with c_t = sqrt(27 D_stack / m)."""
    h = math.sqrt(3) / 2
    return math.pi * math.sqrt(27) / (round(20 * scale / h) * h)


def variants(scale):
    drag = default_drag(scale)
    return {BEFORE: dict(dt_stack="0.005"),
            "dt_stack 0.01": dict(dt_stack="0.01"),
            SHIPPED: {},
            "dt_stack 0.04": dict(dt_stack="0.04"),
            "drag x0.5": dict(drag=f"{drag / 2:.4g}"),
            "drag x2": dict(drag=f"{drag * 2:.4g}"),
            "loose 1.12": dict(loose="1.12", jitter="0.07")}


def stage1(work, size, seed, name, extra, tag):
    """One stage-1 run of the deck into its own cache; its loop times and packing."""
    d = work / size / f"{name.split(' (')[0].replace(' ', '_')}-{seed}-{tag}"
    d.mkdir(parents=True, exist_ok=True)
    run = run_deck(dict(stage=1, size=size, seed=seed, outdir=d / "out", cache=d / "cache", **extra),
                   d.with_suffix(".log"), timeout=3600)
    text = log_text(d / "out" / "log.lammps")
    runs = parse_runs(text)
    record = run.record
    if run.rc != 0 or len(runs) != 2 or not record.stage1:
        return dict(ok=False, rc=run.rc, error=run.out[-300:])
    rest = record.rest("1b")
    return dict(ok=True, loop=sum(r["loop"] for r in runs), steps=sum(r["steps"] for r in runs),
                steps_1a=runs[0]["steps"], steps_1b=runs[1]["steps"], density=record.last("packing")["density"],
                react_1b=abs(rest["reaction"] - rest["weight"]) / rest["weight"],
                restart=record.stage1, cache=str(d / "cache"), trace_1a=stage1a_trace(text), wall=run.wall)


def stage1a_trace(text):
    """(step, window-mean KE/N, c_fobs) of stage 1a's thermo block (the first that settles)."""
    rows = thermo_rows(text, "v_kewin", first=True)
    return [(r[0], r[4], r[5]) for r in rows]


def stage2(work, size, seed, cache, preset, tag, extra):
    """Stage 2 of a preset from a cached packing; its result and stage-2 loop time."""
    d = work / size / f"s2-{preset}-{seed}-{tag}"
    d.parent.mkdir(parents=True, exist_ok=True)
    run = run_deck(dict(stage=2, size=size, seed=seed, preset=preset, dump_bonds="no", outdir=d, cache=cache,
                        **extra), d.with_suffix(".log"), timeout=3600)
    if run.rc != 0:
        return dict(ok=False, error=run.out[-300:])
    text = log_text(d / "log.lammps")
    record = run.record
    return dict(ok=True, loop=sum(r["loop"] for r in parse_runs(text)),
                coordination=record.last("network")["coordination"],
                broken_fraction=record.result["broken_fraction"], sag=record.result["sag"])


def coordination(restart):
    """Mean soil-soil coordination of the lj/break network that forms on a packing."""
    lmp = new_lmp()
    lmp.commands_string(f"""
read_restart {restart}
group soil type 1
group obstacle type 2
neigh_modify exclude type 2 2
pair_style lj/break
pair_coeff * * 1.0 1.0
compute dmg all lj/break/atom
compute zs soil reduce sum c_dmg[1]
compute zo obstacle reduce sum c_dmg[1]
thermo_style custom step c_zs c_zo
run 0
""")
    lmp.command("variable ns equal count(soil)")
    z = (lmp.extract_compute("zs", 0, 0) - lmp.extract_compute("zo", 0, 0)) / lmp.extract_variable("ns", None, 0)
    lmp.close()
    return z


RELAX = """
read_restart {restart}
group soil type 1
group obstacle type 2
neighbor 0.3 bin
neigh_modify every 1 delay 0 check yes exclude type 2 2
fix e2d all enforce2d
timestep {dt}
compute fobs obstacle reduce sum fy
"""


def relax_dynamics(restart, g, drag, dt, nwin, ke_rest=1e-12):
    """Damped dynamics to the deck's rest criterion after gravity g -> g_new; loop, steps, error."""
    lmp = new_lmp()
    lmp.commands_string(RELAX.format(restart=restart, dt=dt) + f"""
variable step0 equal $(step)
compute kes soil ke
variable nsoil equal count(soil)
fix nve soil nve
fix drag soil viscous {drag}
fix grav soil gravity {g} vector 0 -1 0
fix kewin soil ave/time 10 {nwin // 10} {nwin} c_kes
variable kewin equal f_kewin/v_nsoil
fix rest soil halt {nwin} v_kewin < {ke_rest} error continue
thermo_style custom step v_kewin c_fobs
thermo {nwin}
run 1000000
""")
    return _relax_result(lmp, g)


def relax_fire(restart, g, dt, ftol):
    """min_style fire (obstacle held by setforce) to a force-norm tolerance, same task (m = 1)."""
    lmp = new_lmp()
    lmp.commands_string(RELAX.format(restart=restart, dt=dt) + f"""
variable step0 equal $(step)
variable nsoil equal count(soil)
fix hold obstacle setforce 0 0 0
fix grav soil addforce 0 {-g!r} 0
fix_modify grav energy yes
min_style fire
thermo 1000
minimize 0 {ftol} 1000000 10000000
unfix hold
""")
    return _relax_result(lmp, g)


def _relax_result(lmp, g):
    lmp.command("variable reaction equal -c_fobs")
    lmp.command("thermo_style custom step c_fobs")
    lmp.command("run 0")
    reaction = lmp.extract_variable("reaction", None, 0)
    weight = lmp.extract_variable("nsoil", None, 0) * g
    steps = lmp.extract_global("ntimestep") - lmp.extract_variable("step0", None, 0)
    lmp.close()
    return dict(reaction_error=abs(reaction - weight) / weight, iterations=steps)


def timed(fn, *args):
    t = time.perf_counter()
    r = fn(*args)
    r["time"] = time.perf_counter() - t
    return r


def reaction_criterion(trace, weight, tol=1e-3):
    """The first thermo step of 1a after which |reaction - weight| < tol weight for good,
    and the largest window-mean KE/N after it (did the packing still move?)."""
    k = len(trace)
    while k > 0 and abs(-trace[k - 1][2] - weight) < tol * weight:
        k -= 1
    if k >= len(trace):
        return None
    later = [row[1] for row in trace[k + 1:]]
    return dict(step=trace[k][0], of=trace[-1][0], ke_after=max(later) if later else None)


def stats(values):
    v = [x for x in values if x is not None]
    if not v:
        return None
    return dict(mean=statistics.mean(v), sd=statistics.stdev(v) if len(v) > 1 else 0.0, n=len(v), values=v)


def bench_size(work, size, seeds, repeats, quality_all):
    scale = SIZES[size]
    var = variants(scale) if quality_all else {k: v for k, v in variants(scale).items()
                                               if k in (BEFORE, SHIPPED, "drag x0.5")}
    runs = {name: {s: [] for s in seeds} for name in var}
    for rep in range(repeats):
        for seed in seeds:
            for name, extra in var.items():
                r = stage1(work, size, seed, name, extra, rep)
                if r["ok"] and name in (BEFORE, SHIPPED):      # stage 2 side by side with it
                    r["stage2_loop"] = stage2(work, size, seed, r["cache"], "strong", f"{name.split()[1]}-{rep}",
                                              extra)["loop"]
                runs[name][seed].append(r)
                print(f"stage1: {size} seed {seed} rep {rep} {name}: "
                      + (f"{r['steps']} steps, loop {r['loop']:.2f} s, density {r['density']:.4f}" if r["ok"]
                         else f"FAILED rc {r['rc']}"), flush=True)
    out = {}
    g = 0.01 / scale
    for name in var:
        first = {s: runs[name][s][0] for s in seeds if runs[name][s][0]["ok"]}
        best = {s: min(r["loop"] for r in runs[name][s] if r["ok"]) for s in first}
        ratio = [best[s] / min(r["loop"] for r in runs[SHIPPED][s]) for s in first]
        row = dict(failed=len(seeds) - len(first), loop=stats(list(best.values())),
                   ratio_to_shipped=stats(ratio), steps=stats([r["steps"] for r in first.values()]),
                   steps_1a=stats([r["steps_1a"] for r in first.values()]),
                   density=stats([r["density"] for r in first.values()]),
                   react_1b=stats([r["react_1b"] for r in first.values()]),
                   coordination=stats([coordination(r["restart"]) for r in first.values()]))
        strengths = []
        for s, r in first.items():
            strengths.append(tension(r["restart"], work / size / f"tension-{name.split(' (')[0].replace(' ', '_')}-{s}.log")["sigma_peak"])
        row["strength"] = stats(strengths)
        crit = [reaction_criterion(r["trace_1a"], len_soil(size) * g * 10) for r in first.values()]
        row["reaction_stop"] = [c for c in crit if c]
        if name in (BEFORE, SHIPPED):
            row["presets"] = {}
            for preset in PRESETS:
                res = [stage2(work, size, s, first[s]["cache"], preset, name.split()[1], var[name]) for s in first]
                row["presets"][preset] = dict(broken_fraction=stats([r.get("broken_fraction") for r in res]),
                                              sag=stats([r.get("sag") for r in res]))
            s2loop = {s: min(r["stage2_loop"] for r in runs[name][s] if r["ok"]) for s in first}
            row["stage2_loop"] = stats(list(s2loop.values()))
            row["stage1_over_stage2"] = stats([best[s] / s2loop[s] for s in first])
        out[name] = row
        print(f"stage1: {size} {name}: done", flush=True)
    # relaxation only: damped dynamics against FIRE, on the shipped packings, interleaved
    relax = {"dynamics": [], "fire": []}
    dt, nwin = 0.02, 10 * round(4 * round(20 * scale / (math.sqrt(3) / 2)) * math.sqrt(3) / 2 / math.sqrt(27) / 0.02 / 10)
    for rep in range(repeats):
        for s in seeds:
            restart = runs[SHIPPED][s][0]["restart"]
            relax["dynamics"].append(timed(relax_dynamics, restart, 10 * g, default_drag(scale), dt, nwin))
            relax["fire"].append(timed(relax_fire, restart, 10 * g, dt, 1e-5 * len_soil(size) ** 0.5 * g))
    out["relax"] = {k: dict(time=stats([r["time"] for r in v]), iterations=stats([r["iterations"] for r in v]),
                            reaction_error=stats([r["reaction_error"] for r in v])) for k, v in relax.items()}
    out["relax"]["fire_over_dynamics"] = stats([f["time"] / d["time"] for f, d in zip(relax["fire"], relax["dynamics"])])
    return out


def bench_large(work, nprocs):
    """The large size, shipped stage 1 only (the old one took 14.2 min on 2 ranks), against a
    6,000-step slice of its stage 2 from the same packing: stage-2 loop per step x its steps."""
    d = work / "large"
    d.mkdir(parents=True, exist_ok=True)
    common = dict(size="large", cache=d / "cache")
    run = run_deck(dict(common, stage=1, outdir=d / "s1"), d / "s1.log", timeout=7200, nprocs=nprocs)
    if run.rc != 0:
        return dict(ok=False, error=run.out[-300:])
    wall1 = run.wall
    runs1 = parse_runs(log_text(d / "s1" / "log.lammps"))
    print(f"stage1: large stage 1: {sum(r['steps'] for r in runs1)} steps, {wall1:.0f} s", flush=True)
    t_end = 20 + 10                                  # 6,000 steps at dt 0.005, 2,000 of them after the removal
    run = run_deck(dict(common, stage=2, t_end=t_end, restart_dt=0, dump_dt=t_end, outdir=d / "s2"),
                   d / "s2.log", timeout=7200, nprocs=nprocs)
    if run.rc != 0:
        return dict(ok=False, error=run.out[-300:])
    runs2 = [r for r in parse_runs(log_text(d / "s2" / "log.lammps")) if r["steps"]]
    per_step = sum(r["loop"] for r in runs2) / sum(r["steps"] for r in runs2)
    full_steps = round((20 + 100 * 5) / 0.005)
    res = dict(ok=True, nprocs=nprocs, stage1_steps=sum(r["steps"] for r in runs1),
               stage1_loop=sum(r["loop"] for r in runs1), stage2_steps=full_steps,
               stage2_loop_estimate=per_step * full_steps)
    res["stage1_over_stage2"] = res["stage1_loop"] / res["stage2_loop_estimate"]
    return res


def len_soil(size):
    scale = SIZES[size]
    return round(20 * scale / (math.sqrt(3) / 2)) * round(200 * scale)


def fmt(st, f="{:.3g}"):
    if not st:
        return "—"
    return f"{f.format(st['mean'])} ± {f.format(st['sd'])}" if st["n"] > 1 else f.format(st["mean"])


def markdown(res):
    L = [f"LAMMPS {res['lammps']}, {res['machine']}, {res['date']}; seeds {res['seeds']}, "
         f"{res['repeats']} interleaved repeats (loop: best of them per seed; mean ± sd over seeds)", ""]
    for size, rows in res["sizes"].items():
        L += [f"### {size}", "",
              "| variant | stage-1 steps | loop ÷ shipped | density | coordination | reaction error 1b | tensile strength (D/a²) |",
              "|---|---|---|---|---|---|---|"]
        for name, r in rows.items():
            if name == "relax":
                continue
            L.append(f"| {name}{' (' + str(r['failed']) + ' failed)' if r['failed'] else ''} | {fmt(r['steps'], '{:.0f}')} | "
                     f"{fmt(r['ratio_to_shipped'], '{:.2f}')} | {fmt(r['density'], '{:.4f}')} | "
                     f"{fmt(r['coordination'], '{:.3f}')} | {fmt(r['react_1b'], '{:.1e}')} | {fmt(r['strength'], '{:.3f}')} |")
        L += ["", "| variant | stage 1 ÷ stage 2 (loop, strong) | " + " | ".join(
            f"{p} broken fraction | {p} sag" for p in PRESETS) + " |", "|---|---|" + "---|---|" * len(PRESETS)]
        for name in (BEFORE, SHIPPED):
            r = rows[name]
            L.append(f"| {name} | {fmt(r['stage1_over_stage2'], '{:.2f}')} | " + " | ".join(
                f"{fmt(r['presets'][p]['broken_fraction'], '{:.4f}')} | {fmt(r['presets'][p]['sag'], '{:.2f}')}"
                for p in PRESETS) + " |")
        rl = rows["relax"]
        L += ["", f"Relaxation after g → {10}g on the shipped packing: damped dynamics "
              f"{fmt(rl['dynamics']['iterations'], '{:.0f}')} steps (reaction error {fmt(rl['dynamics']['reaction_error'], '{:.1e}')}), "
              f"FIRE {fmt(rl['fire']['iterations'], '{:.0f}')} iterations (reaction error {fmt(rl['fire']['reaction_error'], '{:.1e}')}); "
              f"FIRE time ÷ dynamics time {fmt(rl['fire_over_dynamics'], '{:.2f}')}.", ""]
        for name in (BEFORE, SHIPPED):
            rs = rows[name]["reaction_stop"]
            if rs:
                L.append(f"Rest criterion 'reaction = weight to 1e-3' ({name}): it holds from step "
                         + ", ".join(f"{c['step']:.0f} of {c['of']:.0f} (largest window-mean KE/N after it {c['ke_after']:.1e})" for c in rs) + ".")
        L.append("")
    lg = res.get("large")
    if lg and lg["ok"]:
        L += ["### large", "", f"{lg['nprocs']} ranks: stage 1 {lg['stage1_steps']} steps in {lg['stage1_loop']:.0f} s "
              f"loop; stage 2 {lg['stage2_steps']} steps, {lg['stage2_loop_estimate']:.0f} s loop (estimated from a "
              f"6,000-step slice of the same run); stage 1 ÷ stage 2 = {lg['stage1_over_stage2']:.2f}", ""]
    return "\n".join(L)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="small,default")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--large", type=int, default=0, metavar="NP",
                    help="also the large size on NP ranks (about 10 min on 2 ranks)")
    ap.add_argument("--out", default=str(REPO / "build" / "stage1"))
    ap.add_argument("--quick", action="store_true", help="small, 1 seed, 1 repeat, 3 variants")
    args = ap.parse_args()
    if args.quick:
        args.sizes, args.seeds, args.repeats = "small", 1, 1
    work = Path(args.out)
    work.mkdir(parents=True, exist_ok=True)
    import platform
    from lammps import lammps
    version = lammps(cmdargs=["-log", "none", "-screen", "none"]).version()
    seeds = list(SEEDS[:args.seeds])
    t0 = time.time()
    res = dict(lammps=version, machine=f"{platform.node()} ({__import__('os').cpu_count()} cores, shared)",
               date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), seeds=seeds, repeats=args.repeats, sizes={})
    for size in filter(None, args.sizes.split(",")):
        res["sizes"][size] = bench_size(work, size, seeds, args.repeats if size == "small" else 1,
                                        size == "small" and not args.quick)
    if args.large:
        res["large"] = bench_large(work, args.large)
    res["wall"] = time.time() - t0
    (work / f"stage1-{version}.json").write_text(json.dumps(res, indent=1))
    md = markdown(res)
    (work / f"stage1-{version}.md").write_text(md)
    print(md)
    print(f"stage1: {res['wall']:.0f} s")
    return report_check(work, "stage1", *expected(res))


def expected(res):
    """Every variant stacked every seed; its packing at rest (reaction = weight within 1e-4),
    as dense as a stacked packing is (0.7-1 of a perfect one: docs/soil_layer.md gives
    about 0.87), with 3-6 bonds per particle and a tensile strength below the ideal
    lattice's 4.05 D/a^2; the presets' broken fractions are fractions; stage 1 costs more
    than nothing and less than 100 stage 2s."""
    values, failed = {}, []
    for size, rows in res["sizes"].items():
        for name, row in rows.items():
            if name == "relax":
                continue
            tag = f"{size} {name}"
            if row["failed"]:
                failed.append(f"{tag}: {row['failed']} seed(s) failed")
            mean = lambda key: (row.get(key) or {}).get("mean")  # noqa: E731
            values[f"{tag}: density"] = (mean("density"), 0.7, 1.0)
            values[f"{tag}: |reaction - weight| / weight"] = (mean("react_1b"), 0.0, 1e-4)
            values[f"{tag}: coordination"] = (mean("coordination"), 3.0, 6.0)
            values[f"{tag}: strength (D/a^2)"] = (mean("strength"), 1e-3, 4.06)
            for preset, p in row.get("presets", {}).items():
                values[f"{tag}: {preset} broken fraction"] = ((p["broken_fraction"] or {}).get("mean"), 0.0, 1.0)
            if "stage1_over_stage2" in row:
                values[f"{tag}: stage 1 / stage 2"] = (mean("stage1_over_stage2"), 1e-3, 100.0)
        for k in ("dynamics", "fire"):
            values[f"{size} relax {k}: reaction error"] = (
                (rows["relax"][k]["reaction_error"] or {}).get("mean"), 0.0, 1e-2)
    return values, failed


if __name__ == "__main__":
    sys.exit(main())
