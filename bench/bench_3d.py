#!/usr/bin/env python3
"""Speed of pair_style lj/break against lj/cut in 3D, on 1 and 2 MPI ranks (issue 28).

    scripts/with-lammps debian  python bench/bench_3d.py [--quick] [--repeats N] [--out DIR]
    scripts/with-lammps current python bench/bench_3d.py [--quick] [--repeats N] [--out DIR]

The scene: an fcc lattice of nearest-neighbour distance a = 1 (4 n³ atoms; n = 30: 108,000),
periodic in x, y and z, at T = 0.01, NVE, dt 0.005, skin 0.3: every atom has its 12 nearest
neighbours within b, so lj/break holds 6 bonds per atom and breaks none. lj/cut runs at the
same cutoff b (epsilon 1, sigma 2^(-1/6): the same force below b, no bond state) and is the
speed reference. The variants and rank counts are run side by side, interleaved in a
rotating order, so that a slow spell of a shared machine hits them alike; each repeat is one
``lmp`` (``mpirun -np 2 lmp``) subprocess whose log gives its steps/s and memory per rank.
Writes DIR/bench_3d-<lammps version>.{json,md} (default build/bench_3d).

Checked (``check.json``): every run's atom count is 4 n³, lj/break's network is 6 bonds per
atom with none broken at the end of the timed run. The speeds and their ratios are a smoke
run: reported, not checked.
"""

import argparse
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

from ljbreak.deck import LOAD_LINE
from ljbreak.lab.common import REPO, report_check
from ljbreak.lab.packing import write_results
from ljbreak.lab.pairbench import DT, SKIN, TEMP, interaction_block, timed_run
from ljbreak.logio import error_lines, log_text

SIZES = {"full": dict(n=30, warmup=50, steps=300), "quick": dict(n=8, warmup=20, steps=100)}
VARIANTS = ("ljbreak", "ljcut")
RANKS = (1, 2)
#: fcc of nearest-neighbour distance 1: cubic cell sqrt(2), 4 atoms per cell
FCC_RHO = 2 ** 0.5


def deck(variant, c):
    """The input deck of one run of ``variant`` on the n³-cell fcc lattice."""
    inter, cols, _ = interaction_block(variant, c)
    return "\n".join([
        LOAD_LINE, f"# lj/break 3D benchmark: variant {variant}",
        "units lj", "dimension 3", "boundary p p p", "atom_style atomic",
        f"lattice fcc {FCC_RHO!r}", f"region box block 0 {c['n']} 0 {c['n']} 0 {c['n']}",
        "create_box 1 box", "create_atoms 1 box", "mass 1 1.0",
        f"neighbor {SKIN} bin", f"timestep {DT}", inter,
        f"thermo_style custom step temp pe etotal atoms {cols}".rstrip(),
        "thermo_modify norm no lost error", f"thermo {c['steps']}",
        f"velocity all create {TEMP} 4928459 loop geom", "fix integrate all nve",
        f"run {c['warmup']}", "print BENCH_TIMED_RUN", f"run {c['steps']}", ""])


def run_one(deck_path, log_path, ranks, timeout):
    """One lmp run (under mpirun for 2 ranks); the parsed timed run and its wall time."""
    cmd = ["lmp", "-nocite", "-in", str(deck_path), "-screen", "none", "-log", str(log_path)]
    if ranks > 1:
        cmd = ["mpirun", "-np", str(ranks), *cmd]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    text = log_text(log_path)
    if proc.returncode != 0:
        err = error_lines(text + proc.stdout + proc.stderr)
        raise RuntimeError(f"lmp exited with {proc.returncode}: " + (err[-1] if err else proc.stderr[-500:]))
    rec = timed_run(text)
    rec["wall_s"] = time.monotonic() - t0
    return rec


