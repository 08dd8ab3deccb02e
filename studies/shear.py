"""Direct shear (tear-off) strength of the deck's stacked packing, across vertical planes.

    scripts/with-lammps FLAVOR python studies/shear.py [--size small|default] [--seeds 3]
                                                      [--seed-list 1001-1020] [--rate 3e-3]
                                                      [--band 2] [--D 1] [--out DIR] [--quick]

For the trapdoor criterion of breaking through: the span over the gap tears off when its
weight per support, w gap / 2, exceeds tau H. The packing is the deck's stage-1 restart
(studies/tension.py's ``stacked_packing``); the obstacle is deleted and gravity is off;
lj/break (D, a = 1) bonds every pair within b, with the pair damping gamma 0.5 as in
studies/tension.py. The periodic window (x) is cut by two vertical shear planes at
x = W/2 -+ (W/5 + band): the slab between them, |x - W/2| < W/5, moves down at a constant
speed v (fix move: rigid, its velocity seen by the damping), the rest beyond the planes,
|x - W/2| > W/5 + 2 band, is held still, and a free band of ``--band`` (default 2a) either
side of each plane deforms. Nothing is tilted (LAMMPS cannot tilt a box that is not
periodic in y): the shear is imposed by the slabs. The nominal shear strain rate of the
bands is v / (2 band); ``--rate`` gives it (the deck's supports load at a few 1e-3,
studies/support.py). The rigid slabs confine the failure to the band, so tau depends on its
width (docs/data/packings.md: 1.21 +- 0.28 D/a^2 for 2a, 0.76 +- 0.12 for 4a either side).

tau = (the y-force the two bands transmit) / (2 H), with H the height of the highest particle
above the obstacle's top row (studies/tension.py's thickness); the force is the mean of the one
on the moving slab and the one on the held part (opposite sign), which cancels the bands'
own vertical ringing between the two (it swaps force between the sides at a period of about
1.3), each averaged over 0.2 % of strain. Its peak is the strength (D/a^2).

Expectation: of the order of the tensile strength s_1 (studies/tension.py, 0.6-1.0 D/a^2 at
3e-3). Shear loads the bonds through the principal tension at 45 degrees, equal to tau, so
a packing that fails in tension along free inclined cracks has tau near s_1; the rigid slabs
forbid those cracks from running out of the band, so a narrow band is stronger (up to about
2 s_1). The check's range, 0.1-3 D/a^2 at D = 1, bounds both.
Writes DIR/shear-<lammps version>.{json,md}. --quick: one seed, rate 3e-3.
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

from ljbreak.lab.common import report_check
from ljbreak.logio import log_text
from ljbreak.lab.packing import (add_packing_args, bonded_packing, seeds_of, stacked_packing, thermo_rows,
                                 write_results)


def shear(restart, log, D=1.0, a=1.0, rate=3e-3, band=2.0, gamma=0.5, dt=0.005, strain_max=0.5, every=None):
    """Shear the packing of ``restart`` across two vertical planes; return the peak tau and more.

    ``band``: the free band either side of each plane, in a. ``rate`` is the nominal shear
    strain rate v / (2 band a) of the free bands; the run stops at the nominal strain
    ``strain_max`` or once tau has fallen below a third of its peak.
    """
    width = 2 * band * a
    v = rate * width
    # tau is the mean over each 0.2 % of strain (``every`` steps) of thermo rows ``sample``
    # steps apart: the rigid slab's force rings at the bonds' period (0.74, 150 steps), far
    # faster than the loading
    every = every or max(1, int(round(2e-3 / rate / dt)))
    sample = max(1, every // 20)
    every = sample * (every // sample)
    lmp = bonded_packing(restart, log, D, a, gamma)
    lmp.commands_string(f"""
