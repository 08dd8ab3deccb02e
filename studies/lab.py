"""Virtual laboratory: tension, unconfined compression and biaxial (3D: triaxial) tests on
the deck's packings, 2D or 3D, per (D, a), with packing-bootstrap intervals
(docs/calibration.md).

    scripts/with-lammps FLAVOR python studies/lab.py [--dimension 3] [--cases 1:1,3:1,1:2,3:2]
                                                    [--seed-list 1001-1012] [--confining 0.25,0.5,1]
                                                    [--rate 3e-3] [--load 0.02] [--stack-factor 10]
                                                    [--name lab] [--out DIR] [--docs] [--quick]

Each case D:a stacks its own specimens (ljbreak.lab.specimen: the small size made
geometrically similar at D and a, one per jitter seed; in 3D a 16 a x 16 a layer of the
same H) and runs on each: uniaxial tension along x (E, the chord over 0-1 %; E0, the slope
over 0-0.2 %; sigma_t, the peak; Poisson's ratio nu across the layer, in 3D nu_z within it),
compression along y between platens at zero lateral stress (UCS) and at each lateral stress
of ``--confining`` (biaxial; in 3D triaxial, sigma_2 = sigma_3; D/a^d), failure at the
peak or, where there is none, at the end of the run (3D: 15 % axial strain, ASTM D4767's
convention). Stresses are in D/a^d,
force per length in 2D and per area in 3D (the dimensionless constants ``ljbreak calibrate``
reads), rates in 1/tau, tau = a sqrt(m/D).

The biaxial peaks give the failure envelope sigma_1 = UCS + q sigma_3 (least squares over
every packing's points), q = (1 + sin phi)/(1 - sin phi), cohesion c = UCS_fit / (2 sqrt q).
Every mean comes with a 95 % percentile interval over resampled packings
(ljbreak.boundary.cluster_bootstrap, seeded, 2000 resamples).

Checks (check.json): E below the ideal lattice's (2D: 2C/sqrt(3) = 83.1 D/a²; 3D: the fcc
lattice loaded within its close-packed layers, sqrt(2) C a = 101.8 D/a³; a packing with
vacancies is softer, never stiffer); in 2D sigma_t below the lattice's ideal strength
4.05 D/a²; 0 < nu < 1 in 2D (positive for a central-force packing), < 0.5 in 3D (an isotropic
solid's bound); the axial peak rising with the lateral stress; and, for the scaling
E, sigma ∝ D/a^d, every case's mean of E, sigma_t and UCS within 3 combined standard errors of
the first case's (the dynamics are exactly similar, the packings differ only by round-off
grown chaotic in stacking).

Writes OUT/NAME_runs.csv (one row per packing and test), OUT/NAME_summary.csv (one row per
case and quantity), OUT/NAME.md (default NAME = lab, in 3D lab3d; OUT = build/lab); --docs writes them to
docs/data/. --load and --stack-factor stack the specimens under another load (the
calibrated scene's), --rate tests at another strain rate.
--quick: the case 1:1, 2 packings, one lateral stress (the suite's smoke test; with
--dimension 3 the 3D one).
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
from ljbreak.lab.lattice import close_packed_moduli, ideal_strength_theory
from ljbreak.lab.packing import parse_seeds
from ljbreak.lab.specimen import (COMPRESSION_STRAIN_MAX, RATE, SPECIMEN, SPECIMEN_3D, TENSION_STRAIN_MAX,
                                   compression_test, specimen, tension_test)

#: The ideal lattice's E by dimension: docs/validation.md's 2C/sqrt(3) (C = 72 D/a^2) in 2D,
#: the fcc lattice within its close-packed layers in 3D (ljbreak.lab.lattice)
LATTICE_E = {2: 2 * 72 / math.sqrt(3), 3: close_packed_moduli()["E"]}
#: The confined compression test by dimension (3D: sigma_2 = sigma_3, the soil laboratory's)
CONFINED = {2: "biaxial", 3: "triaxial"}
RUN_COLUMNS = ["D", "a", "seed", "test", "confining", "E", "E0", "sigma_t", "nu", "nu_z", "strain_peak",
               "sigma_1", "lateral_at_peak", "broken_at_peak", "height"]
SUMMARY_COLUMNS = ["D", "a", "quantity", "mean", "low", "high", "packings", "unit"]


def parse_cases(text):
    """``1:1,3:1`` -> [(1.0, 1.0), (3.0, 1.0)]: the (D, a) of each case."""
    return [tuple(float(v) for v in part.split(":")) for part in text.split(",")]


def run_case(work, D, a, seeds, confining, rate, stacking, dimension=2):
    """Every test of one case on every packing: rows of RUN_COLUMNS. ``stacking``: the
    stage-1 load m g a / D and stack_factor."""
    rows = []
    load, factor = stacking
    for seed in seeds:
        t0 = time.time()
        stage1 = None if (load, factor) == (SPECIMEN["load"], 10.0) else dict(g=load * D / a, stack_factor=factor)
        restart = specimen(work, seed, D, a, stage1=stage1, dimension=dimension)
        tag = ("3d-" if dimension == 3 else "") + f"D{D:g}-a{a:g}-{seed}"
        r = tension_test(restart, work / f"tension-{tag}.log", D, a, rate=rate)
        if r["strain_peak"] >= 0.99 * TENSION_STRAIN_MAX[dimension]:
            print(f"lab: {tag}: tension: no peak within the strain range", file=sys.stderr)
        rows.append(dict(D=D, a=a, seed=seed, test="tension", confining=0.0, **r))
        for s3 in [0.0, *confining]:
            c = compression_test(restart, work / f"compression-{tag}-{s3:g}.log", D, a, confining=s3, rate=rate)
            rows.append(dict(D=D, a=a, seed=seed, test="ucs" if s3 == 0 else CONFINED[dimension],
                             **{k: v for k, v in c.items() if k != "completed"}))
            if c["strain_peak"] >= 0.99 * COMPRESSION_STRAIN_MAX[dimension]:
                print(f"lab: {tag}: lateral {s3:g}: no peak up to {COMPRESSION_STRAIN_MAX[dimension]:.0%} "
                      "strain: failure taken there", file=sys.stderr)
        print(f"lab: D {D:g} a {a:g} seed {seed}: E {r['E']:.2f} sigma_t {r['sigma_t']:.3f} nu {r['nu']:.3f} "
              f"UCS {rows[-1 - len(confining)]['sigma_1']:.3f} D/a^{dimension} ({time.time() - t0:.0f} s)", flush=True)
    return rows


def envelope(rows):
    """Least-squares sigma_1 = ucs + q sigma_3 over the compression rows: (ucs, q, c, phi in deg)."""
    pts = [(r["confining"], r["sigma_1"]) for r in rows if r["test"] in ("ucs", *CONFINED.values())]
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


def quantities(confining, dimension=2):
    """The summary's quantities: name -> (statistic of one case's rows, unit)."""
    stress = f"D/a^{dimension}"
    q = {"E": (mean_of("E", "tension"), stress), "E0": (mean_of("E0", "tension"), stress),
         "E_over_lattice": (lambda rows: mean_of("E", "tension")(rows) / LATTICE_E[dimension], "1"),
         "sigma_t": (mean_of("sigma_t", "tension"), stress),
         "strain_at_sigma_t": (mean_of("strain_peak", "tension"), "1"),
         "nu": (mean_of("nu", "tension"), "1"), "ucs": (mean_of("sigma_1", "ucs"), stress),
         "ucs_over_sigma_t": (ratio_of_means, "1"),
         "height": (mean_of("height", "tension"), "a")}
    if dimension == 3:
        q = dict(q, nu_z=(mean_of("nu_z", "tension"), "1"))
    for s3 in confining:
        q[f"sigma_1_at_{s3:g}"] = (lambda rows, s3=s3: statistics.mean(
            r["sigma_1"] for r in rows if r["test"] == CONFINED[dimension] and r["confining"] == s3), stress)
    if confining:
        q["envelope_q"] = (lambda rows: envelope(rows)[1], "1")
        q["cohesion"] = (lambda rows: envelope(rows)[2], stress)
        q["friction_angle"] = (lambda rows: envelope(rows)[3], "deg")
    return q


def summarize(rows, cases, confining, dimension=2):
    out = []
    for D, a in cases:
        case = [r for r in rows if (r["D"], r["a"]) == (D, a)]
        for name, (statistic, unit) in quantities(confining, dimension).items():
            est, lo, hi, _ = cluster_bootstrap(case, statistic, n=2000, rng=1)
            out.append(dict(D=D, a=a, quantity=name, mean=est, low=lo, high=hi,
                            packings=len({r["seed"] for r in case}), unit=unit))
    return out


def sem(rows, key, test):
    v = [r[key] for r in rows if r["test"] == test]
    return statistics.mean(v), statistics.stdev(v) / math.sqrt(len(v)) if len(v) > 1 else 0.0


def checks(rows, cases, confining, dimension=2):
    strength = ideal_strength_theory("x")[0]["sigma_peak"] if dimension == 2 else math.inf
    values = {}
    ref = [r for r in rows if (r["D"], r["a"]) == cases[0]]
    stress, confined = f"D/a^{dimension}", CONFINED[dimension]
    for D, a in cases:
        case = [r for r in rows if (r["D"], r["a"]) == (D, a)]
        tag = f"D {D:g} a {a:g}"
        values[f"{tag}: mean E ({stress}), below the lattice's"] = (mean_of("E", "tension")(case), 1.0,
                                                                     LATTICE_E[dimension])
        below = ", below the lattice's" if dimension == 2 else ""      # no 3D ideal strength here
        values[f"{tag}: mean sigma_t ({stress}){below}"] = (mean_of("sigma_t", "tension")(case), 0.01, strength)
        values[f"{tag}: mean nu"] = (mean_of("nu", "tension")(case), 0.0, 1.0 if dimension == 2 else 0.5)
        if dimension == 3:
            values[f"{tag}: mean nu_z"] = (mean_of("nu_z", "tension")(case), 0.0, 0.5)
        if confining:
            rise = mean_of("sigma_1", confined)(case) - mean_of("sigma_1", "ucs")(case)
            values[f"{tag}: mean {confined} peak minus UCS ({stress})"] = (rise, 0.0, math.inf)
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


def markdown(summary, cases, confining, command, wall, version, rate, stacking, dimension=2):
    if dimension == 2:
        spec, stress, sup = (f"the deck's small size made similar at each D, a (W = {SPECIMEN['W']:g} a, "
                             f"H = {SPECIMEN['H']:g} a"), "D/a² (force per length)", "²"
    else:
        spec, stress, sup = (f"the 3D deck's stage 1 made similar at each D, a (W x W = {SPECIMEN_3D['W']:g} a x "
                             f"{SPECIMEN_3D['W']:g} a, periodic in x and z, H = {SPECIMEN_3D['H']:g} a"), \
            "D/a³ (force per area)", "³"
    md = [f"# Virtual laboratory tables (LAMMPS {version})", "",
          f"Written by `{command}` in {wall / 60:.1f} min of one core. Specimens: {spec}, m = 1, "
          f"g = {stacking[0]:g} D/(m a), stack_factor {stacking[1]:g}); rate {rate:g} per tau = a sqrt(m/D). "
          "Means with 95 % "
          f"packing-bootstrap intervals; stresses in {stress}.", "",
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
    md += ["", f"Lateral stresses of the {CONFINED[dimension]} tests: "
           f"{', '.join(f'{s:g}' for s in confining) or 'none'} D/a{sup}; "
           f"ideal lattice E = {LATTICE_E[dimension]:.2f} D/a{sup}."]
    return md


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dimension", type=int, choices=[2, 3], default=2,
                    help="the deck's 2D packings (default) or its 3D ones (ljbreak.lab.specimen)")
    ap.add_argument("--cases", default="1:1,3:1,1:2,3:2", help="D:a of each case, comma-separated")
    ap.add_argument("--seed-list", default="1001-1012", help="jitter seeds (the deck's -var seed)")
    ap.add_argument("--confining", default="0.25,0.5,1", help="lateral stresses of the biaxial (3D: triaxial) tests, D/a^d")
    ap.add_argument("--rate", type=float, default=RATE, help="strain rate, per tau")
    ap.add_argument("--load", type=float, default=SPECIMEN["load"],
                    help="stacking load m g a / D of stage 1b (default the small size's 0.02)")
    ap.add_argument("--stack-factor", type=float, default=10.0, help="stage 1a's gravity factor (default 10)")
    ap.add_argument("--out", default=str(REPO / "build" / "lab"))
    ap.add_argument("--name", help="the tables' names: NAME_runs.csv, NAME_summary.csv, NAME.md "
                    "(default lab, in 3D lab3d)")
    ap.add_argument("--docs", action="store_true", help="write the tables to docs/data/ (NAME_*.csv, NAME.md)")
    ap.add_argument("--quick", action="store_true", help="case 1:1, 2 packings, one lateral stress")
    args = ap.parse_args()
    if args.quick:
        args.cases, args.seed_list, args.confining = "1:1", "1001-1002", "0.5"
    args.name = args.name or ("lab3d" if args.dimension == 3 else "lab")
    cases, seeds = parse_cases(args.cases), parse_seeds(args.seed_list)
    confining = [float(s) for s in args.confining.split(",") if s.strip()]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    rows = [r for D, a in cases
            for r in run_case(out, D, a, seeds, confining, args.rate, (args.load, args.stack_factor),
                              args.dimension)]
    summary = summarize(rows, cases, confining, args.dimension)
    import lammps
    version = lammps.lammps(cmdargs=["-log", "none", "-screen", "none"]).version()
    command = (f"scripts/with-lammps {os.environ.get('LJBREAK_FLAVOR', 'FLAVOR')} python studies/lab.py "
               + shlex.join(sys.argv[1:]))
    md = markdown(summary, cases, confining, command, time.time() - t0, version, args.rate,
                  (args.load, args.stack_factor), args.dimension)
    tables = REPO / "docs" / "data" if args.docs else out
    write_csv(tables / f"{args.name}_runs.csv", rows,
              [c for c in RUN_COLUMNS if args.dimension == 3 or c != "nu_z"])
    write_csv(tables / f"{args.name}_summary.csv", summary, SUMMARY_COLUMNS)
    (tables / f"{args.name}.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return report_check(out, "lab", checks(rows, cases, confining, args.dimension))


if __name__ == "__main__":
    sys.exit(main())
