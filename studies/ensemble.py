"""The regime boundary as a measured probability, against predictions declared first.

    scripts/with-lammps debian python studies/ensemble.py pilot [--docs]   # where the transitions lie
    scripts/with-lammps debian python studies/ensemble.py predict [--docs] # packings.csv -> predictions
    scripts/with-lammps debian python studies/ensemble.py run [-j 2] [--docs]  # the ensemble -> run table
    scripts/with-lammps debian python studies/ensemble.py run-quasistatic  # gap 18, removal_drag 0.6
    scripts/with-lammps debian python studies/ensemble.py run-size         # gap 18 at a = 2 and 0.5
    scripts/with-lammps debian python studies/ensemble.py run-size-settled # the same read settled
    scripts/with-lammps debian python studies/ensemble.py run-size-40      # and at a = 0.25 (H/a 40)
    scripts/with-lammps debian python studies/ensemble.py run-long         # gaps 24, 36 to t_end 110
    scripts/with-lammps debian python studies/ensemble.py run-quasistatic-long   # gap 18, drag, t_end 110
    scripts/with-lammps debian python studies/ensemble.py run-quasistatic-200    # gap 18, drag, t_end 200
    scripts/with-lammps debian python studies/ensemble.py run-form         # gap 12, bonds formed < 0.98 b
    scripts/with-lammps debian python studies/ensemble.py run-auto         # gaps 12, 18 with t_end auto
    scripts/with-lammps debian python studies/ensemble.py run-auto-reference   # the same to t_end 300
    scripts/with-lammps debian python studies/ensemble.py run-collapse     # gap 18 in other units, and g x 2
    scripts/with-lammps debian python studies/ensemble.py run-box          # gap 36 at W = 100, 150, 200
    scripts/with-lammps debian python studies/ensemble.py run-rate         # gap 18, a trapdoor over T = 2-200
    scripts/with-lammps current python studies/ensemble.py predict-heldout [--docs]  # the held-out test's predictions
    scripts/with-lammps debian python studies/ensemble.py run-heldout      # new gaps, H and g, new packings
    scripts/with-lammps debian python studies/ensemble.py analyse [--docs] # run table -> numbers, figure
    scripts/with-lammps debian python studies/ensemble.py quick            # the suite's smoke test

Every command writes into DIR (--out, default build/ensemble) unless --docs is given: then
predict and the run commands write their committed table under docs/data/ (replacing it),
and analyse docs/data/ensemble.md and docs/regime_ensemble.png. analyse always reads the
committed tables.

pilot: inputs/sweeps/regime_ensemble_pilot.toml (2 packings that are not the ensemble's, a
  wide D grid) into DIR/, its table docs/data/regime_pilot.csv: where the ensemble's D grids go.
predict: the declared rules of docs/data/regime_predictions.md applied to each packing's own
  measurements (docs/data/packings.csv: studies/tension.py, shear.py, support.py), one row per
  packing and gap: regime_predictions.csv.
run: the sweeps inputs/sweeps/regime_ensemble_gap*.toml (20 packings x D per gap) into
  DIR/<sweep> (default DIR = build/ensemble; continued by running it again), then their
  results joined into one run table, regime_ensemble.csv (a row per run: the columns of
  RUN_COLUMNS). Nothing else is needed afterwards: analyse reads the committed tables only.
run-quasistatic: regime_quasistatic_gap18.toml and regime_quasistatic_low_gap18.toml (the
  gap-18 cells with the drag that makes the removal quasi-static, and lower D) ->
  docs/data/regime_quasistatic.csv.
run-size: regime_size_a*.toml (gap 18 at a = 2 and 0.5, D = D_stack = m ~ a^2, 10 packings)
  -> docs/data/regime_size.csv.
run-size-settled: regime_size_settled_a2.toml and _a0.5.toml (the same with -var t_end auto)
  -> docs/data/regime_size_settled.csv.
run-size-40: regime_size_settled_a0.25.toml (a fourth size, H/a = 40, t_end auto; about 3 min a
  run on one core) -> docs/data/regime_size_40.csv.
run-long: regime_long_gap*.toml (gaps 24 and 36, to t_end = 110: two bending periods after
  the removal) -> docs/data/regime_long.csv.
run-quasistatic-long: regime_quasistatic_long_gap18.toml (the quasi-static removal to
  t_end = 110) -> docs/data/regime_quasistatic_long.csv.
run-quasistatic-200: regime_quasistatic_200_gap18.toml (the same to t_end = 200, at the D where
  labels still change) -> docs/data/regime_quasistatic_200.csv.
run-form: regime_form_gap12.toml (gap 12 with the network formed only below 0.98 b,
  -var bond_form 0.98) -> docs/data/regime_form.csv.
run-auto: regime_auto_gap*.toml (gaps 12 and 18, packings 1001-1012, the ensemble's D, with
  -var t_end auto) -> docs/data/regime_auto.csv.
run-auto-reference: regime_auto_reference_gap*.toml (the same scenes to a fixed t_end = 300)
  -> docs/data/regime_auto_reference.csv.
run-collapse: regime_collapse_*.toml (run-auto's gap-18 scene with the time, energy or length
  unit changed, every dimensionless group kept, and with g x 2 alone; packings 1001-1010,
  t_end auto) -> docs/data/regime_collapse.csv.
run-box: regime_box_W*.toml (gap 36 at W = 100, 150 and 200, 10 packings, t_end auto) ->
  docs/data/regime_box.csv.
run-rate: regime_rate_T*.toml (run-auto's gap-18 scene, packings 1001-1010, the obstacle lowered
  as a trapdoor by 2 a over removal_time T = 2, 20, 60, 200, no drag, t_end auto) ->
  docs/data/regime_rate.csv; declared in docs/data/regime_rate_predictions.md.
predict-heldout: the held-out test's D50 per scene of regime_heldout_*.toml from the physical
  model (regime_table.beam_d50) and the empirical fits refitted on the ensemble (and on the
  tables read when settled) -> docs/data/regime_heldout_predictions.csv (with --docs).
run-heldout: regime_heldout_*.toml (gaps 15 and 30, 8 rows at gap 24, g = 0.035 at gap 24;
  packings 1021-1030, t_end auto) -> docs/data/regime_heldout.csv.
analyse: per gap, P(cracked | D) and P(broke through | D) fitted (logistic in ln D), D50 with
  a 95 % interval from a bootstrap over packings, against each prediction's D50; each rule's
  balanced accuracy and MCC with intervals against the baselines (always the majority; the
  best single threshold on D; on gap/H) and McNemar against the best baseline; how D50 moves
  with the crack threshold and without the bonds born within 2 % of b; the energies per gap.
  With the tables of run-quasistatic and run-size: the dynamic factor (D50 quasi-static /
  sudden, packings paired) and D50/a^2 against H/a; with run-long's, the labels at t_end = 70
  against 110; with run-form's, D50 with the network formed below 0.98 b; with run-auto's
  and run-auto-reference's, the labels at the automatic end against the fixed long run's
  (and the ensemble's t_end 70 against it), each difference, and the wall times; with
  run-collapse's, D50 of each variant over run-auto's at gap 18 (packings paired) against the
  ratio declared in its sweep file; with run-box's, D50 at each W over W = 100's. Writes OUT/ensemble.md and
  OUT/regime_ensemble.png (docs/data/ and docs/ with --docs).
quick: one packing, two D at one gap, run and analysed in DIR (no docs written).
"""

