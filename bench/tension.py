"""Direct tension test of the deck's stacked packing, against the ideal lattice.

    scripts/with-lammps FLAVOR python bench/tension.py [--size small|default] [--seeds 3]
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
import json
import statistics
import sys
import time
from pathlib import Path

from benchlib import DECK, REPO, new_lmp, report_check, run_lmp
from ljbreak.logio import parse_log
from validate import ideal_strength_theory

SEEDS = (2718281, 1618033, 1414213, 1732050, 2236067, 3141592)


def stacked_packing(work, size, seed, extra=()):
    """The deck's stage-1 restart for a size and seed (computed once into work/cache)."""
    tag = f"{size}-seed{seed}" + "".join(f"-{v}" for v in extra[1::2])
    cache = work / "cache" / tag
    found = sorted(cache.glob("stage1-*.restart"))
    if found:
        return found[-1], None
    cache.parent.mkdir(parents=True, exist_ok=True)
    log = work / f"stage1-{tag}.log"
    rc, out, _ = run_lmp(["-nocite", "-in", str(DECK), "-var", "stage", "1", "-var", "size", size,
                          "-var", "seed", str(seed), "-var", "outdir", str(work / f"s1-{tag}"),
                          "-var", "cache", str(cache), *extra], log, timeout=3600)
    found = sorted(cache.glob("stage1-*.restart"))
    if rc != 0 or not found:
        sys.exit(f"tension: stage 1 of the deck failed (rc {rc}), see {log}:\n{out[-500:]}")
    return found[-1], log


def parse_seeds(text):
    """Jitter seeds from ``1001-1020``, ``1001,1005`` or both (``1001-1003,1010``)."""
    seeds = []
    for part in text.split(","):
        lo, _, hi = part.strip().partition("-")
        seeds += range(int(lo), int(hi or lo) + 1)
    return seeds


def seeds_of(args):
    """The seeds a script's ``--seed-list`` (if given) or ``--seeds N`` (the first N of SEEDS) names."""
    return parse_seeds(args.seed_list) if args.seed_list else list(SEEDS[:args.seeds])


def add_packing_args(ap, what):
    """The options every packing benchmark takes: --size, --seeds, --seed-list; --out build/WHAT."""
    ap.add_argument("--size", default="small", choices=["small", "default"])
    ap.add_argument("--seeds", type=int, default=3, help="the first N of bench/tension.py's seeds")
    ap.add_argument("--seed-list", help="explicit jitter seeds, e.g. 1001-1020 (overrides --seeds)")
    ap.add_argument("--out", default=str(REPO / "build" / what))


def bonded_packing(restart, log, D, a, gamma):
    """LAMMPS at the packing of ``restart``, obstacle deleted, no gravity, lj/break at D formed.

    The variable ``height`` is the layer's thickness H (its highest particle above the
    obstacle's top row, y = 0); groups ``soil``; ``c_net`` the network's counts.
    """
    lmp = new_lmp(str(log))
    lmp.commands_string(f"""
atom_modify map array
read_restart {restart}
group obstacle type 2
delete_atoms group obstacle compress no
group soil type 1
variable height equal $(bound(soil,ymax))
neighbor 0.3 bin
neigh_modify every 1 delay 0 check yes
pair_style lj/break
pair_coeff * * {D!r} {a!r} gamma {gamma!r}
comm_modify vel yes
compute net all pair lj/break
""")
    return lmp


def write_results(out, script, res, md):
    """Write OUT/SCRIPT-<lammps version>.{json,md} (the version added to both) and print the md."""
    import lammps
    version = lammps.lammps(cmdargs=["-log", "none", "-screen", "none"]).version()
    res = dict(res, lammps=version)
    (out / f"{script}-{version}.json").write_text(json.dumps(res, indent=1))
    md = [f"LAMMPS {version}, " + md[0]] + md[1:]
    (out / f"{script}-{version}.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


def tension(restart, log, D=1.0, a=1.0, rate=3e-4, gamma=0.5, dt=0.005, strain_max=0.06, every=None,
            strain_fit=0.01):
    """Stretch the packing of ``restart`` along x; return the peak stress, its strain and E_layer.

    ``every`` (thermo interval, steps) defaults to 100, or fewer where that would be more
    than 2e-4 of strain (fine enough for the slope; 100 keeps the peaks at 3e-4 that
    bench/regime.py and docs/regime_issue12.md quote).
    """
    every = every or max(1, min(100, int(round(2e-4 / rate / dt))))
    lmp = bonded_packing(restart, log, D, a, gamma)
    lmp.commands_string(f"""
fix nve all nve
fix e2d all enforce2d
timestep {dt!r}
variable strain equal lx/$(lx)-1
variable sigma equal -pxx*ly/v_height
thermo_style custom step v_strain v_sigma c_net[2] pxx
thermo_modify norm no lost ignore
thermo {every}
fix pull all deform 1 x erate {rate!r} remap x
run {int(round(strain_max / rate / dt))}
""")
    height = lmp.extract_variable("height", None, 0)
    lmp.close()
    curve = thermo_rows(Path(log).read_text(), "v_sigma")
    peak = max(curve, key=lambda c: c[2])
    rise = [c for c in curve if c[1] <= min(strain_fit, peak[1])]
    E_layer = statistics.linear_regression([c[1] for c in rise], [c[2] for c in rise]).slope if len(rise) > 2 else None
    return dict(sigma_peak=peak[2], strain_peak=peak[1], broken_at_peak=peak[3], height=height,
                E_layer=E_layer, curve=[c[1:] for c in curve])


def thermo_rows(text, column):
    """Rows (floats) of the thermo blocks whose header has ``column``."""
    return [row for block in parse_log(text).blocks if column in block.columns for row in block.data.tolist()]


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
