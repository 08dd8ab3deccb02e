"""Virtual laboratory: tension, unconfined compression and biaxial tests on the deck's 2D
packings, per (D, a), with packing-bootstrap intervals (docs/calibration.md).

    scripts/with-lammps FLAVOR python studies/lab.py [--cases 1:1,3:1,1:2,3:2]
                                                    [--seed-list 1001-1012] [--confining 0.25,0.5,1]
                                                    [--rate 3e-3] [--load 0.02] [--stack-factor 10]
                                                    [--name lab] [--out DIR] [--docs] [--quick]

Each case D:a stacks its own specimens (ljbreak.lab.specimen: the small size made
geometrically similar at D and a, one per jitter seed) and runs on each: uniaxial tension
along x (E, the chord over 0-1 %; E0, the slope over 0-0.2 %; sigma_t, the peak; Poisson's
ratio nu), compression along y between platens at zero lateral stress (UCS) and at each
lateral stress of ``--confining`` (biaxial; D/a²). Stresses are force per length in D/a²
(the dimensionless constants ``ljbreak calibrate`` reads), rates in 1/tau, tau = a sqrt(m/D).

The biaxial peaks give the failure envelope sigma_1 = UCS + q sigma_3 (least squares over
every packing's points), q = (1 + sin phi)/(1 - sin phi), cohesion c = UCS_fit / (2 sqrt q).
Every mean comes with a 95 % percentile interval over resampled packings
(ljbreak.boundary.cluster_bootstrap, seeded, 2000 resamples).

Checks (check.json): E below the ideal lattice's 2C/sqrt(3) = 83.1 D/a² (a packing with
vacancies is softer, never stiffer); sigma_t below the lattice's ideal strength 4.05 D/a²;
0 < nu < 1 (2D, positive for a central-force packing); the axial peak rising with the
lateral stress; and, for the scaling E, sigma ∝ D/a², every case's mean of E, sigma_t and
UCS within 3 combined standard errors of the first case's (the dynamics are exactly
similar, the packings differ only by round-off grown chaotic in stacking).

Writes OUT/NAME_runs.csv (one row per packing and test), OUT/NAME_summary.csv (one row per
case and quantity), OUT/NAME.md (default NAME = lab, OUT = build/lab); --docs writes them to
docs/data/. --load and --stack-factor stack the specimens under another load (the
calibrated scene's), --rate tests at another strain rate.
--quick: the case 1:1, 2 packings, one lateral stress (the suite's smoke test).
"""

import argparse
import csv
import math
import os
import shlex
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from ljbreak.boundary import cluster_bootstrap
from ljbreak.lab.common import REPO, report_check
from ljbreak.lab.lattice import ideal_strength_theory
from ljbreak.lab.packing import parse_seeds
from ljbreak.lab.specimen import RATE, SPECIMEN, compression_test, specimen, tension_test

LATTICE_E = 2 * 72 / math.sqrt(3)          # docs/validation.md: E = 2C/sqrt(3), C = 72 D/a^2
RUN_COLUMNS = ["D", "a", "seed", "test", "confining", "E", "E0", "sigma_t", "nu", "strain_peak", "sigma_1",
               "lateral_at_peak", "broken_at_peak", "height"]
SUMMARY_COLUMNS = ["D", "a", "quantity", "mean", "low", "high", "packings", "unit"]


def parse_cases(text):
    """``1:1,3:1`` -> [(1.0, 1.0), (3.0, 1.0)]: the (D, a) of each case."""
    return [tuple(float(v) for v in part.split(":")) for part in text.split(",")]


def run_case(work, D, a, seeds, confining, rate, stacking):
    """Every test of one case on every packing: rows of RUN_COLUMNS. ``stacking``: the
    stage-1 load m g a / D and stack_factor."""
    rows = []
    load, factor = stacking
    for seed in seeds:
        t0 = time.time()
        stage1 = None if (load, factor) == (SPECIMEN["load"], 10.0) else dict(g=load * D / a, stack_factor=factor)
        restart = specimen(work, seed, D, a, stage1=stage1)
        tag = f"D{D:g}-a{a:g}-{seed}"
        r = tension_test(restart, work / f"tension-{tag}.log", D, a, rate=rate)
        rows.append(dict(D=D, a=a, seed=seed, test="tension", confining=0.0, **r))
        for s3 in [0.0, *confining]:
            c = compression_test(restart, work / f"compression-{tag}-{s3:g}.log", D, a, confining=s3, rate=rate)
            rows.append(dict(D=D, a=a, seed=seed, test="ucs" if s3 == 0 else "biaxial",
                             **{k: v for k, v in c.items() if k != "completed"}))
            if not c["completed"]:
                print(f"lab: {tag}: lateral {s3:g}: no peak within the strain range", file=sys.stderr)
        print(f"lab: D {D:g} a {a:g} seed {seed}: E {r['E']:.2f} sigma_t {r['sigma_t']:.3f} nu {r['nu']:.3f} "
              f"UCS {rows[-1 - len(confining)]['sigma_1']:.3f} D/a^2 ({time.time() - t0:.0f} s)", flush=True)
    return rows