import csv
import json
import math
import subprocess
import sys
import time
import tomllib

import numpy as np

from ljbreak import boundary
from ljbreak.boundary import fmt_interval
from ljbreak.lab.common import REPO, report_check, study_args
from ljbreak.table import read_rows, read_typed_rows
import regime_table
from regime_table import (THRESHOLDS, analyse, auto_dependence, auto_markdown, d50, d50_interval, flag, interval,
                          markdown, paired_ratio, predictions, scaled_d50, size_exponent, t_end_dependence,
                          t_end_markdown)

DATA = REPO / "docs" / "data"
SWEEPS = REPO / "inputs" / "sweeps"
RUN_COLUMNS = ("sweep", "seed", "D", "a", "m", "W", "H", "box_width", "layer_thickness", "gap", "t_end", "t_last",
               "dt_stack", "status", "any_bond_broken",
               "crack_outcome", "broken_soil", "broken_support", "cracks", "longest_crack",
               "longest_crack_formed", "born_near_b", "first_break_time", "first_crack_time",
               "final_sag", "peak_sag", "fragments", "broken_bonds", "work_gravity",
               "elastic_change", "kinetic_end", "kinetic_peak", "released_after_removal",
               "fracture_work", "ended_by", "wall_time", "lammps_version", "plugin_version")


#: command -> (its sweep files, the run table it writes)
STUDY_FILES = {
    "pilot": ([SWEEPS / "regime_ensemble_pilot.toml"], DATA / "regime_pilot.csv"),
    "run": (sorted(SWEEPS.glob("regime_ensemble_gap*.toml")), DATA / "regime_ensemble.csv"),
    "run-quasistatic": ([SWEEPS / "regime_quasistatic_gap18.toml", SWEEPS / "regime_quasistatic_low_gap18.toml"],
                        DATA / "regime_quasistatic.csv"),
    "run-size": (sorted(SWEEPS.glob("regime_size_a*.toml")), DATA / "regime_size.csv"),
    "run-size-settled": ([SWEEPS / "regime_size_settled_a2.toml", SWEEPS / "regime_size_settled_a0.5.toml"],
                         DATA / "regime_size_settled.csv"),
    "run-size-40": ([SWEEPS / "regime_size_settled_a0.25.toml"], DATA / "regime_size_40.csv"),
    "run-long": (sorted(SWEEPS.glob("regime_long_gap*.toml")), DATA / "regime_long.csv"),
    "run-quasistatic-long": ([SWEEPS / "regime_quasistatic_long_gap18.toml"], DATA / "regime_quasistatic_long.csv"),
    "run-quasistatic-200": ([SWEEPS / "regime_quasistatic_200_gap18.toml"], DATA / "regime_quasistatic_200.csv"),
    "run-form": ([SWEEPS / "regime_form_gap12.toml"], DATA / "regime_form.csv"),
    "run-auto": (sorted(SWEEPS.glob("regime_auto_gap*.toml")), DATA / "regime_auto.csv"),
    "run-auto-reference": (sorted(SWEEPS.glob("regime_auto_reference_gap*.toml")),
                           DATA / "regime_auto_reference.csv"),
    "run-collapse": (sorted(SWEEPS.glob("regime_collapse_*.toml")), DATA / "regime_collapse.csv"),
    "run-box": (sorted(SWEEPS.glob("regime_box_W*.toml")), DATA / "regime_box.csv"),
    "run-rate": (sorted(SWEEPS.glob("regime_rate_T*.toml")), DATA / "regime_rate.csv"),
    "run-heldout": (sorted(SWEEPS.glob("regime_heldout_*.toml")), DATA / "regime_heldout.csv"),
    "quick": ([SWEEPS / "regime_ensemble_quick.toml", SWEEPS / "regime_auto_quick.toml"], DATA / "regime_ensemble.csv"),
}