def measure(c, repeats, out, timeout):
    """Every (variant, ranks) ``repeats`` times, interleaved; (records by key, failures)."""
    cases = [(v, r) for r in RANKS for v in VARIANTS]
    for v in VARIANTS:
        (out / f"{v}.in").write_text(deck(v, c))
    runs, failed = {case: [] for case in cases}, []
    for k in range(repeats):
        for v, r in cases[k % len(cases):] + cases[:k % len(cases)]:
            tag = f"{v}-np{r}-{k}"
            try:
                runs[(v, r)].append(run_one(out / f"{v}.in", out / f"{tag}.log", r, timeout))
                rec = runs[(v, r)][-1]
                print(f"[bench_3d] {tag}: {rec['steps_per_s']:.1f} steps/s, {rec['atoms']} atoms", flush=True)
            except (RuntimeError, subprocess.TimeoutExpired) as exc:
                failed.append(f"{tag}: {exc}")
    return runs, failed


def summary(runs, c):
    """Median steps/s, Matom-steps/s and memory per atom of each case, and the ratios."""
    atoms = 4 * c["n"] ** 3
    out = {}
    for (v, r), recs in runs.items():
        if not recs:
            continue
        sps = statistics.median(x["steps_per_s"] for x in recs)
        mem = statistics.median(x["mem_mb"] for x in recs if x["mem_mb"] is not None)
        out[f"{v} np{r}"] = dict(steps_per_s=sps, matom_steps_per_s=sps * atoms / 1e6,
                                 mem_bytes_per_atom=mem * r * 2 ** 20 / atoms, repeats=len(recs),
                                 all=[x["steps_per_s"] for x in recs])
    for r in RANKS:
        a, b = out.get(f"ljbreak np{r}"), out.get(f"ljcut np{r}")
        if a and b:
            out[f"lj/break / lj/cut, np{r}"] = a["steps_per_s"] / b["steps_per_s"]
    for v in VARIANTS:
        a, b = out.get(f"{v} np2"), out.get(f"{v} np1")
        if a and b:
            out[f"{v}: np2 / np1"] = a["steps_per_s"] / b["steps_per_s"]
    return out


def markdown(s, c):
    lines = [f"lj/break against lj/cut in 3D: fcc, {4 * c['n'] ** 3} atoms, periodic, T = {TEMP}, "
             f"{c['steps']} timed steps; medians of the repeats.", "",
             "| variant | ranks | steps/s | Matom-steps/s | bytes per atom (all ranks) |", "|---|---|---|---|---|"]
    for key, v in s.items():
        if isinstance(v, dict):
            name, np_ = key.split(" np")
            lines.append(f"| {name} | {np_} | {v['steps_per_s']:.2f} | {v['matom_steps_per_s']:.3f} | "
                         f"{v['mem_bytes_per_atom']:.0f} |")
    lines += [""] + [f"- {k}: {v:.3f}" for k, v in s.items() if not isinstance(v, dict)]
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help=f"n = {SIZES['quick']['n']}, one repeat")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(REPO / "build" / "bench_3d"))
    ap.add_argument("--timeout", type=float, default=900, help="per run, seconds")
    args = ap.parse_args()
    if shutil.which("lmp") is None:
        sys.exit("bench_3d: no lmp on PATH (run it inside scripts/with-lammps FLAVOR)")
    c = SIZES["quick" if args.quick else "full"]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs, failed = measure(c, 1 if args.quick else args.repeats, out, args.timeout)
    s = summary(runs, c)
    write_results(out, "bench_3d", dict(size=c, summary=s, failed=failed), markdown(s, c))
    values = {}
    for (v, r), recs in runs.items():
        for k, rec in enumerate(recs):
            values[f"{v} np{r} #{k}: atoms"] = (rec["atoms"], 4 * c["n"] ** 3, 4 * c["n"] ** 3)
            if v == "ljbreak":
                intact, broken = rec["thermo_rows"][-1][-3], rec["thermo_rows"][-1][-2]
                values[f"{v} np{r} #{k}: intact bonds"] = (intact, 24 * c["n"] ** 3, 24 * c["n"] ** 3)
                values[f"{v} np{r} #{k}: broken bonds"] = (broken, 0, 0)
    smoke = {k: (v["steps_per_s"] if isinstance(v, dict) else v) for k, v in s.items()}
    return report_check(out, "bench_3d", values, failed, smoke=smoke)


if __name__ == "__main__":
    sys.exit(main())