def envelope(rows):
    """Least-squares sigma_1 = ucs + q sigma_3 over the compression rows: (ucs, q, c, phi in deg)."""
    pts = [(r["confining"], r["sigma_1"]) for r in rows if r["test"] in ("ucs", "biaxial")]
    if len({p[0] for p in pts}) < 2:
        raise ValueError("envelope: fewer than two lateral stresses")
    q, ucs = np.polyfit([p[0] for p in pts], [p[1] for p in pts], 1)
    if q <= 0:
        raise ValueError("envelope: the peak does not rise with the lateral stress")
    phi = math.degrees(math.asin((q - 1) / (q + 1)))
    return float(ucs), float(q), float(ucs / (2 * math.sqrt(q))), phi


def mean_of(key, test):
    def statistic(rows):
        return statistics.mean(r[key] for r in rows if r["test"] == test)
    return statistic


def ratio_of_means(rows):
    return mean_of("sigma_1", "ucs")(rows) / mean_of("sigma_t", "tension")(rows)


def quantities(confining):
    """The summary's quantities: name -> (statistic of one case's rows, unit)."""
    q = {"E": (mean_of("E", "tension"), "D/a^2"), "E0": (mean_of("E0", "tension"), "D/a^2"),
         "E_over_lattice": (lambda rows: mean_of("E", "tension")(rows) / LATTICE_E, "1"),
         "sigma_t": (mean_of("sigma_t", "tension"), "D/a^2"),
         "strain_at_sigma_t": (mean_of("strain_peak", "tension"), "1"),
         "nu": (mean_of("nu", "tension"), "1"), "ucs": (mean_of("sigma_1", "ucs"), "D/a^2"),
         "ucs_over_sigma_t": (ratio_of_means, "1"),
         "height": (mean_of("height", "tension"), "a")}
    for s3 in confining:
        q[f"sigma_1_at_{s3:g}"] = (lambda rows, s3=s3: statistics.mean(
            r["sigma_1"] for r in rows if r["test"] == "biaxial" and r["confining"] == s3), "D/a^2")
    if confining:
        q["envelope_q"] = (lambda rows: envelope(rows)[1], "1")
        q["cohesion"] = (lambda rows: envelope(rows)[2], "D/a^2")
        q["friction_angle"] = (lambda rows: envelope(rows)[3], "deg")
    return q


def summarize(rows, cases, confining):
    out = []
    for D, a in cases:
        case = [r for r in rows if (r["D"], r["a"]) == (D, a)]
        for name, (statistic, unit) in quantities(confining).items():
            est, lo, hi, _ = cluster_bootstrap(case, statistic, n=2000, rng=1)
            out.append(dict(D=D, a=a, quantity=name, mean=est, low=lo, high=hi,
                            packings=len({r["seed"] for r in case}), unit=unit))
    return out


def sem(rows, key, test):
    v = [r[key] for r in rows if r["test"] == test]
    return statistics.mean(v), statistics.stdev(v) / math.sqrt(len(v)) if len(v) > 1 else 0.0


def checks(rows, cases, confining):
    strength = ideal_strength_theory("x")[0]["sigma_peak"]
    values = {}
    ref = [r for r in rows if (r["D"], r["a"]) == cases[0]]
    for D, a in cases:
        case = [r for r in rows if (r["D"], r["a"]) == (D, a)]
        tag = f"D {D:g} a {a:g}"
        values[f"{tag}: mean E (D/a^2), below the lattice's"] = (mean_of("E", "tension")(case), 1.0, LATTICE_E)
        values[f"{tag}: mean sigma_t (D/a^2), below the lattice's"] = (mean_of("sigma_t", "tension")(case), 0.01,
                                                                      strength)
        values[f"{tag}: mean nu"] = (mean_of("nu", "tension")(case), 0.0, 1.0)
        if confining:
            rise = mean_of("sigma_1", "biaxial")(case) - mean_of("sigma_1", "ucs")(case)
            values[f"{tag}: mean biaxial peak minus UCS (D/a^2)"] = (rise, 0.0, math.inf)
        if (D, a) != cases[0]:
            for key, test in (("E", "tension"), ("sigma_t", "tension"), ("sigma_1", "ucs")):
                (m1, s1), (m0, s0) = sem(case, key, test), sem(ref, key, test)
                values[f"{tag}: {key} ({test}) minus case {cases[0][0]:g}:{cases[0][1]:g}, in combined "
                       "standard errors"] = ((m1 - m0) / math.hypot(s0, s1), -3.0, 3.0)
    return values