variable xmid equal $((xlo+xhi)/2)
variable half equal $(lx/5)
region inner block $(v_xmid-v_half) $(v_xmid+v_half) INF INF INF INF units box
region outer block $(v_xmid-v_half-{width!r}) $(v_xmid+v_half+{width!r}) INF INF INF INF units box side out
group moving region inner
group held region outer
group band subtract all moving held
compute fmove moving reduce sum fy
compute fheld held reduce sum fy
velocity all set 0 0 0
fix nve band nve
fix slide moving move linear 0 {-v!r} 0
fix e2d all enforce2d
timestep {dt!r}
variable strain equal {v!r}*time/{width!r}
variable taumove equal c_fmove/(2*v_height)
variable tauheld equal -c_fheld/(2*v_height)
variable tau equal (v_taumove+v_tauheld)/2
thermo_style custom step v_strain v_tau v_taumove v_tauheld c_net[2]
thermo_modify norm no lost ignore
thermo {sample}
""")
    height = lmp.extract_variable("height", None, 0)
    counts = {}
    for group in ("moving", "held", "band"):
        lmp.command(f"variable n{group} equal count({group})")
        counts[group] = int(lmp.extract_variable(f"n{group}", None, 0))
    chunk = every * 10
    peak, steps = 0.0, 0
    while steps * dt * v / width < strain_max:
        lmp.command(f"run {chunk}")
        steps += chunk
        curve = binned(thermo_rows(log_text(log), "v_tau"), every // sample)
        peak = max(peak, max(c[2] for c in curve))
        if curve[-1][2] < peak / 3:
            break
    lmp.close()
    top = max(curve, key=lambda c: c[2])
    return dict(tau=top[2], strain_peak=top[1], tau_moving_peak=max(c[3] for c in curve),
                tau_held_peak=max(c[4] for c in curve), broken_at_peak=top[5], broken_end=curve[-1][5],
                height=height, counts=counts, curve=[c[1:5] for c in curve])


def binned(rows, n):
    """Means of consecutive groups of n rows (the last, partial group dropped); rows of one
    run, each counted once (a run's first row repeats the previous run's last)."""
    unique = list({r[0]: r for r in rows}.values())
    return [[sum(col) / n for col in zip(*unique[k:k + n])] for k in range(0, len(unique) - n + 1, n)]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_packing_args(ap, "shear")
    ap.add_argument("--D", type=float, default=1.0)
    ap.add_argument("--rate", type=float, default=3e-3, help="nominal shear strain rate of the bands, v / 4a")
    ap.add_argument("--band", type=float, default=2.0, help="free band either side of each plane, in a")
    ap.add_argument("--quick", action="store_true", help="one seed, rate 3e-3")
    args = ap.parse_args()
    if args.quick:
        args.seeds, args.seed_list, args.rate, args.band = 1, None, 3e-3, 2.0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for seed in seeds_of(args):
        t = time.time()
        restart, _ = stacked_packing(out, args.size, seed)
        r = shear(restart, out / f"shear-{args.size}-{seed}-{args.rate:g}-{args.band:g}.log", D=args.D,
                  rate=args.rate, band=args.band)
        rows.append(dict(seed=seed, **r))
        print(f"shear: seed {seed}: tau {r['tau']:.4f} D/a^2 at strain {r['strain_peak']:.4f} "
              f"(peaks of the moving and the held side {r['tau_moving_peak']:.4f}, {r['tau_held_peak']:.4f}), "
              f"{r['broken_at_peak']:.0f} bonds broken at the peak "
              f"({time.time() - t:.0f} s)", flush=True)
    taus = [r["tau"] for r in rows]
    mean, sd = statistics.mean(taus), statistics.stdev(taus) if len(taus) > 1 else 0.0
    res = dict(size=args.size, D=args.D, rate=args.rate, band=args.band, runs=rows, mean=mean, sd=sd)
    md = [f"size {args.size}, D = {args.D}, nominal shear strain rate {args.rate} (v / {2 * args.band:g}a), "
          f"free band {args.band:g} a either side of each plane", "",
          "| seed | tau (D/a²) | nominal strain at peak | peak, moving side | peak, held side | broken bonds at peak "
          "| H (a) |", "|---|---|---|---|---|---|---|"]
    md += [f"| {r['seed']} | {r['tau']:.4f} | {r['strain_peak']:.4f} | {r['tau_moving_peak']:.4f} | "
           f"{r['tau_held_peak']:.4f} | {r['broken_at_peak']:.0f} | {r['height']:.4f} |" for r in rows]
    md += ["", f"mean {mean:.4f} ± {sd:.4f} (sd); tau / s_1 (studies/tension.py, the same seeds and rate): "
           "docs/data/packings.csv"]
    write_results(out, "shear", res, md)
    # tau of the order of the tensile strength (0.6-1.0 D/a^2 at D = 1), well below the ideal
    # lattice's 4.05 D; the held side carries what the moving slab pushes through, to the
    # bands' ringing; the peak is reached, then passed
    values = {}
    for r in rows:
        values[f"seed {r['seed']}: tau / D (D/a^2)"] = (r["tau"] / args.D, 0.1, 3.0)
        values[f"seed {r['seed']}: peak of the held side / of the moving side"] = (
            r["tau_held_peak"] / r["tau_moving_peak"], 0.7, 1.3)
        values[f"seed {r['seed']}: nominal strain at the peak"] = (r["strain_peak"], 1e-3, 0.45)
    return report_check(out, "shear", values)


if __name__ == "__main__":
    sys.exit(main())