def finished_runs(path):
    """The rows of a run table whose runs completed (status ok), typed."""
    return [r for r in read_typed_rows(path) if r["status"] == "ok"]


def write_csv(path, rows, columns):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


# ----------------------------------------------------------------------------- run
def run_sweeps(out, jobs, files):
    """Run each sweep file into out/<its stem>; the run rows joined, and the wall time."""
    rows, t = [], time.time()
    for f in files:
        folder = out / f.stem
        rc = subprocess.run([sys.executable, "-m", "ljbreak", "sweep", str(folder), "--file", str(f),
                             "-j", str(jobs), "--no-report"]).returncode
        for r in read_rows(folder / "results.csv"):      # as text: the table keeps their digits
            rows.append({**r, "sweep": f.stem, "sweep_rc": rc})
    return rows, time.time() - t


def quasistatic_study(at18, qs, res, key):
    """The quasi-static removal's runs ``qs`` against the sudden removal's gap-18 runs
    ``at18``: its fraction cracked per D and the dynamic factor (D50 sudden / quasi-static,
    packings paired; a bound where its D50 lies below its grid), into ``res[key]``."""
    fractions = {D: np.mean([flag(r, "cracked") for r in qs if float(r["D"]) == D])
                 for D in sorted({float(r["D"]) for r in qs})}
    res[key] = study = {"fraction cracked": fractions}
    md = ["", f"Gap 18, the same 20 packings, removed quasi-statically (removal_drag 0.6, {len(qs)} runs, "
          f"t_end {float(qs[0]['t_last']):g}): fraction cracked at D = " +
          ", ".join(f"{D:g}: {f:.2f}" for D, f in fractions.items()) + "."]
    try:
        study["dynamic factor"] = paired_ratio(at18, qs)
        md += [f"D50 sudden / D50 quasi-static = {fmt_interval(study['dynamic factor'])} (packings paired)."]
    except ValueError:
        # the quasi-static runs crack too rarely to place their D50 in the grid: a bound
        sudden = interval(at18, lambda x: d50(x, "cracked"))
        low = min(fractions)
        study["dynamic factor"] = dict(bound=sudden["estimate"] / low, sudden=sudden, below=low)
        md += [f"Its D50 lies below the grid (the fraction never reaches 1/2), so D50 quasi-static < "
               f"{low:g}: the sudden removal's D50 ({fmt_interval(sudden)}) is more than "
               f"{sudden['estimate'] / low:.2g} times it (lower end of its interval: "
               f"{sudden['low'] / low:.2g})."]
    return md


def side_studies(runs, res):
    """The quasi-static removal against the sudden one at gap 18, D50/a^2 against the grain,
    the network formed below 0.98 b, and the labels against t_end (the tables of
    run-quasistatic, run-quasistatic-long, -200, run-size, run-form and run-long, where they exist),
    into ``res``."""
    md = []
    at18 = [r for r in runs if r["status"] == "ok" and r["gap"] == 18]
    quasi = STUDY_FILES["run-quasistatic"][1]
    if quasi.exists() and at18:
        qs = finished_runs(quasi)
        md += quasistatic_study(at18, qs, res, "quasi-static")
        for study in ("run-quasistatic-long", "run-quasistatic-200"):
            later = STUDY_FILES[study][1]
            if later.exists():
                qs_later = finished_runs(later)
                t_end = f"{float(qs_later[0]['t_last']):g}"
                lines = quasistatic_study(at18, qs_later, res, f"quasi-static to t_end {t_end}")
                res[f"quasi-static t_end {t_end}"] = t_end_dependence(qs, qs_later)
                md += lines + ["", f"The quasi-static runs ended at t_end = 70 and continued to {t_end}:", "",
                               t_end_markdown(res[f"quasi-static t_end {t_end}"]).rstrip()]
    size = STUDY_FILES["run-size"][1]
    if size.exists() and at18:
        md += ["", "Gap 18 at a fixed geometry, D = D_stack = m ∝ a²: D50 of cracked in units of a²"]
        md += size_study(finished_runs(size) + at18, res, "size")
    settled, auto = STUDY_FILES["run-size-settled"][1], STUDY_FILES["run-auto"][1]
    if settled.exists() and auto.exists():
        at18_auto = [r for r in finished_runs(auto) if r["gap"] == 18]
        rows = finished_runs(settled) + at18_auto
        fourth = STUDY_FILES["run-size-40"][1]
        rows += finished_runs(fourth) if fourth.exists() else []
        md += ["", "The same, every size read when settled (-var t_end auto; a = 1: run-auto's gap-18 runs, "
                   f"{len({r['seed'] for r in at18_auto})} packings):"]
        md += size_study(rows, res, "size settled")
    md += bond_form_study(runs, res)
    long = STUDY_FILES["run-long"][1]
    if long.exists():
        res["t_end"] = t_end_dependence(runs, read_typed_rows(long))
        md += ["", "The same runs ended at t_end = 70 and continued to a later t_end (the same packings and D); "
               "'diverged' counts pairs whose first bond broke at different times before t = 70:", "",
               t_end_markdown(res["t_end"]).rstrip(), "",
               "Diverged: " + ", ".join(f"gap {g}: {v['diverged']}" for g, v in res["t_end"].items()) + "."]
    md += auto_study(runs, res)
    md += collapse_study(res)
    md += box_study(res)
    md += rate_study(res)
    md += heldout_study(res)
    return "\n".join(md) + ("\n" if md else "")


#: the crack threshold fixed in grains for the size study: H/4 of the a = 1 layer (12 rows)
SIZE_GRAINS = 2.6


