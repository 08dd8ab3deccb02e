#!/usr/bin/env python3
"""Why studies/beam.py's FIRE relaxation stalled on the stage-1 packings at the deck's dt_stack.

    scripts/with-lammps debian python studies/fire_step.py [--out DIR] [--quick]

On the deck's stage-1 packing (W 400, H 8, seed 1: studies/beam.py's first packing, from the
same cache), the obstacle under a gap of 96 a goes and FIRE relaxes the layer under its
weight, as studies/beam.py does, once for each timestep below (FIRE's step grows up to
tmax x timestep, tmax = 10), at most 2e5 iterations each:

* the timestep that read_restart restores (the stage-1 dt_stack = 0.02), 0.01, 0.005
  (studies/beam.py's), 0.0025, and the restored one with tmax 2.5;

then, with the restored timestep, it looks at the stalled state: the residual force on
the midspan atoms against their weight, the share of |F|^2 on the 12 largest, and, over
3,000 iterations with per-step thermo, how often FIRE's kinetic energy collapses (a reset:
F.v < 0) and how far |F| spikes. The velocity-Verlet bound of the lattice is
2/sqrt(6 C/m) = 0.096 (C = 72 D/a^2); last, a clamped perfect-lattice layer (4 rows, L/h = 20)
is relaxed with FIRE's largest step from 0.05 to 0.2, to find where FIRE stops converging.
Results in docs/beam.md ("Why FIRE stalled"). --quick (the suite's smoke test): the packing
W 200, the restored and studies/beam.py's timesteps, at most 2e4 iterations, the lattice at
FIRE's largest steps 0.05 and 0.2 only.
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from ljbreak.lab import beam
from ljbreak.lab.beam import (REL_TOL, S_ROW, add_gravity, commands, common, gravity_for, lattice_beam, midspan,
                              open_gap, progress, stage1_packing, y_of)
from ljbreak.lab.common import REPO, new_lmp, report_check
from ljbreak.logio import log_text, parse_log

GAP = 96
LATTICE_STEPS = (0.05, 0.06, 0.07, 0.08, 0.1, 0.2)    # FIRE's largest step on the perfect lattice
MAXIT = 200000
VARIANTS = [("restored (dt_stack)", ""), ("set", "timestep 0.01"), ("set (studies/beam.py)", "timestep 0.005"),
            ("set", "timestep 0.0025"), ("restored, tmax 2.5", "min_modify tmax 2.5")]


def relaxed(restart, extra, log="none"):
    """The packing with the gap open, relaxed by FIRE with the variant's commands ``extra``."""
    g = gravity_for(GAP, 8.0, 8.0 / S_ROW)
    lmp = new_lmp(log)
    commands(lmp, f"""
atom_modify map array sort 0 0.0
read_restart {restart}
velocity all set 0 0 0
""")
    dt_restart = lmp.extract_global("dt")
    commands(lmp, common())
    lmp.command(f"timestep {dt_restart!r}")
    if extra:
        lmp.command(extra)
    lo, hi = lmp.extract_box()[:2]
    xc = (hi[0] + lo[0]) / 2
    mid, _, types = midspan(lmp, xc)
    add_gravity(lmp, g)
    ftol = REL_TOL * g * int(np.count_nonzero(types == 1))
    lmp.command(f"minimize 0.0 {ftol!r} {MAXIT} {10 * MAXIT}")
    y0 = y_of(lmp, mid)
    open_gap(lmp, xc - GAP / 2, xc + GAP / 2)
    step0 = lmp.get_thermo("step")
    lmp.command(f"minimize 0.0 {ftol!r} {MAXIT} {10 * MAXIT}")
    return lmp, dict(dt_restart=dt_restart, dt=lmp.extract_global("dt"), g=g, ftol=ftol, mid=mid,
                     iterations=int(lmp.get_thermo("step") - step0),
                     f_over_tol=lmp.get_thermo("fnorm") / ftol, drop=float(np.mean(y0 - y_of(lmp, mid))))


