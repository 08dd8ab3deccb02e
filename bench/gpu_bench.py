#!/usr/bin/env python3
"""GPU benchmark: lj/break/gpu against lj/cut/gpu and CPU lj/break, side by side.

Run in the gpu flavour (``scripts/setup.sh gpu``):

    scripts/with-lammps gpu python bench/gpu_bench.py [--atoms 10000,40000] [--repeats 3]
        [--cpu-ranks 1] [--atom-steps 4e7] [--out build/bench-gpu]

The scenes and decks are bench_pair.py's (2D triangular lattice, a = 1, NVE,
skin 0.3; ``intact``: periodic, nothing breaks; ``fracturing``: pre-stretched
and pulled apart, bonds break during the timed run). Variants, one ``lmp``
process each, interleaved repeat by repeat in a rotating order:

  ljbreak-gpu   lj/break with ``-sf gpu -pk gpu 1 neigh no`` (lj/break/gpu)
  ljcut-gpu     lj/cut at cutoff b with the same switches (lj/cut/gpu): the
                device reference, no bonds
  ljbreak-cpu   CPU lj/break on --cpu-ranks MPI ranks (newton on)

Per run: atom-steps/s of the timed run (atoms x steps/s); the share of the
GPU package's transfers in its loop time (``Data Transfer`` + ``Neighbor
copy`` of its "Device Time Info" block over the loop times of the session,
warm-up included: that block covers the whole session); device memory per
atom (its ``Max Mem / Proc``); host memory per atom. Ratios are formed repeat
by repeat (paired) and reported as median (min-max).
"""

import argparse
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_pair import LOAD_LINE, bond_counts, check_run, make_deck, timed_run  # noqa: E402
from ljbreak.logio import timings  # noqa: E402
from benchlib import REPO, fmt_spread as text, med as spread, report_check  # noqa: E402
from ljbreak.mpirun import mpirun_prefix  # noqa: E402

GPU_ARGS = ["-sf", "gpu", "-pk", "gpu", "1", "neigh", "no"]
VARIANTS = ("ljbreak-gpu", "ljcut-gpu", "ljbreak-cpu")
SCENES = ("intact", "fracturing")
DEVICE_TIMES = ("Data Transfer", "Neighbor copy", "Force calc", "Device Overhead",
                "CPU Cast/Pack", "CPU Driver_Time", "CPU Idle_Time")