def size_study(rows, res, key):
    """D50/a² per grain size, the exponent p of D50/a² ∝ (H/a)^p and the local slopes, then
    all again with the crack threshold fixed at SIZE_GRAINS a instead of H/4 (which is 1.3
    grains at a = 2), into ``res`` under ``key`` ("size": res["size"], res["size exponent"],
    ...); markdown."""
    def table(scaled):
        return ["", "| a | H/a | runs | D50 / a² |", "|---|---|---|---|",
                *[f"| {a:g} | {v['H_over_a']:.1f} | {v['runs']} | {fmt_interval(v)} |" for a, v in scaled.items()]]
    res[key] = scaled = scaled_d50(rows)
    res[f"{key} exponent"] = size_exponent(rows)
    res[f"{key} local slopes"] = size_exponent(rows, local=True)
    res[f"{key}, grains"] = scaled_d50(rows, grains=SIZE_GRAINS)
    res[f"{key} exponent, grains"] = size_exponent(rows, grains=SIZE_GRAINS)
    res[f"{key} local slopes, grains"] = size_exponent(rows, local=True, grains=SIZE_GRAINS)
    hs = [f"{h:.1f}" for h in sorted(v["H_over_a"] for v in scaled.values())]     # the slopes' order
    pairs = [f"{a} → {b}" for a, b in zip(hs, hs[1:])]
    md = table(scaled)
    md += ["", f"D50/a² ∝ (H/a)^p: p = {fmt_interval(res[f'{key} exponent'], 2)} (0: a strength criterion; "
           "1/2: an energy one).", "",
           "The slope between neighbouring sizes (H/a " + ", ".join(pairs) + "): " +
           ", ".join(fmt_interval(v, 2) for v in res[f"{key} local slopes"]) + ".", "",
           f"With the crack threshold fixed in grains ({SIZE_GRAINS:g} a, H/4 of the a = 1 layer) instead of H/4:"]
    md += table(res[f"{key}, grains"])
    md += ["", f"p = {fmt_interval(res[f'{key} exponent, grains'], 2)}; between neighbouring sizes " +
           ", ".join(fmt_interval(v, 2) for v in res[f"{key} local slopes, grains"]) + "."]
    return md


def auto_study(runs, res):
    """The runs ended with -var t_end auto against the same scenes to a fixed t_end = 300
    (run-auto's and run-auto-reference's tables), and the ensemble's t_end 70 against the
    same reference, into ``res``; markdown lines."""
    auto, reference = STUDY_FILES["run-auto"][1], STUDY_FILES["run-auto-reference"][1]
    if not auto.exists() or not reference.exists():
        return []
    res["t_end auto"] = dep = auto_dependence(read_typed_rows(auto), read_typed_rows(reference), runs)
    return ["", "Ended when settled (-var t_end auto: at rest over 3 bending periods with no new break, or "
            "fallen past the floor; t_max = 1020 the cap) against the same scenes to a fixed t_end = 300 "
            "(packings 1001-1012, the ensemble's D), and the ensemble's t_end = 70 against the same "
            "reference. Times are t (the removal at 20):", "", auto_markdown(dep).rstrip()]


#: run-collapse's variants: sweep file stem -> (what changes, D50 / D50 of run-auto's gap 18
#: declared in the sweep file before the runs)
COLLAPSE = {"regime_collapse_time": ("time unit x sqrt 2: m x 2, g / 2, times x sqrt 2", 1.0),
            "regime_collapse_energy": ("energy unit x 2: D, D_stack x 2, g x 2, times / sqrt 2", 2.0),
            "regime_collapse_length": ("length unit x 2: a, W, H, gap x 2, D, D_stack x 4, g x 2", 4.0),
            "regime_collapse_gravity": ("g x 2 alone (stage 1's compaction too)", 2.0)}


def collapse_study(res):
    """D50 of each run-collapse variant over D50 of run-auto's gap-18 runs on the same
    packings (paired), for cracked and broke-through, against the declared ratio, into
    ``res``; markdown lines."""
    table, auto = STUDY_FILES["run-collapse"][1], STUDY_FILES["run-auto"][1]
    if not table.exists() or not auto.exists():
        return []
    rows = finished_runs(table)
    base = [r for r in finished_runs(auto) if r["gap"] == 18]
    res["collapse"] = study = {}
    md = ["", "Dimensional collapse (t_end auto, packings paired with run-auto's gap-18 runs): D50 of each "
          "variant over the gap-18 D50, against the ratio declared before the runs:", "",
          "| variant | runs | declared | cracked: measured | within? | broke through: measured | within? |",
          "|---|---|---|---|---|---|---|"]
    for stem, (what, declared) in COLLAPSE.items():
        variant = [r for r in rows if r["sweep"] == stem]
        if not variant:
            continue
        seeds = {r["seed"] for r in variant}
        study[stem] = entry = dict(what=what, declared=declared, runs=len(variant))
        cells = []
        for outcome in ("cracked", "broke-through"):
            try:
                v = paired_ratio(variant, [r for r in base if r["seed"] in seeds], outcome)
                v["within"] = bool(v["low"] <= declared <= v["high"])
                cells += [fmt_interval(v), "yes" if v["within"] else "no"]
            except ValueError as err:
                v = dict(error=str(err))
                cells += [fmt_interval(v), "—"]
            entry[outcome] = v
        md.append(f"| {what} | {len(variant)} | {declared:g} | " + " | ".join(cells) + " |")
    return md


