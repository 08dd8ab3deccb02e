"""The first regime study: the map over D and gap/H against strength theory, and what a means.

    scripts/with-lammps debian python studies/regime.py map|map-a1.4|map-default|a-paper|a-scaled|all|map-quick [-j 2]
                                                      [--out DIR]
                                                      [--docs]

Each study is one sweep file in inputs/sweeps/, run by `python -m ljbreak sweep` into
DIR/<study> (resumable: run the command again), then tabulated and drawn from its
results.csv and series.npz. --docs writes the figures into docs/ (else into DIR).

map (regime_map_small.toml): outcome by single bonds (intact: no bond broke, cracked: some
  did, broke-through: results.csv's crack_outcome; :func:`bond_outcome`) over D x gap at the small size, 3 stage-1 seeds per cell. The
  boundary from strength: the layer, clamped at the supports (docs/beam.md: the bonded
  support acts as a clamp 0.39 H beyond the gap edge, L = gap + 0.78 H), carries its weight
  per length w = N m g / W with the largest bending stress sigma = w L^2 / (2 H^2) at the
  supports; it breaks when sigma reaches the packing's tensile strength, D times the
  strength at D = 1 measured by studies/tension.py on the sweep's own packings (stress scales
  with D at fixed packing geometry). So D_crit = w L^2 a^2 / (2 H^2 s_1) (s_1 in D/a^2); the sudden removal
  loads it dynamically, up to twice the static stress: 2 D_crit. H is the stacked thickness.
map-a1.4 (regime_map_a1.4_small.toml): the same map at a = 1.4 with D ~ a^2, m ~ a^2, drawn
  over D/a^2.
map-default (regime_map_default.toml): the intact/cracked boundary (gap/H = 1-3) at the
  default size, twice the small one (the deck's g ~ 1/size keeps D_crit the small map's).
a-paper (a_paper_small.toml): a in {0.5, 0.7, 1, 1.4} at D = m = 1.
a-scaled (a_scaled_small.toml): the same a with D = D_stack = m = a^2 (E, density and
  ideal strength fixed, fracture energy per crack length ~ a).
map-quick (regime_map_quick.toml): the suite's smoke test, 4 runs of the map's pipeline (not
  part of "all").
"""

import csv
import json
import math
import statistics
import subprocess
import sys
import time

from ljbreak.lab.common import REPO, report_check, study_args
from ljbreak import boundary
from ljbreak.table import upgrade_row
from ljbreak.lab.packing import tension

SWEEPS = REPO / "inputs" / "sweeps"
STUDIES = {"map": "regime_map_small.toml", "map-a1.4": "regime_map_a1.4_small.toml",
           "map-default": "regime_map_default.toml",
           "a-paper": "a_paper_small.toml", "a-scaled": "a_scaled_small.toml"}
QUICK = {"map-quick": "regime_map_quick.toml"}
OUTCOMES = {"intact": "tab:green", "cracked": "tab:orange", "broke-through": "tab:red"}
CLAMP_OFFSET = 0.39          # docs/beam.md: the bonded support's clamp beyond the gap edge, in H
SIZES = {"small": dict(W=100, H=10, g=0.02), "default": dict(W=200, H=20, g=0.01)}   # the deck's


def run_sweep(out, study, jobs):
    folder = out / study
    t = time.time()
    rc = subprocess.run([sys.executable, "-m", "ljbreak", "sweep", str(folder), "--file",
                         str(SWEEPS / {**STUDIES, **QUICK}[study]), "-j", str(jobs), "--no-report"]).returncode
    return folder, time.time() - t, rc


def bond_outcome(row):
    """The regime map's label of a run, by single bonds: ``intact`` (no bond broke), ``broke-through``
    (results.csv's crack_outcome), else ``cracked`` (older results.csv called it
    ``outcome``)."""
    if row.get("any_bond_broken") == "no":
        return "intact"
    return "broke-through" if row.get("crack_outcome") == "broke-through" else "cracked"


def table(folder):
    """The sweep's results.csv (old or new column names), each row with its ``outcome``
    (:func:`bond_outcome`; an older table has it already)."""
    with open(folder / "results.csv", newline="") as f:
        raw = list(csv.DictReader(f))
    return [{**upgrade_row(r), "outcome": r.get("outcome") or
             (bond_outcome(upgrade_row(r)) if r.get("status") == "ok" else "")} for r in raw]


def num(row, key):
    try:
        return float(row[key])
    except (KeyError, ValueError):
        return None


def mean_sd(values):
    v = [x for x in values if x is not None]
    if not v:
        return None, None
    return statistics.mean(v), (statistics.stdev(v) if len(v) > 1 else 0.0)


def packing_strength(folder, a, D_stack):
    """Tensile strength in units of D/a^2 (measured at D = D_stack) and stacked thickness of
    the sweep's cached packings."""
    res = []
    for restart in sorted((folder / "stage1-cache").glob("stage1-*.restart")):
        r = tension(restart, folder / f"tension-{restart.stem[-40:]}.log", D=D_stack, a=a)
        res.append((r["sigma_peak"] * a * a / D_stack, r["height"]))
    return res


