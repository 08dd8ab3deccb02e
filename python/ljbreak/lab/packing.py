"""The deck's stage-1 packings, bonded and stretched along x: the tension test of
studies/tension.py, which studies/shear.py, support.py, stage1.py and regime.py reuse."""

import json
import statistics
import sys

from ljbreak.logio import log_text, parse_log

from .common import REPO, new_lmp, run_deck

SEEDS = (2718281, 1618033, 1414213, 1732050, 2236067, 3141592)


def stacked_packing(work, size, seed):
    """The deck's stage-1 restart for a size and seed (computed once into work/cache)."""
    tag = f"{size}-seed{seed}"
    cache = work / "cache" / tag
    found = sorted(cache.glob("stage1-*.restart"))
    if found:
        return found[-1], None
    cache.parent.mkdir(parents=True, exist_ok=True)
    log = work / f"stage1-{tag}.log"
    run = run_deck(dict(stage=1, size=size, seed=seed, outdir=work / f"s1-{tag}", cache=cache), log,
                   timeout=3600)
    found = sorted(cache.glob("stage1-*.restart"))
    if run.rc != 0 or not found:
        sys.exit(f"tension: stage 1 of the deck failed (rc {run.rc}), see {log}:\n{run.out[-500:]}")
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
    ap.add_argument("--seeds", type=int, default=3, help="the first N of ljbreak.lab.packing.SEEDS")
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
    studies/regime.py and docs/regime_map.md quote).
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
    curve = thermo_rows(log_text(log), "v_sigma")
    peak = max(curve, key=lambda c: c[2])
    rise = [c for c in curve if c[1] <= min(strain_fit, peak[1])]
    E_layer = statistics.linear_regression([c[1] for c in rise], [c[2] for c in rise]).slope if len(rise) > 2 else None
    return dict(sigma_peak=peak[2], strain_peak=peak[1], broken_at_peak=peak[3], height=height,
                E_layer=E_layer, curve=[c[1:] for c in curve])


def thermo_rows(text, column, first=False):
    """Rows (floats) of the thermo blocks of a log whose header has ``column`` (``first``:
    of the first such block only)."""
    blocks = [block for block in parse_log(text).blocks if column in block.columns]
    return [row for block in (blocks[:1] if first else blocks) for row in block.data.tolist()]
