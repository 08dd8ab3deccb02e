"""Instruction counts of the pair-benchmark variants under callgrind.

Wall-clock speeds on a shared machine move by +-20 %; callgrind counts the
instructions a run executes, which is the same for the same binary, deck and
environment whatever else the machine does. It is a proxy for time, not a
measurement of it (it ignores cache misses and pipeline stalls), and backs the
timings of bench_pair.py where those are contended.

    scripts/with-lammps FLAVOR python bench/callgrind.py [--steps N] [--out DIR] [--quick]

Runs the "intact" scene of bench_pair.py (40,000-atom 2D lattice) for N steps
after `run 0`, for lj/break, lj/cut and the bond-table emulation, and prints
the total and pair-style instructions and their ratios (also in DIR/callgrind.json).
--quick (the suite's smoke test): bench_pair.py's quick lattice (10,000 atoms), 20 steps,
lj/break and lj/cut only (valgrind's start-up is most of it).
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

from ljbreak.lab import pairbench  # the decks of the wall-clock benchmark
from ljbreak.lab.common import REPO, report_check

VARIANTS = ("ljbreak", "ljcut", "emulation")


def lmp_binary():
    """The LAMMPS executable itself: the wheel's ``lmp`` on PATH is a Python launcher."""
    path = shutil.which("lmp")
    with open(path, "rb") as f:
        if f.read(2) != b"#!":
            return path
    import lammps
    return str(Path(lammps.__file__).parent / "lmp")


def count(outfile):
    """Total instructions and those of the functions of the force styles, from a callgrind file."""
    text = subprocess.run(["callgrind_annotate", "--threshold=100", str(outfile)],
                          capture_output=True, text=True, check=True).stdout
    total = int(re.search(r"^\s*([\d,]+)\s.*PROGRAM TOTALS", text, re.M).group(1).replace(",", ""))
    force = 0
    for line in text.splitlines():
        m = re.match(r"^\s*([\d,]+)\s.*(PairLJBreak::eval|PairLJCut::compute|BondTable::compute|"
                     r"FixBondBreak::post_integrate)", line)
        if m:
            force += int(m.group(1).replace(",", ""))
    return total, force


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--out", default=str(REPO / "build" / "callgrind"))
    ap.add_argument("--quick", action="store_true", help="10,000 atoms, 20 steps")
    args = ap.parse_args(argv)
    variants = VARIANTS[:2] if args.quick else VARIANTS
    if args.quick:
        args.steps = 20
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    c = dict(pairbench.SIZES["quick" if args.quick else "full"], warmup=0, steps=args.steps, seed=4928459,
             table_n=4000)
    c["table_file"] = str((out / "ljbond.table").resolve())
    pairbench.write_bond_table(c["table_file"], 2001, 0.75, 1.5)
    flavor = os.environ.get("LJBREAK_FLAVOR", "unknown")
    rows = {}
    for v in variants:
        deck = out / f"intact-{v}.in"
        deck.write_text(pairbench.make_deck("intact", v, c))
        cg = out / f"callgrind-{flavor}-{v}.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}", lmp_binary(), "-in",
                        deck.name, "-log", "none", "-screen", "none", "-nocite"],
                       cwd=out, check=True, capture_output=True, stdin=subprocess.DEVNULL)
        rows[v] = count(cg)
        print(f"{flavor} {v:10s} total {rows[v][0]:.4g} instructions, force styles {rows[v][1]:.4g}",
              flush=True)
    lb = rows["ljbreak"][0]
    natoms = 2 * c["nx"] * c["ny"]
    print(f"{flavor}: instructions lj/cut / lj/break = {rows['ljcut'][0] / lb:.3f}"
          + (f", emulation / lj/break = {rows['emulation'][0] / lb:.3f}" if "emulation" in rows else "")
          + f" ({args.steps} steps of {natoms:,} atoms after run 0)")
    (out / "callgrind.json").write_text(json.dumps(dict(flavor=flavor, steps=args.steps, atoms=natoms, counts={
        v: dict(total=t, force_styles=f) for v, (t, f) in rows.items()}), indent=1))
    # Instruction counts repeat exactly, so the ranges hold on any machine: docs/benchmarks.md
    # measured, at 200 steps, lj/cut / lj/break 1.03-1.06 in all and 1.09-1.15 in the force
    # routines, emulation / lj/break 1.9-2.0 (set-up weighs more in --quick's 20 steps)
    values = {"lj/cut / lj/break instructions": (rows["ljcut"][0] / lb, 0.8, 1.3),
              "lj/cut / lj/break force-routine instructions": (rows["ljcut"][1] / rows["ljbreak"][1], 1.0, 1.5)}
    if "emulation" in rows:
        values["emulation / lj/break instructions"] = (rows["emulation"][0] / lb, 1.2, 4.0)
    return report_check(out, "callgrind", values)


if __name__ == "__main__":
    sys.exit(main())