def map_study(folder, figdir, tag):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    rows = [r for r in table(folder) if r["status"] == "ok"]
    a, m, D_stack = (float(rows[0].get(k) or 1.0) for k in ("a", "m", "D_stack"))
    size = rows[0]["size"]
    geo = SIZES[size]
    strengths = packing_strength(folder, a, D_stack)
    s1, s1_sd = mean_sd([s for s, _ in strengths])
    Hs, _ = mean_sd([h for _, h in strengths])
    nx, rows_n = round(geo["W"] / a), round(geo["H"] / (a * math.sqrt(3) / 2))
    w = nx * rows_n * m * geo["g"] / (nx * a)           # weight per length N m g / W

    def d_crit(gap):
        L = gap + 2 * CLAMP_OFFSET * Hs
        return w * L * L * a * a / (2 * Hs * Hs * s1)

    Ds = sorted({float(r["D"]) for r in rows})
    gaps = sorted({float(r["gap"]) for r in rows})
    cells = {(float(r["D"]), float(r["gap"])): [] for r in rows}
    for r in rows:
        cells[float(r["D"]), float(r["gap"])].append(r["outcome"])
    fig, ax = plt.subplots(figsize=(7, 5))
    k2 = a * a
    for (D, gap), outs in cells.items():
        for k, o in enumerate(sorted(outs)):
            ax.scatter(gap / geo["H"] + (k - 1) * 0.12, D / k2, s=70, color=OUTCOMES.get(o, "k"), marker="s")
    g = np.linspace(min(gaps) * 0.8, max(gaps) * 1.05, 100)
    ax.plot(g / geo["H"], [d_crit(x) / k2 for x in g], "k-", label="strength theory, first crack (static): D_crit")
    ax.plot(g / geo["H"], [2 * d_crit(x) / k2 for x in g], "k--", label="dynamic (sudden removal): 2 D_crit")
    for o, c in OUTCOMES.items():
        ax.scatter([], [], color=c, marker="s", label=o)
    ax.set_yscale("log")
    ax.set_ylim(min(Ds) / k2 * 0.7, 8)
    ax.set_xlabel("gap / H")
    ax.set_ylabel("bond energy D / a²" if a != 1 else "bond energy D")
    ax.set_title(f"{size} layer (W {geo['W']:g}, H {geo['H']:g}), a = {a:g}, m = {m:g}, {nx * rows_n} particles, 3 packings per "
                 f"cell;\npacking tensile strength {s1:.3f} ± {s1_sd:.3f} D/a²", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", framealpha=0.9)
    fig.tight_layout()
    fig.savefig(figdir / f"regime_{tag}.png", dpi=110)
    plt.close(fig)
    # how well each line separates the intact runs (no bond broke) from the rest, and the
    # runs that broke through from the rest: the fraction of runs on the predicted side
    # and, beside it, the scores that do not reward an unbalanced table (balanced accuracy,
    # MCC), with the baselines such a line must beat (ljbreak.boundary)
    agree, skill = {}, {}
    table_rows = [dict(D=float(r["D"]), gap_over_H=float(r["gap"]) / geo["H"],
                       **{o: r["outcome"] == o for o in ("intact", "broke-through")}) for r in rows]
    for name, factor in (("static", 1), ("dynamic", 2)):
        for regime in ("intact", "broke-through"):
            below = [float(r["D"]) < factor * d_crit(float(r["gap"])) for r in rows]
            predicted = [not b for b in below] if regime == "intact" else below
            s = boundary.scores(predicted, [r[regime] for r in table_rows])
            agree[f"{name}, {regime}"] = s["accuracy"]
            skill[f"{name}, {regime}"] = s
    for regime in ("intact", "broke-through"):
        if len({r[regime] for r in table_rows}) == 2:
            skill.update({f"baseline {regime}: {k}": v for k, v in boundary.baselines(table_rows, regime).items()})
    md = ["| D \\ gap/H | " + " | ".join(f"{x / geo['H']:g}" for x in gaps) + " |",
          "|---|" + "---|" * len(gaps)]
    for D in reversed(Ds):
        md.append(f"| {D:g} | " + " | ".join(
            "".join({"intact": "I", "cracked": "C", "broke-through": "B"}.get(o, "?") for o in sorted(cells.get((D, x), [])))
            for x in gaps) + " |")
    md += ["", "| rule | accuracy | balanced accuracy | MCC |", "|---|---|---|---|"]
    md += [f"| {k} | {v['accuracy']:.3f} | {v['balanced_accuracy']:.3f} | {v['mcc']:.3f} |" for k, v in skill.items()]
    return dict(runs=len(rows), a=a, m=m, D_stack=D_stack, s1=s1, s1_sd=s1_sd, strengths=strengths, H_stacked=Hs, w=w,
                d_crit={f"{x:g}": d_crit(x) for x in gaps}, agreement=agree, skill=skill, table="\n".join(md))


def a_study(folder, figdir, study):
    from ljbreak import figures
    rows = [r for r in table(folder) if r["status"] == "ok"]
    by_a = {}
    for r in rows:
        by_a.setdefault(float(r["a"]), []).append(r)
    import numpy as np
    from ljbreak.series import RunResults

    def elastic_sag(r):
        """Sag 5 time units after the removal: the elastic response, before most breaks."""
        res = RunResults.load(folder / "runs" / r["run_id"] / "series.npz")
        return float(np.interp(res.t_remove + 5, res.thermo_time, res.thermo_sag))

    md = ["| a | D | m | particles | sag at t_remove + 5 | final sag | broken fraction | fragments | first break t | outcomes |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for a in sorted(by_a):
        rs = by_a[a]
        m5, s5 = mean_sd([elastic_sag(r) for r in rs])
        cells = [f"{m5:.3f} ± {s5:.3f}"]
        for key, f in (("final_sag", "{:.2f}"), ("broken_fraction", "{:.4f}"), ("fragments", "{:.1f}"),
                       ("first_break_time", "{:.1f}")):
            m, s = mean_sd([num(r, key) for r in rs])
            cells.append("—" if m is None else f"{f.format(m)} ± {f.format(s)}")
        outs = ", ".join(f"{o} {sum(r['outcome'] == o for r in rs)}" for o in OUTCOMES if any(r["outcome"] == o for r in rs))
        D = rs[0].get("D") or "1"
        m = rs[0].get("m") or "1"
        n = round(10 / (a * math.sqrt(3) / 2)) * round(100 / a)
        md.append(f"| {a:g} | {D} | {m} | {n} | " + " | ".join(cells) + f" | {outs} |")
    first = [folder / "runs" / r["run_id"] for a in sorted(by_a) for r in by_a[a][:1]]
    figures.sweep_panels(first, figdir / f"regime_{study.replace('-', '_')}_snapshots.png", times=[20, 35, 50, 70])
    figures.curves([folder / "runs" / r["run_id"] for r in rows], figdir / f"regime_{study.replace('-', '_')}_curves.png",
                   t_remove=20)
    return dict(runs=len(rows), table="\n".join(md))


def main():
    args, out = study_args(__doc__, "study", [*STUDIES, "all", *QUICK], REPO / "build" / "regime",
                           "write the figures into docs/")
    figdir = REPO / "docs" if args.docs else out
    values, failed = {}, []
    for study in (STUDIES if args.study == "all" else [args.study]):
        folder, wall, rc = run_sweep(out, study, args.j)
        res = (map_study(folder, figdir, study.replace("-", "_").replace(".", "")) if study.startswith("map")
               else a_study(folder, figdir, study))
        res.update(wall=wall, rc=rc, study=study)
        (out / f"{study}.json").write_text(json.dumps(res, indent=1))
        print(f"regime: {study}: {res['runs']} runs ok, sweep {wall:.0f} s (exit {rc})")
        print(res["table"])
        if study.startswith("map"):
            print(f"packing strength s1 = {res['s1']:.4f} ± {res['s1_sd']:.4f}, H = {res['H_stacked']:.3f}; "
                  "runs on the predicted side: " + ", ".join(f"{k} {v:.2f}" for k, v in res["agreement"].items()))
            print("D_crit (static): " + ", ".join(f"gap {k}: {v:.3f}" for k, v in res["d_crit"].items()))
        expected(folder, study, res, values, failed)
    return report_check(out, "regime", values, failed)


def expected(folder, study, res, values, failed):
    """Every run of the sweep ended (exit 0, each row ok) with an outcome of the three; for a
    map, each packing's tensile strength is below the ideal lattice's 4.05 D/a^2, the stacked
    layer at least as thick as a perfect one of its rows and at most 1.5 times it, the
    critical D positive, and each agreement a fraction (ljbreak.lab.common.report_check)."""
    rows = table(folder)
    if res["rc"] != 0:
        failed.append(f"{study}: the sweep exited {res['rc']}")
    failed += [f"{study} {r['run_id']}: {r['status']}" for r in rows if r["status"] != "ok"]
    failed += [f"{study} {r['run_id']}: outcome {r['outcome']!r}" for r in rows
               if r["status"] == "ok" and r["outcome"] not in OUTCOMES]
    if not study.startswith("map"):
        return
    geo = SIZES[rows[0]["size"]]
    H_perfect = round(geo["H"] / (res["a"] * math.sqrt(3) / 2)) * res["a"] * math.sqrt(3) / 2
    for i, (s1, height) in enumerate(res["strengths"]):
        values[f"{study} packing {i}: strength (D/a^2)"] = (s1, 1e-3, 4.06)
        values[f"{study} packing {i}: stacked H / perfect H"] = (height / H_perfect, 0.9, 1.5)
    for gap, d in res["d_crit"].items():
        values[f"{study} gap {gap}: D_crit"] = (d, 1e-6, 1e6)
    for k, v in res["agreement"].items():
        values[f"{study}: agreement {k}"] = (v, 0.0, 1.0)
    for k, v in res["skill"].items():
        values[f"{study}: {k}: balanced accuracy"] = (v["balanced_accuracy"], 0.0, 1.0)
        values[f"{study}: {k}: MCC"] = (v["mcc"], -1.0, 1.0)


if __name__ == "__main__":
    sys.exit(main())