def box_study(res):
    """D50 of each outcome at gap 36 against the periodic window W (run-box's table; the
    packings of each W are their own), and its ratio to W = 100's, declared 1; markdown."""
    table = STUDY_FILES["run-box"][1]
    if not table.exists():
        return []
    rows = finished_runs(table)
    res["box"] = study = {}
    md = ["", "The box: gap 36 at three periodic windows W (t_end auto, 10 packings each, not paired across W); "
          "declared before the runs: D50 the same at every W (ratio 1):", "",
          "| W | gap/W | runs | D50 cracked | broke through |", "|---|---|---|---|---|"]
    for W in sorted({float(r["W"]) for r in rows}):
        rs = [r for r in rows if float(r["W"]) == W]
        study[W] = {o: d50_interval(rs, o) for o in ("cracked", "broke-through")}
        md.append(f"| {W:g} | {float(rs[0]['gap']) / W:.2f} | {len(rs)} | " + " | ".join(fmt_interval(study[W][o])
                                                                      for o in ("cracked", "broke-through")) + " |")
    return md


#: run-rate's model (docs/data/regime_rate_predictions.md): the quasi-static D50 at gap 18 (and
#: its interval, the figure's band), the intact spans' static sag times D, the trapdoor's travel, and the scene's gap and H
RATE_MODEL = dict(d50_quasistatic=0.182, d50_quasistatic_interval=(0.163, 0.201), sag_D=0.176, travel=2.0,
                  gap=18.0, H=10.3923)
#: the D50 of cracked declared for each removal_time before the runs (the same file)
RATE_DECLARED = {2.0: 0.364, 20.0: 0.358, 60.0: 0.302, 200.0: 0.186}


def ramp_time(T, D):
    """The time a trapdoor lowered by RATE_MODEL's travel over ``T`` takes to pass the static
    sag of a span of bond energy ``D``: the ramp over which the span is unloaded."""
    return T * RATE_MODEL["sag_D"] / D / RATE_MODEL["travel"]


def rate_competitors(T):
    """D50 of cracked after a trapdoor removal over ``T`` by the declared model (the ramp
    over the time the trapdoor takes to pass the span's static sag) and its two competitors
    (the ramp over T; no rate effect at all, the sudden factor 2)."""
    m = RATE_MODEL

    def period(D):
        return regime_table.bending_period(D, m["gap"], m["H"])
    return {"model: ramp over T sag/d": regime_table.ramp_d50(lambda D: ramp_time(T, D), m["d50_quasistatic"],
                                                              period),
            "ramp over T": regime_table.ramp_d50(lambda D: T, m["d50_quasistatic"], period),
            "no rate effect": 2 * m["d50_quasistatic"]}


def rate_study(res):
    """D50 against the trapdoor's removal time (run-rate's table; T = 0: run-auto's gap-18 runs
    on the same packings), against the declared ramp model and its competitors, into
    ``res``; markdown lines."""
    table, auto = STUDY_FILES["run-rate"][1], STUDY_FILES["run-auto"][1]
    if not table.exists() or not auto.exists():
        return []
    rows = finished_runs(table)
    seeds = {r["seed"] for r in rows}
    series = {0.0: [r for r in finished_runs(auto) if r["gap"] == 18 and r["seed"] in seeds]}
    for r in rows:
        series.setdefault(float(r["sweep"].rsplit("_T", 1)[1]), []).append(r)
    res["rate"] = {"removal times": {}, "log error": {}}
    study, m = res["rate"]["removal times"], RATE_MODEL
    md = ["", "Rate without damping: gap 18, packings 1001-1010, the obstacle lowered as an unbonded trapdoor by "
          f"{m['travel']:g} a over the removal time T (T = 0: run-auto's sudden removal on the same packings), "
          "t_end auto; D50 of cracked against the ramp model declared before the runs "
          "(docs/data/regime_rate_predictions.md) and its competitors. T1: the span's bending period at the "
          "measured D50; t_r = T sag/d, the time the trapdoor takes to pass the static sag:", "",
          "| T | runs | D50 cracked | D50 broke through | T/T1 | t_r/T1 | declared | within? | ramp over T | "
          "no rate effect |", "|---|---|---|---|---|---|---|---|---|---|"]
    for T in sorted(series):
        rs = series[T]
        v = d50_interval(rs, "cracked")
        entry = dict(runs=len(rs), cracked=v, broke=d50_interval(rs, "broke-through"))
        if T and "error" not in v:
            D = v["estimate"]
            period = regime_table.bending_period(D, m["gap"], m["H"])
            entry.update(T_over_T1=T / period, ramp_over_T1=ramp_time(T, D) / period,
                         declared=RATE_DECLARED.get(T), **rate_competitors(T))
            entry["within"] = bool(v["low"] <= entry["declared"] <= v["high"])
        study[T] = entry
        if T == 0:
            md.append(f"| 0 (sudden) | {len(rs)} | {fmt_interval(v)} | {fmt_interval(entry['broke'])} | 0 | 0 | "
                      f"{2 * m['d50_quasistatic']:.3g} | {'yes' if v['low'] <= 2 * m['d50_quasistatic'] <= v['high'] else 'no'} | — | — |")
            continue
        md.append(f"| {T:g} | {len(rs)} | {fmt_interval(v)} | {fmt_interval(entry['broke'])} | "
                  f"{entry.get('T_over_T1', float('nan')):.2f} | {entry.get('ramp_over_T1', float('nan')):.2f} | "
                  f"{RATE_DECLARED.get(T, float('nan')):.3g} | {'yes' if entry.get('within') else 'no'} | "
                  f"{entry.get('ramp over T', float('nan')):.3g} | {entry.get('no rate effect', float('nan')):.3g} |")
    timed = [T for T in sorted(study) if T and "declared" in study[T]]
    errors = res["rate"]["log error"]
    for name in ("model: ramp over T sag/d", "ramp over T", "no rate effect"):
        errors[name] = sum(abs(math.log(study[T][name] / study[T]["cracked"]["estimate"])) for T in timed)
    md += ["", "Summed |ln(predicted/measured)| over the timed removals: " + "; ".join(
        f"{name} {e:.3f}" for name, e in errors.items()) +
           f". Inside the measured interval: {sum(study[T]['within'] for T in timed)} of {len(timed)} (declared: 3)."]
    return md