def stalled_state(lmp, r, log):
    """Residual forces of the stalled state, then 3,000 FIRE iterations with per-step thermo."""
    n = lmp.extract_global("nlocal")
    ids = lmp.numpy.extract_atom("id")[:n]
    f = lmp.numpy.extract_atom("f")[:n]
    free = lmp.numpy.extract_atom("type")[:n] == 1
    f2 = np.where(free, f[:, 0] ** 2 + f[:, 1] ** 2, 0.0)
    at_mid = np.isin(ids, r["mid"])
    out = dict(top12_share=float(np.sort(f2)[-12:].sum() / f2.sum()),
               mid_fy_over_weight=float(np.mean(f[at_mid, 1]) / -r["g"]))
    lmp.command("thermo_style custom step fnorm ke")
    lmp.command("thermo 1")
    lmp.command(f"minimize 0.0 {r['ftol']!r} 3000 30000")
    lmp.close()
    block = [b for b in parse_log(log_text(log)).blocks if b.columns == ["Step", "Fnorm", "KinEng"]][-1]
    fn, ke = block["Fnorm"], block["KinEng"]
    out.update(steps=len(ke), collapses=int(np.sum(ke[1:] < 0.3 * ke[:-1])),
               fnorm_median=float(np.median(fn)), fnorm_max=float(fn.max()))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(REPO / "build" / "beam"))
    ap.add_argument("--quick", action="store_true", help="W 200, 2 timesteps, 2e4 iterations")
    args = ap.parse_args()
    global MAXIT, VARIANTS, LATTICE_STEPS
    if args.quick:
        MAXIT, VARIANTS, LATTICE_STEPS = 20000, VARIANTS[::2][:2], (0.05, 0.2)
    out = Path(args.out).resolve()
    (out / "work").mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    restart = stage1_packing(out / "work", 1, W=200 if args.quick else 400, H=8)
    checks = {}
    md = [f"# FIRE on the stage-1 packing W 400, H 8, seed 1, gap {GAP} "
          f"({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})\n\n"
          "| timestep | FIRE's largest step (tmax x dt) | iterations (gap open) | |F| / tolerance | midspan drop |\n"
          "|---|---|---|---|---|\n"]
    for name, extra in VARIANTS:
        lmp, r = relaxed(restart, extra)
        lmp.close()
        tmax = 2.5 if "tmax" in extra else 10
        if "beam.py" in name:
            checks["studies/beam.py's timestep: |F| / tolerance"] = (r["f_over_tol"], 0.0, 1.0)
        md.append(f"| {name}: {r['dt']:g} | {tmax * r['dt']:.3g} | {r['iterations']} | {r['f_over_tol']:.3g} | "
                  f"{r['drop']:.6f} |\n")
        progress(t0, md[-1].strip())
    log = out / "work" / "fire_step.log"
    lmp, r = relaxed(restart, "", str(log))
    s = stalled_state(lmp, r, log)
    md.append(f"\nStalled state (restored timestep {r['dt_restart']:g}, after {r['iterations']} iterations): mean "
              f"force on the midspan atoms = {s['mid_fy_over_weight']:.3f} x their weight (downwards); the 12 "
              f"largest forces hold {s['top12_share']:.3f} of |F|^2. Next {s['steps']} iterations: the kinetic "
              f"energy collapsed (< 0.3 x the step before) {s['collapses']} times; |F| median {s['fnorm_median']:.3g}, "
              f"max {s['fnorm_max']:.3g}.\n")
    md.append("\nPerfect lattice, 4 rows clamped, L = 69 (L/h = 20), at most 5e4 iterations:\n\n"
              "| FIRE's largest step | iterations | converged |\n|---|---|---|\n")
    beam.MAX_ITER = 50000
    for step in LATTICE_STEPS:
        before = len(beam.UNCONVERGED)
        r = lattice_beam(4, 69, "clamped", extra=f"\ntimestep {step / 10!r}")
        checks[f"lattice, FIRE step {step:g}: converged"] = (
            float(len(beam.UNCONVERGED) == before), *((1, 1) if step <= 0.05 else (0, 0)))
        md.append(f"| {step:g} | {r['iterations']} | {('no', 'yes')[len(beam.UNCONVERGED) == before]} |\n")
        progress(t0, md[-1].strip())
    md.append(f"\n{time.time() - t0:.0f} s\n")
    text = "".join(md)
    (out / "fire_step.md").write_text(text)
    print(text)
    # what docs/beam.md concludes: studies/beam.py's timestep converges, and FIRE converges on
    # the lattice at its largest step 0.05 but not at 0.2
    return report_check(out, "fire_step", checks)


if __name__ == "__main__":
    sys.exit(main())