def write_csv(path, rows, columns):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: f"{v:.6g}" if isinstance(v, float) else v for k, v in r.items()})


def markdown(summary, cases, confining, command, wall, version, rate, stacking):
    md = [f"# Virtual laboratory tables (LAMMPS {version})", "",
          f"Written by `{command}` in {wall / 60:.1f} min of one core. Specimens: the deck's small size "
          f"made similar at each D, a (W = {SPECIMEN['W']:g} a, H = {SPECIMEN['H']:g} a, m = 1, "
          f"g = {stacking[0]:g} D/(m a), stack_factor {stacking[1]:g}); rate {rate:g} per tau = a sqrt(m/D). "
          "Means with 95 % "
          "packing-bootstrap intervals; stresses in D/a² (force per length).", "",
          "| quantity | unit | " + " | ".join(f"D = {D:g}, a = {a:g}" for D, a in cases) + " |",
          "|---|---|" + "---|" * len(cases)]
    names = list(dict.fromkeys(r["quantity"] for r in summary))
    for name in names:
        cells = []
        for D, a in cases:
            r = next(s for s in summary if (s["D"], s["a"], s["quantity"]) == (D, a, name))
            cells.append(f"{r['mean']:.4g} [{r['low']:.4g}, {r['high']:.4g}]")
        unit = next(s["unit"] for s in summary if s["quantity"] == name)
        md.append(f"| {name} | {unit} | " + " | ".join(cells) + " |")
    md += ["", f"Lateral stresses of the biaxial tests: {', '.join(f'{s:g}' for s in confining) or 'none'} D/a²; "
           f"ideal lattice E = {LATTICE_E:.2f} D/a²."]
    return md


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default="1:1,3:1,1:2,3:2", help="D:a of each case, comma-separated")
    ap.add_argument("--seed-list", default="1001-1012", help="jitter seeds (the deck's -var seed)")
    ap.add_argument("--confining", default="0.25,0.5,1", help="lateral stresses of the biaxial tests, D/a^2")
    ap.add_argument("--rate", type=float, default=RATE, help="strain rate, per tau")
    ap.add_argument("--load", type=float, default=SPECIMEN["load"],
                    help="stacking load m g a / D of stage 1b (default the small size's 0.02)")
    ap.add_argument("--stack-factor", type=float, default=10.0, help="stage 1a's gravity factor (default 10)")
    ap.add_argument("--out", default=str(REPO / "build" / "lab"))
    ap.add_argument("--name", default="lab", help="the tables' names: NAME_runs.csv, NAME_summary.csv, NAME.md")
    ap.add_argument("--docs", action="store_true", help="write the tables to docs/data/ (lab_*.csv, lab.md)")
    ap.add_argument("--quick", action="store_true", help="case 1:1, 2 packings, one lateral stress")
    args = ap.parse_args()
    if args.quick:
        args.cases, args.seed_list, args.confining = "1:1", "1001-1002", "0.5"
    cases, seeds = parse_cases(args.cases), parse_seeds(args.seed_list)
    confining = [float(s) for s in args.confining.split(",") if s.strip()]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    rows = [r for D, a in cases
            for r in run_case(out, D, a, seeds, confining, args.rate, (args.load, args.stack_factor))]
    summary = summarize(rows, cases, confining)
    import lammps
    version = lammps.lammps(cmdargs=["-log", "none", "-screen", "none"]).version()
    command = (f"scripts/with-lammps {os.environ.get('LJBREAK_FLAVOR', 'FLAVOR')} python studies/lab.py "
               + shlex.join(sys.argv[1:]))
    md = markdown(summary, cases, confining, command, time.time() - t0, version, args.rate,
                  (args.load, args.stack_factor))
    tables = REPO / "docs" / "data" if args.docs else out
    write_csv(tables / f"{args.name}_runs.csv", rows, RUN_COLUMNS)
    write_csv(tables / f"{args.name}_summary.csv", summary, SUMMARY_COLUMNS)
    (tables / f"{args.name}.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return report_check(out, "lab", checks(rows, cases, confining))


if __name__ == "__main__":
    sys.exit(main())
