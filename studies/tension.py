"""Direct tension test of the deck's stacked packing, against the ideal lattice.

    scripts/with-lammps FLAVOR python studies/tension.py [--size small|default] [--seeds 3]
                                                        [--seed-list 1001-1020] [--D 1]
                                                        [--rate 3e-4] [--out DIR] [--quick]

The packing is the deck's stage-1 restart (inputs/soil_layer.in -var stage 1, one per
jitter seed). The obstacle is deleted and gravity is off; lj/break (D, a = 1) bonds every
pair within b of the packing at rest, and the periodic window is stretched along x (the
layer's axis, the direction the supports pull in when the span bends) at a constant strain
rate, `fix deform ... erate remap x`, with the pair damping gamma (relative velocities: no
drag on the affine stretching itself). The tensile stress is the force through a vertical
section over the layer's thickness: sigma = -pxx L_y / H with H the height of the highest
particle above the obstacle's top row, the same thickness as the deck's density line
(sigma of a perfect n-row layer is then the lattice stress). The strength is the peak; the
layer's Young's modulus E_layer is the slope of a least-squares line through the curve over
the first 1 % of strain (every packing peaks beyond 2 %). The curve is not straight there:
it starts at the affine stiffness (about 65 D/a^2) and softens within 0.3-0.5 % strain as the
packing relaxes non-affinely, so E_layer is a chord over that range, not the tangent at 0;
the line has an intercept (sigma at zero strain is the packing's residual stress).

Reference: the ideal triangular lattice under uniaxial strain along a bond direction fails
at sigma = 4.052 D/a^2 (docs/validation.md, from f(b)); the packing has vacancies, grain
boundaries and a third of the lattice's stiffness (docs/beam.md), so it is weaker.
Writes DIR/tension-<lammps version>.{json,md} (default DIR = build/tension). --quick (the
suite's smoke test): one seed at strain rate 1e-3. --seed-list takes the jitter seeds
explicitly (the deck's -var seed), as ranges and commas: 1001-1020, 1001,1005.
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

from ljbreak.lab.common import report_check
from ljbreak.lab.lattice import ideal_strength_theory
from ljbreak.lab.packing import add_packing_args, seeds_of, stacked_packing, tension, write_results


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_packing_args(ap, "tension")
    ap.add_argument("--D", type=float, default=1.0)
    ap.add_argument("--rate", type=float, default=3e-4)
    ap.add_argument("--quick", action="store_true", help="one seed, strain rate 1e-3")
    args = ap.parse_args()
    if args.quick:
        args.seeds, args.seed_list, args.rate = 1, None, 1e-3
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    theory = ideal_strength_theory("x", D=args.D)[0]["sigma_peak"]
    rows = []
    for seed in seeds_of(args):
        t = time.time()
        restart, _ = stacked_packing(out, args.size, seed)
        r = tension(restart, out / f"tension-{args.size}-{seed}.log", D=args.D, rate=args.rate)
        rows.append(dict(seed=seed, **{k: v for k, v in r.items() if k != "curve"}, curve=r["curve"]))
        print(f"tension: seed {seed}: peak {r['sigma_peak']:.4f} D/a^2 at strain {r['strain_peak']:.4f}, "
              f"E_layer {r['E_layer']:.3f} D/a^2 ({time.time() - t:.0f} s)", flush=True)
    peaks = [r["sigma_peak"] for r in rows]
    mean, sd = statistics.mean(peaks), statistics.stdev(peaks) if len(peaks) > 1 else 0.0
    res = dict(size=args.size, D=args.D, rate=args.rate, lattice_strength=theory, runs=rows, mean=mean, sd=sd)
    md = [f"size {args.size}, D = {args.D}, strain rate {args.rate}", "",
          "| seed | peak stress (D/a²) | strain at peak | broken bonds at peak | E_layer (D/a²) | H (a) |",
          "|---|---|---|---|---|---|"]
    md += [f"| {r['seed']} | {r['sigma_peak']:.4f} | {r['strain_peak']:.4f} | {r['broken_at_peak']:.0f} "
           f"| {r['E_layer']:.3f} | {r['height']:.4f} |" for r in rows]
    md += ["", f"mean {mean:.4f} ± {sd:.4f} (sd); ideal lattice (uniaxial strain along a bond): "
           f"{theory:.4f}; packing / lattice = {mean / theory:.3f}"]
    write_results(out, "tension", res, md)
    # a packing with vacancies and grain boundaries is weaker than the ideal lattice, never
    # stronger; it fails at a positive strain below the lattice's (0.109 along a bond)
    values = {}
    for r in rows:
        values[f"seed {r['seed']}: peak stress / lattice"] = (r["sigma_peak"] / theory, 1e-3, 1.0)
        values[f"seed {r['seed']}: strain at peak"] = (r["strain_peak"], 1e-4, 0.15)
        # below the ideal lattice's E = 2 C / sqrt(3) = 83.1 D/a^2 (C = 72 D/a^2)
        values[f"seed {r['seed']}: E_layer (D/a^2)"] = (r["E_layer"], 1.0, 83.2)
    return report_check(out, "tension", values)


if __name__ == "__main__":
    sys.exit(main())