#: the held-out test's competitors: prediction-table column -> name (the first is the model)
HELDOUT_COMPETITORS = {"D50_model": "physical model (LEFM size exponent 1/2)",
                       "D50_logistic_ensemble": "logistic in ln D, ln gap (ensemble)",
                       "D50_power_ensemble": "threshold on D/gap^k (ensemble)",
                       "D50_logistic_settled": "logistic in ln D, ln gap (settled tables)",
                       "D50_power_settled": "threshold on D/gap^k (settled tables)",
                       "D50_model_strength": "strength variant of the model (size exponent 0), not in the criterion"}


def heldout_study(res):
    """The held-out test (docs/data/regime_heldout_predictions.md): per scene the measured D50
    against each competitor's, and each competitor's rule "cracked iff D < its D50" scored on
    every held-out run, with McNemar against the model, into ``res``; markdown lines."""
    table, pred_table = STUDY_FILES["run-heldout"][1], DATA / "regime_heldout_predictions.csv"
    if not table.exists():
        return []
    rows = finished_runs(table)
    preds = {p["scene"]: p for p in read_typed_rows(pred_table, upgrade=False)}
    res["held-out"] = study = {"scenes": {}, "scores": {}}
    md = ["", "The held-out test: four new scenes on packings 1021-1030 (t_end auto), D50 of cracked measured "
          "against each competitor's, declared before the runs:", "",
          "| scene | runs | measured D50 | " + " | ".join(HELDOUT_COMPETITORS.values()) + " |",
          "|---|---|---|" + "---|" * len(HELDOUT_COMPETITORS)]
    for scene in preds:
        rs = [r for r in rows if r["sweep"] == scene]
        v = d50_interval(rs, "cracked")
        inside = {c: "error" not in v and v["low"] <= float(preds[scene][c]) <= v["high"] for c in HELDOUT_COMPETITORS}
        cells = [f"{float(preds[scene][c]):.3g}" + (" (in)" if inside[c] else "") for c in HELDOUT_COMPETITORS]
        study["scenes"][scene] = dict(runs=len(rs), measured=v, inside=inside)
        md.append(f"| {scene.removeprefix('regime_heldout_')} | {len(rs)} | {fmt_interval(v)} | " + " | ".join(cells) + " |")
    observed = [flag(r, "cracked") for r in rows]
    right = {}
    for col, name in HELDOUT_COMPETITORS.items():
        predicted = [float(r["D"]) < float(preds[r["sweep"]][col]) for r in rows]
        right[col] = [p == o for p, o in zip(predicted, observed)]
        scored = [dict(seed=r["seed"], p=p, y=o) for r, p, o in zip(rows, predicted, observed)]
        study["scores"][col] = {w: interval(scored, lambda t, w=w: boundary.scores([x["p"] for x in t],
                                                                                    [x["y"] for x in t])[w])
                                for w in ("balanced_accuracy", "mcc")}
    md += ["", "Each competitor's rule scored on all held-out runs (95 % intervals over packings; McNemar: runs "
           "only the model gets right against runs only the competitor does):", "",
           "| competitor | balanced accuracy | MCC | McNemar against the model |", "|---|---|---|---|"]
    model = next(iter(HELDOUT_COMPETITORS))
    for col, name in HELDOUT_COMPETITORS.items():
        s_ = study["scores"][col]
        mc = "—" if col == model else "{} against {}, p = {:.2g}".format(*boundary.mcnemar(right[model], right[col]))
        md.append(f"| {name} | {fmt_interval(s_['balanced_accuracy'])} | {fmt_interval(s_['mcc'])} | {mc} |")
    fits = [c for c in HELDOUT_COMPETITORS if c not in (model, "D50_model_strength")]
    ba = {c: study["scores"][c]["balanced_accuracy"]["estimate"] for c in HELDOUT_COMPETITORS}
    study["clears the bar"] = all(ba[model] >= ba[c] for c in fits)
    study["places the boundary"] = sum(s["inside"][model] for s in study["scenes"].values())
    md += ["", f"Declared criterion 1, the physics clears the bar (balanced accuracy at least each fit's): "
           f"{'yes' if study['clears the bar'] else 'no'}. Criterion 2, the model's D50 inside the measured "
           f"interval in at least 3 of 4 scenes: {study['places the boundary']} of {len(study['scenes'])}."]
    return md