def scene_size(atoms, atom_steps, steps=None):
    """Lattice cells (2 atoms each, nx = 2 ny) and steps for about ``atom_steps`` of work."""
    ny = max(4, round((atoms / 4) ** 0.5))
    nx = 2 * ny
    n = 2 * nx * ny
    steps = steps or int(min(4000, max(40, atom_steps / n)))
    return dict(nx=nx, ny=ny, warmup=max(10, steps // 10), steps=steps, thermo=steps), n


def device_block(text):
    """Seconds of each line of the GPU package's "Device Time Info" block, and its memory."""
    out = {}
    for name in DEVICE_TIMES:
        m = re.search(rf"^{re.escape(name)}:\s+([0-9.eE+-]+) s\.", text, re.M)
        if m:
            out[name] = float(m.group(1))
    m = re.search(r"^Max Mem / Proc:\s+([0-9.]+) MB", text, re.M)
    out["device_mb"] = float(m.group(1)) if m else None
    return out


def run_variant(variant, scene, c, folder, cpu_ranks, timeout):
    """One lmp process; the numbers of its timed run."""
    folder.mkdir(parents=True, exist_ok=True)
    deck = folder / "in.bench"
    # the plugin by PLUGIN's own command (the gpu flavour has it), not through the
    # load line's embedded Python, which a machine without Debian's Python lacks
    text = make_deck(scene, "ljcut" if variant == "ljcut-gpu" else "ljbreak", c)
    deck.write_text(text.replace(LOAD_LINE, f"plugin load {os.environ['LJBREAK_PLUGIN']}"))
    gpu = variant.endswith("-gpu")
    nprocs = 1 if gpu else cpu_ranks
    cmd = [*mpirun_prefix(nprocs), "lmp", "-nocite", "-in", deck.name, "-log", "log.lammps",
           "-screen", "screen.txt"]
    if gpu:
        cmd += GPU_ARGS
    env = dict(os.environ, OMP_NUM_THREADS="1")
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=timeout,
                          env=env, stdin=subprocess.DEVNULL)
    wall = time.monotonic() - t0
    log = (folder / "log.lammps").read_text(errors="replace")
    screen = (folder / "screen.txt").read_text(errors="replace")
    if proc.returncode != 0:
        errors = [line for line in (screen + proc.stderr).splitlines() if "ERROR" in line]
        raise RuntimeError(f"{variant} {scene}: lmp exited {proc.returncode}: "
                           + (errors[-1] if errors else proc.stderr[-500:]))
    res = timed_run(log)
    res["wall_s"] = wall
    res["atom_steps_per_s"] = res["atoms"] * res["steps_per_s"]
    res["bonds"] = bond_counts("ljcut" if variant == "ljcut-gpu" else "ljbreak", res, log)
    if gpu:
        dev = device_block(screen)
        loops = sum(t.loop for t in timings(log))
        moved = dev.get("Data Transfer", 0.0) + dev.get("Neighbor copy", 0.0)
        res["device"] = dev
        res["transfer_share"] = moved / loops if loops > 0 else None
        res["device_bytes_per_atom"] = (dev["device_mb"] * 2**20 / res["atoms"]
                                        if dev.get("device_mb") else None)
    if res.get("mem_mb"):
        res["host_bytes_per_atom"] = res["mem_mb"] * 2**20 * nprocs / res["atoms"]
    return res


def summarize(runs, variants):
    """Per variant: spreads of the measures; ratios of lj/break/gpu, paired by repeat."""
    out = {}
    for v in variants:
        rs = runs[v]
        out[v] = {key: spread([r.get(key) for r in rs])
                  for key in ("atom_steps_per_s", "transfer_share", "device_bytes_per_atom",
                              "host_bytes_per_atom")}
        out[v]["broken_timed"] = spread([r["bonds"].get("broken_timed") for r in rs])
    for other in ("ljcut-gpu", "ljbreak-cpu"):
        if "ljbreak-gpu" in runs and other in runs:
            out[f"ljbreak-gpu/{other}"] = spread(
                [a["atom_steps_per_s"] / b["atom_steps_per_s"]
                 for a, b in zip(runs["ljbreak-gpu"], runs[other])])
    return out


def markdown(results, args):
    lines = [f"# GPU benchmark ({results['device']})", "",
             f"`{results['command']}`", "",
             f"CPU lj/break on {args.cpu_ranks} MPI rank(s); median (min–max) of "
             f"{args.repeats} interleaved repeats.", "",
             "| atoms | scene | variant | Matom-step/s | transfer share | device B/atom "
             "| host B/atom | broken in timed run |",
             "|---|---|---|---|---|---|---|---|"]
    ratios = ["", "| atoms | scene | lj/break/gpu ÷ lj/cut/gpu | lj/break/gpu ÷ CPU lj/break |",
              "|---|---|---|---|"]
    scale = dict(median=1e-6, min=1e-6, max=1e-6)
    for case in results["cases"]:
        s = case["summary"]
        for v in results["variants"]:
            speed = s[v]["atom_steps_per_s"]
            speed = {k: speed[k] * scale[k] for k in scale} if speed else None
            share = s[v]["transfer_share"]
            lines.append(f"| {case['atoms']} | {case['scene']} | {v} | {text(speed)} | "
                         f"{text(share, '{:.1%}')} | {text(s[v]['device_bytes_per_atom'], '{:.0f}')} | "
                         f"{text(s[v]['host_bytes_per_atom'], '{:.0f}')} | "
                         f"{text(s[v]['broken_timed'], '{:.0f}')} |")
        ratios.append(f"| {case['atoms']} | {case['scene']} | "
                      f"{text(s.get('ljbreak-gpu/ljcut-gpu'))} | "
                      f"{text(s.get('ljbreak-gpu/ljbreak-cpu'))} |")
    return "\n".join(lines + ratios) + "\n"


def device_name():
    """The OpenCL device the GPU package picks (first line of ocl_get_devices), if any."""
    try:
        out = subprocess.run(["ocl_get_devices"], capture_output=True, text=True,
                             timeout=60).stdout
    except (OSError, subprocess.TimeoutExpired):
        return "unknown device"
    m = re.search(r'Device \d+: "(.*?)"', out)
    return m.group(1) if m else "unknown device"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--atoms", default="10000,40000", help="comma-separated lattice sizes")
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--cpu-ranks", type=int, default=1, help="MPI ranks of CPU lj/break")
    ap.add_argument("--atom-steps", type=float, default=4e7, help="work per timed run")
    ap.add_argument("--steps", type=int, default=None, help="timed steps (overrides --atom-steps)")
    ap.add_argument("--seed", type=int, default=4928459)
    ap.add_argument("--timeout", type=float, default=3600, help="per run, seconds")
    ap.add_argument("--out", default=str(REPO / "build" / "bench-gpu"))
    ap.add_argument("--quick", action="store_true",
                    help="smoke test: 4,000 atoms, 500 steps, one repeat, fracturing pre-stretch "
                         "1.06 as bench_pair.py's (the suite runs it)")
    args = ap.parse_args(argv)
    if os.environ.get("LJBREAK_FLAVOR") != "gpu":
        sys.exit("run inside scripts/with-lammps gpu")
    if args.quick:
        args.atoms, args.steps, args.repeats = "4000", 500, 1
    out = Path(args.out)
    variants = [v for v in args.variants.split(",") if v]
    failures = []
    results = dict(device=device_name(), variants=variants, cases=[], failures=failures,
                   command=" ".join([Path(sys.argv[0]).name] + sys.argv[1:]),
                   prec=os.environ.get("LJBREAK_GPU_PREC", "double"))
    for atoms in [int(float(a)) for a in args.atoms.split(",")]:
        for scene in [s for s in args.scenes.split(",") if s]:
            c, n = scene_size(atoms, args.atom_steps, args.steps)
            c.update(seed=args.seed, prestrain=1.06 if args.quick else 1.05, rate=0.004)
            runs = {v: [] for v in variants}
            for rep in range(args.repeats):
                order = variants[rep % len(variants):] + variants[:rep % len(variants)]
                for v in order:
                    try:
                        r = run_variant(v, scene, c, out / f"{n}-{scene}-{v}-{rep}",
                                        args.cpu_ranks, args.timeout)
                    except (RuntimeError, subprocess.TimeoutExpired, OSError) as exc:
                        failures.append(f"{n} atoms {scene} {v} repeat {rep + 1}: {exc}")
                        print(f"[gpu_bench] FAILED {failures[-1]}", flush=True)
                        continue
                    failures += [f"{n} atoms {scene} {v} repeat {rep + 1}: {p}"
                                 for p in check_run(scene, v.split("-")[0], r, c)]
                    runs[v].append(r)
                    print(f"[gpu_bench] {n} atoms {scene} {v} repeat {rep + 1}/{args.repeats}: "
                          f"{r['atom_steps_per_s'] / 1e6:.3g} Matom-step/s"
                          + (f", transfers {r['transfer_share']:.1%}"
                             if r.get("transfer_share") is not None else ""), flush=True)
            results["cases"].append(dict(atoms=n, scene=scene, steps=c["steps"],
                                         summary=summarize(runs, variants), runs=runs))
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=1, default=str))
    (out / "results.md").write_text(markdown(results, args))
    print(markdown(results, args))
    print(f"[gpu_bench] {out}/results.md, results.json")
    return report_check(out, "gpu_bench", expected_ranges(results), failures)


def expected_ranges(results):
    """Every variant ran at a finite positive speed; lj/break/gpu breaks as many bonds as
    CPU lj/break in the same scene (within 2 %: the same forces in another summation order)
    and its speed is within a factor 100 of both references (PoCL is a CPU device)."""
    values = {}
    for case in results["cases"]:
        s, tag = case["summary"], f"{case['atoms']} {case['scene']}"
        for v in results["variants"]:
            values[f"{tag} {v} atom-steps/s"] = ((s[v]["atom_steps_per_s"] or {}).get("median"), 1.0, 1e12)
        for ratio in ("ljbreak-gpu/ljcut-gpu", "ljbreak-gpu/ljbreak-cpu"):
            if ratio in s:
                values[f"{tag} {ratio}"] = ((s[ratio] or {}).get("median"), 0.01, 100.0)
        gpu, cpu = (s.get(v, {}).get("broken_timed") for v in ("ljbreak-gpu", "ljbreak-cpu"))
        if gpu and cpu and cpu["median"]:
            values[f"{tag} broken bonds gpu / cpu"] = (gpu["median"] / cpu["median"], 0.98, 1.02)
    return values


if __name__ == "__main__":
    sys.exit(main())
