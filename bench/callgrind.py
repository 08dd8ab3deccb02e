"""Instruction counts of the pair-benchmark variants under callgrind.

Wall-clock speeds on a shared machine move by +-20 %; callgrind counts the
instructions a run executes, which is the same for the same binary, deck and
environment whatever else the machine does. It is a proxy for time, not a
measurement of it (it ignores cache misses and pipeline stalls), and backs the
timings of bench_pair.py where those are contended.

    scripts/with-lammps FLAVOR python bench/callgrind.py [--steps N] [--out DIR]

Runs the "intact" scene of bench_pair.py (40,000-atom 2D lattice) for N steps
after `run 0`, for lj/break, lj/cut and the bond-table emulation, and prints
the total and pair-style instructions and their ratios.
"""

import argparse
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bench_pair  # noqa: E402  (the decks of the wall-clock benchmark)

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
    ap.add_argument("--out", default=str(bench_pair.REPO / "build" / "callgrind"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    c = dict(bench_pair.SIZES["full"], warmup=0, steps=args.steps, seed=4928459, table_n=4000)
    c["table_file"] = str((out / "ljbond.table").resolve())
    bench_pair.write_bond_table(c["table_file"], 2001, 0.75, 1.5)
    flavor = os.environ.get("LJBREAK_FLAVOR", "unknown")
    rows = {}
    for v in VARIANTS:
        deck = out / f"intact-{v}.in"
        deck.write_text(bench_pair.make_deck("intact", v, c))
        cg = out / f"callgrind-{flavor}-{v}.out"
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={cg}", lmp_binary(), "-in",
                        deck.name, "-log", "none", "-screen", "none", "-nocite"],
                       cwd=out, check=True, capture_output=True, stdin=subprocess.DEVNULL)
        rows[v] = count(cg)
        print(f"{flavor} {v:10s} total {rows[v][0]:.4g} instructions, force styles {rows[v][1]:.4g}",
              flush=True)
    lb = rows["ljbreak"][0]
    print(f"{flavor}: instructions lj/cut / lj/break = {rows['ljcut'][0] / lb:.3f}, "
          f"emulation / lj/break = {rows['emulation'][0] / lb:.3f} "
          f"({args.steps} steps of 40,000 atoms after run 0)")


if __name__ == "__main__":
    main()