def rate_figure(res, path):
    """D50 of cracked against the trapdoor's removal time, with the declared model and its
    competitors, and the sudden and quasi-static (drag) limits as bands."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    study = res["rate"]["removal times"]
    timed = [T for T in sorted(study) if T > 0 and "declared" in study[T]]
    fig, ax = plt.subplots(figsize=(5.2, 3.6))
    sudden = study.get(0.0, {}).get("cracked", {})
    if "estimate" in sudden:
        ax.axhspan(sudden["low"], sudden["high"], color="tab:red", alpha=0.15, label="sudden removal (T = 0)")
    ax.axhspan(*RATE_MODEL["d50_quasistatic_interval"], color="tab:blue", alpha=0.15,
               label="quasi-static, drag (t = 200)")
    Ts = np.geomspace(1, 400, 120)
    curves = [rate_competitors(T) for T in Ts]
    for name, style in (("model: ramp over T sag/d", "k-"), ("ramp over T", "k--"), ("no rate effect", "k:")):
        ax.plot(Ts, [c[name] for c in curves], style, lw=1, label=name if name != "model: ramp over T sag/d"
                else "declared model: ramp over T sag/d")
    ax.errorbar(timed, [study[T]["cracked"]["estimate"] for T in timed],
                yerr=[[study[T]["cracked"]["estimate"] - study[T]["cracked"]["low"] for T in timed],
                      [study[T]["cracked"]["high"] - study[T]["cracked"]["estimate"] for T in timed]],
                fmt="o", color="tab:orange", capsize=3, label="measured D50 (cracked), 95 %")
    ax.set_xscale("log")
    ax.set_xlabel("removal time T (trapdoor travel 2a)")
    ax.set_ylabel("D50 of cracked")
    ax.set_title("gap 18: removal rate without damping", fontsize=9)
    ax.legend(fontsize=6.5, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def bond_form_study(runs, res):
    """Gap 12 with the network formed below 0.98 b (run-form's table) against all bonds within
    b: D50 of "cracked" at each crack threshold, and the share of the strong runs (D >= 0.5)
    that lose a soil-soil bond, into ``res``; markdown lines."""
    form = STUDY_FILES["run-form"][1]
    at12 = [r for r in runs if r["status"] == "ok" and r["gap"] == 12]
    if not form.exists() or not at12:
        return []
    fr = finished_runs(form)
    res["bond form"] = study = {}
    md = ["", f"Gap 12 with the network formed only below 0.98 b (-var bond_form 0.98, {len(fr)} runs) "
          f"against all bonds within b ({len(at12)} runs; the same packings and D; the ensemble's runs hold "
          f"{np.mean([int(r['born_near_b']) for r in at12]):.2f} bonds born within 2 % of b each, on average). "
          "D50 of cracked by the crack threshold, and the ratio (packings paired):", "",
          "| crack threshold | D50, all bonds | D50, formed below 0.98 b | ratio |", "|---|---|---|---|"]
    for t in THRESHOLDS:
        row = {}
        for name, rows in (("all", at12), ("formed", fr)):
            try:
                row[name] = interval(rows, lambda x: d50(x, "cracked", threshold=t))
            except ValueError as err:
                row[name] = dict(error=str(err))
        try:
            row["ratio"] = paired_ratio(at12, fr, threshold=t)
        except ValueError as err:
            row["ratio"] = dict(error=str(err))
        study[f"threshold {t:g}"] = row
        md.append(f"| {t:g} H | " + " | ".join(fmt_interval(row[k]) for k in ("all", "formed", "ratio")) + " |")
    for name, rows in (("all bonds", at12), ("formed below 0.98 b", fr)):
        strong = [r for r in rows if float(r["D"]) >= 0.5]
        study[f"strong runs losing a bond, {name}"] = (sum(int(r["broken_soil"]) > 0 for r in strong), len(strong))
    md += ["", "Runs at D ≥ 0.5 that lose at least one soil-soil bond: " + "; ".join(
        f"{name}: {k} of {n}" for name, (k, n) in
        ((key.split(", ")[1], v) for key, v in study.items() if key.startswith("strong"))) + "."]
    return md


def heldout_scenes():
    """The held-out scenes: sweep stem -> (gap, layer thickness in whole rows, g), from the
    sweep files (what they set beyond the ensemble's small size)."""
    out, h = {}, math.sqrt(3) / 2          # the row spacing: the deck keeps whole rows of H
    for path in STUDY_FILES["run-heldout"][0]:
        spec = tomllib.loads(path.read_text())["set"]
        out[path.stem] = (float(spec["gap"]), round(float(spec.get("H", 10)) / h) * h, float(spec.get("g", 0.02)))
    return out


def heldout_predictions():
    """Per held-out scene, the D50 of cracked that each competitor predicts: the physical
    model (LEFM size exponent 1/2, and 0), and the two empirical fits refitted on the
    ensemble's table (t_end 70) and on the tables read when settled (run-auto's gaps 12 and
    18, run-long's 24 and 36 to t_end 110); docs/data/regime_heldout_predictions.md."""
    scenes = heldout_scenes()
    gaps = sorted({gap for gap, _, _ in scenes.values()})
    fits = {"ensemble": regime_table.empirical_d50(finished_runs(DATA / "regime_ensemble.csv"), "cracked", gaps),
            "settled": regime_table.empirical_d50(finished_runs(STUDY_FILES["run-auto"][1]) +
                                                  finished_runs(STUDY_FILES["run-long"][1]), "cracked", gaps)}
    rows = []
    for stem, (gap, H, g) in scenes.items():
        row = dict(scene=stem, gap=gap, layer_thickness=round(H, 4), g=g, gap_over_H=round(gap / H, 3),
                   D50_model=round(regime_table.beam_d50(gap, H, g), 4),
                   D50_model_strength=round(regime_table.beam_d50(gap, H, g, size=0), 4))
        for table, fit in fits.items():
            row[f"D50_logistic_{table}"] = round(fit["logistic in ln D, ln gap"][gap], 4)
            row[f"D50_power_{table}"] = round(fit["threshold on D/gap^k"][gap], 4)
        rows.append(row)
    return rows


def figure(runs, preds, res, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    gaps = list(res["gaps"])
    fig, axes = plt.subplots(1, len(gaps), figsize=(3.2 * len(gaps), 3.4), sharey=True, squeeze=False)
    for ax, gap in zip(axes[0], gaps):
        rs = [r for r in runs if r["status"] == "ok" and r["gap"] == gap]
        Ds = sorted({float(r["D"]) for r in rs})
        for outcome, color in (("cracked", "tab:orange"), ("broke-through", "tab:red")):
            frac = [np.mean([flag(r, outcome) for r in rs if float(r["D"]) == D]) for D in Ds]
            ax.plot(Ds, frac, "o", color=color, label=f"P({outcome}) measured")
            v = res["gaps"][gap][f"D50 {outcome}"]
            if "error" not in v:
                ax.axvspan(v["low"], v["high"], color=color, alpha=0.15)
                fit = boundary.fit_logistic([float(r["D"]) for r in rs], [flag(r, outcome) for r in rs])
                x = np.geomspace(min(Ds), max(Ds), 200)
                if fit["width"] > 0:
                    ax.plot(x, 1 / (1 + np.exp(-fit["sign"] * np.log(x / fit["D50"]) / fit["width"])), "-",
                            color=color, lw=1)
        g = res["gaps"][gap]
        for name, color, ls in (("static bending", "k", "--"), ("dynamic bending", "k", ":"),
                                ("static bending, self-stress apart", "tab:gray", "--"),
                                ("dynamic bending, self-stress apart", "tab:gray", ":"),
                                ("tear-off", "tab:red", "-.")):
            ax.axvline(g[f"predicted D50 {name}"], color=color, ls=ls, lw=1, label=f"predicted: {name}")
        ax.set_xscale("log")
        # the grid's own D as labels: log axes label their minor ticks on top of each other
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xticks(Ds[::2], [f"{D:g}" for D in Ds[::2]], fontsize=7)
        ax.set_title(f"gap {gap} (gap/H = {g['gap_over_H']:.2f})", fontsize=9)
        ax.set_xlabel("bond energy D")
    axes[0][0].set_ylabel("fraction of packings")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.14, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def checks(runs, res):
    """What the results are held to: every run ended, every D50 and score in its range."""
    failed = [f"{r.get('seed')} D {r.get('D')} gap {r.get('gap')}: {r['status']}" for r in runs if r["status"] != "ok"]
    values = {"runs analysed": (res["runs"], 1, 10 ** 6)}
    for gap, g in res.get("t_end auto", {}).items():
        settled = sum(v["runs"] for k, v in g["ended_by"].items() if k in ("rest", "fallen"))
        values[f"t_end auto, gap {gap}: runs ended settled, of {g['runs']}"] = (settled, g["runs"], g["runs"])
    for gap, g in res["gaps"].items():
        for outcome in ("cracked", "broke-through"):
            v = g[f"D50 {outcome}"]
            if "error" not in v:
                values[f"gap {gap}: D50 {outcome}"] = (v["estimate"], 1e-3, 1e3)
                values[f"gap {gap}: D50 {outcome} interval ordered"] = (float(v["low"] <= v["high"]), 1, 1)
    for name, s in res["rules"].items():
        values[f"{name}: balanced accuracy"] = (s["balanced_accuracy"]["estimate"], 0, 1)
        values[f"{name}: MCC"] = (s["mcc"]["estimate"], -1, 1)
    return values, failed


def table_path(committed, out, docs):
    """Where a command writes a committed table: docs/data/ with --docs, else DIR."""
    return committed if docs else out / committed.name


def main():
    args, out = study_args(__doc__, "command", [*STUDY_FILES, "predict", "predict-heldout", "analyse"], REPO / "build" / "ensemble",
                           "predict, pilot, run*, analyse: write the committed tables and figure (docs/, docs/data/)")
    if args.command == "predict-heldout":
        preds = heldout_predictions()
        where = table_path(DATA / "regime_heldout_predictions.csv", out, args.docs)
        write_csv(where, preds, list(preds[0]))
        print(f"ensemble: {len(preds)} held-out predictions written to {where}")
        return 0
    if args.command == "predict":
        preds = predictions(read_typed_rows(DATA / "packings.csv", upgrade=False))
        where = table_path(DATA / "regime_predictions.csv", out, args.docs)
        write_csv(where, preds, list(preds[0]))
        print(f"ensemble: {len(preds)} predictions written to {where}")
        return 0
    if args.command in STUDY_FILES:
        files, table = STUDY_FILES[args.command]
        table = table_path(table, out, args.docs and args.command != "quick")
        runs, wall = run_sweeps(out, args.j, files)
        print(f"ensemble: {len(runs)} runs in {wall:.0f} s; table {table}")
        write_csv(table, runs, RUN_COLUMNS)
        if args.command != "quick":
            return 0
    runs = read_typed_rows(DATA / "regime_ensemble.csv" if args.command == "analyse" else out / "regime_ensemble.csv")
    auto = [r for r in runs if r.get("sweep") == "regime_auto_quick"]
    runs = [r for r in runs if r.get("sweep") != "regime_auto_quick"]
    preds = read_typed_rows(DATA / "regime_predictions.csv")
    res = analyse(runs, preds)
    md = markdown(res) + (side_studies(runs, res) if args.command == "analyse" else "")
    if auto:        # quick: the same runs ended when settled, against t_end 70 (the chain, not the science)
        res["t_end auto"] = auto_dependence(auto, runs)
        md += "\nThe same runs with t_end auto, against t_end 70:\n\n" + auto_markdown(res["t_end auto"])
    where, figdir = (DATA, REPO / "docs") if args.docs else (out, out)
    (where / "ensemble.md").write_text(md)
    (out / "ensemble.json").write_text(json.dumps(res, indent=1, default=str))
    figure(runs, preds, res, figdir / "regime_ensemble.png")
    if "rate" in res:
        rate_figure(res, figdir / "regime_rate.png")
    print(md)
    values, failed = checks(runs, res)
    return report_check(out, "ensemble", values, failed)


if __name__ == "__main__":
    sys.exit(main())
