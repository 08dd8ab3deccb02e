#!/usr/bin/env python3
"""GPU benchmark: lj/break/gpu against lj/cut/gpu and CPU lj/break, side by side.

Run in the gpu flavour (``scripts/setup.sh gpu``):

    scripts/with-lammps gpu python bench/gpu_bench.py [--atoms 10000,40000] [--repeats 3]
        [--gpu-ranks 1] [--cpu-ranks 1] [--atom-steps 4e7] [--out build/bench-gpu]
        [--work DIR] [--compare] [--quick]

The scenes and decks are bench_pair.py's (2D triangular lattice, a = 1, NVE,
skin 0.3; ``intact``: periodic, nothing breaks; ``fracturing``: pre-stretched
and pulled apart, bonds break during the timed run). Variants, one ``lmp``
process each, interleaved repeat by repeat in a rotating order:

  ljbreak-gpu   lj/break with ``-sf gpu -pk gpu 1 neigh no`` (lj/break/gpu), on each
                of --gpu-ranks MPI ranks sharing the one device
  ljcut-gpu     lj/cut at cutoff b with the same switches (lj/cut/gpu): the
                device reference, no bonds, on the same rank counts
  ljbreak-cpu   CPU lj/break on each of --cpu-ranks MPI ranks (newton on)

A variant on N ranks is named "VARIANT npN". --compare (the device run's smoke test) adds
|F| to the thermo rows, ten of them per timed run, and compares lj/break/gpu with CPU
lj/break on the same rank count row by row: relative energy and |F| differences, and the
broken-bond series, which must be the same; it ends with one verdict line.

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

from ljbreak.lab.common import REPO, fmt_spread as text, med as spread, report_check
from ljbreak.lab.pairbench import LOAD_LINE, bond_counts, check_run, make_deck, timed_run
from ljbreak.logio import log_text, timings
from ljbreak.mpirun import mpirun_prefix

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


def run_variant(variant, scene, c, folder, nprocs, timeout, fnorm=False):
    """One lmp process of ``variant`` on ``nprocs`` ranks; the numbers of its timed run."""
    folder.mkdir(parents=True, exist_ok=True)
    deck = folder / "in.bench"
    # the plugin by PLUGIN's own command (the gpu flavour has it), not through the
    # load line's embedded Python, which a machine without Debian's Python lacks
    text = make_deck(scene, "ljcut" if variant == "ljcut-gpu" else "ljbreak", c)
    if fnorm:   # |F| in the rows, and every row at full precision for the comparison
        text = text.replace("thermo_style custom step temp pe etotal", "thermo_style custom step temp pe fnorm etotal")
        text = text.replace("thermo_modify norm no lost error", "thermo_modify norm no lost error format float %.16g")
    deck.write_text(text.replace(LOAD_LINE, f"plugin load {os.environ['LJBREAK_PLUGIN']}"))
    gpu = variant.endswith("-gpu")
    cmd = [*mpirun_prefix(nprocs), "lmp", "-nocite", "-in", deck.name, "-log", "log.lammps",
           "-screen", "screen.txt"]
    if gpu:
        cmd += GPU_ARGS
    env = dict(os.environ, OMP_NUM_THREADS="1")
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=folder, capture_output=True, text=True, timeout=timeout,
                          env=env, stdin=subprocess.DEVNULL)
    wall = time.monotonic() - t0
    log = log_text(folder / "log.lammps")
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


def labels(variants, gpu_ranks, cpu_ranks):
    """(label, variant, ranks) of every run of a case: "ljbreak-gpu np4" and so on."""
    return [(f"{v} np{n}", v, n) for v in variants for n in (gpu_ranks if v.endswith("-gpu") else cpu_ranks)]


def summarize(runs):
    """Per label: spreads of the measures; ratios, paired by repeat: lj/break/gpu over
    lj/cut/gpu on the same ranks, and the fastest lj/break/gpu over the fastest CPU
    lj/break (the GPU against the same machine's cores)."""
    out = {}
    for label, rs in runs.items():
        out[label] = {key: spread([r.get(key) for r in rs])
                      for key in ("atom_steps_per_s", "transfer_share", "device_bytes_per_atom",
                                  "host_bytes_per_atom")}
        out[label]["broken_timed"] = spread([r["bonds"].get("broken_timed") for r in rs])

    def paired(a, b):
        return spread([x["atom_steps_per_s"] / y["atom_steps_per_s"] for x, y in zip(runs[a], runs[b])])

    for label in runs:
        other = label.replace("ljbreak-gpu", "ljcut-gpu")
        if label.startswith("ljbreak-gpu") and other in runs:
            out[f"{label} / {other}"] = paired(label, other)

    def fastest(prefix):
        have = [k for k in runs if k.startswith(prefix) and runs[k] and out[k]["atom_steps_per_s"]]
        return max(have, key=lambda k: out[k]["atom_steps_per_s"]["median"]) if have else None

    gpu, cpu = fastest("ljbreak-gpu"), fastest("ljbreak-cpu")
    if gpu and cpu:
        out[f"fastest: {gpu} / {cpu}"] = paired(gpu, cpu)
    return out


def compare(gpu, cpu):
    """lj/break/gpu's thermo rows against CPU lj/break's on the same deck: the largest
    relative differences of the energy and of |F|, and whether the broken-bond series agree."""
    h = gpu["thermo_header"]
    assert h == cpu["thermo_header"], (h, cpu["thermo_header"])
    g, c = (list(zip(*r["thermo_rows"])) for r in (gpu, cpu))

    def rel(name):
        i = h.index(name)
        return max(abs(x - y) / max(abs(y), 1e-300) for x, y in zip(g[i], c[i]))

    broken = h.index("c_pb[2]")
    return dict(rows=len(g[0]), pe=rel("PotEng"), fnorm=rel("Fnorm"),
                same_breaks=list(g[broken]) == list(c[broken]), broken_end=c[broken][-1])


def markdown(results, args):
    lines = [f"# GPU benchmark ({results['device']})", "",
             f"`{results['command']}`", "",
             f"Median (min–max) of {args.repeats} interleaved repeats; npN: N MPI ranks (sharing "
             "the one device for the gpu variants).", "",
             "| atoms | scene | variant | Matom-step/s | transfer share | device B/atom "
             "| host B/atom | broken in timed run |",
             "|---|---|---|---|---|---|---|---|"]
    ratios = ["", "| atoms | scene | ratio of atom-steps/s | median (min–max) |", "|---|---|---|---|"]
    scale = dict(median=1e-6, min=1e-6, max=1e-6)
    for case in results["cases"]:
        s = case["summary"]
        for label in case["runs"]:
            speed = s[label]["atom_steps_per_s"]
            speed = {k: speed[k] * scale[k] for k in scale} if speed else None
            share = s[label]["transfer_share"]
            lines.append(f"| {case['atoms']} | {case['scene']} | {label} | {text(speed)} | "
                         f"{text(share, '{:.1%}')} | {text(s[label]['device_bytes_per_atom'], '{:.0f}')} | "
                         f"{text(s[label]['host_bytes_per_atom'], '{:.0f}')} | "
                         f"{text(s[label]['broken_timed'], '{:.0f}')} |")
        ratios += [f"| {case['atoms']} | {case['scene']} | {k} | {text(v)} |" for k, v in s.items() if " / " in k]
    compared = ["", "| atoms | scene | ranks | rows | max rel. diff. energy | max rel. diff. abs(F) | "
                "same broken-bond series | broken at the end |", "|---|---|---|---|---|---|---|---|"]
    compared += [f"| {case['atoms']} | {case['scene']} | {n} | {d['rows']} | {d['pe']:.2e} | {d['fnorm']:.2e} | "
                 f"{'yes' if d['same_breaks'] else 'NO'} | {d['broken_end']:.0f} |"
                 for case in results["cases"] for n, d in case.get("compare", {}).items()]
    return "\n".join(lines + ratios + (compared if len(compared) > 2 else [])) + "\n"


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
    ap.add_argument("--gpu-ranks", default="1", help="comma-separated MPI rank counts of the gpu variants")
    ap.add_argument("--cpu-ranks", default="1", help="comma-separated MPI rank counts of CPU lj/break")
    ap.add_argument("--compare", action="store_true",
                    help="also compare lj/break/gpu with CPU lj/break row by row (the smoke test)")
    ap.add_argument("--tolerance", type=float, default=None,
                    help="largest relative energy and |F| difference for --compare "
                         "(default 1e-10 in double precision, 1e-4 mixed)")
    ap.add_argument("--work", default=None, help="folder for the runs (default OUT/work)")
    ap.add_argument("--atom-steps", type=float, default=4e7, help="work per timed run")
    ap.add_argument("--steps", type=int, default=None, help="timed steps (overrides --atom-steps)")
    ap.add_argument("--seed", type=int, default=4928459)
    ap.add_argument("--prestrain", type=float, default=None,
                    help="fracturing: x stretch before the run (default 1.05; 1.06 with --quick)")
    ap.add_argument("--timeout", type=float, default=3600, help="per run, seconds")
    ap.add_argument("--out", default=str(REPO / "build" / "bench-gpu"))
    ap.add_argument("--quick", action="store_true",
                    help="the suite's test: 4,000 atoms, 500 steps, one repeat, fracturing pre-stretch "
                         "1.06 as bench_pair.py's, with --compare")
    args = ap.parse_args(argv)
    if os.environ.get("LJBREAK_FLAVOR") != "gpu":
        sys.exit("run inside scripts/with-lammps gpu")
    if args.quick:
        args.atoms, args.steps, args.repeats, args.compare = "4000", 500, 1, True
    out = Path(args.out)
    work = Path(args.work) if args.work else out / "work"
    variants = [v for v in args.variants.split(",") if v]
    ranks = {k: [int(n) for n in getattr(args, f"{k}_ranks").split(",")] for k in ("gpu", "cpu")}
    prec = os.environ.get("LJBREAK_GPU_PREC", "double")
    tolerance = args.tolerance or (1e-10 if prec == "double" else 1e-4)
    failures = []
    results = dict(device=device_name(), variants=variants, ranks=ranks, tolerance=tolerance, cases=[],
                   failures=failures,
                   command=" ".join([Path(sys.argv[0]).name] + sys.argv[1:]),
                   prec=prec)
    for atoms in [int(float(a)) for a in args.atoms.split(",")]:
        for scene in [s for s in args.scenes.split(",") if s]:
            c, n = scene_size(atoms, args.atom_steps, args.steps)
            c.update(seed=args.seed, prestrain=args.prestrain or (1.06 if args.quick else 1.05), rate=0.004)
            if args.compare:
                c["thermo"] = max(1, c["steps"] // 10)
            todo = labels(variants, ranks["gpu"], ranks["cpu"])
            runs = {label: [] for label, _, _ in todo}
            for rep in range(args.repeats):
                for label, v, nprocs in todo[rep % len(todo):] + todo[:rep % len(todo)]:
                    try:
                        r = run_variant(v, scene, c, work / f"{n}-{scene}-{v}-np{nprocs}-{rep}",
                                        nprocs, args.timeout, fnorm=args.compare)
                    except (RuntimeError, subprocess.TimeoutExpired, OSError) as exc:
                        failures.append(f"{n} atoms {scene} {label} repeat {rep + 1}: {exc}")
                        print(f"[gpu_bench] FAILED {failures[-1]}", flush=True)
                        continue
                    failures += [f"{n} atoms {scene} {label} repeat {rep + 1}: {p}"
                                 for p in check_run(scene, v.split("-")[0], r, c)]
                    runs[label].append(r)
                    print(f"[gpu_bench] {n} atoms {scene} {label} repeat {rep + 1}/{args.repeats}: "
                          f"{r['atom_steps_per_s'] / 1e6:.3g} Matom-step/s"
                          + (f", transfers {r['transfer_share']:.1%}"
                             if r.get("transfer_share") is not None else ""), flush=True)
            case = dict(atoms=n, scene=scene, steps=c["steps"], summary=summarize(runs), runs=runs)
            if args.compare:
                case["compare"] = {k: compare(runs[f"ljbreak-gpu np{k}"][0], runs[f"ljbreak-cpu np{k}"][0])
                                   for k in sorted(set(ranks["gpu"]) & set(ranks["cpu"]))
                                   if runs.get(f"ljbreak-gpu np{k}") and runs.get(f"ljbreak-cpu np{k}")}
            for label in runs.values():
                for r in label:
                    r.pop("thermo_rows", None)
            results["cases"].append(case)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=1, default=str))
    (out / "results.md").write_text(markdown(results, args))
    print(markdown(results, args))
    print(f"[gpu_bench] {out}/results.md, results.json")
    if args.compare:
        agree = [d for case in results["cases"] for d in case.get("compare", {}).values()]
        worst = max((max(d["pe"], d["fnorm"]) for d in agree), default=float("nan"))
        ok = bool(agree) and worst <= tolerance and all(d["same_breaks"] for d in agree) and not failures
        print(f"[gpu_bench] SMOKE {'PASS' if ok else 'FAIL'}: {len(agree)} comparisons of lj/break/gpu with CPU "
              f"lj/break on {results['device']} ({prec}): largest relative difference {worst:.2e} "
              f"(tolerance {tolerance:g}), broken-bond series "
              f"{'the same' if all(d['same_breaks'] for d in agree) else 'DIFFERENT'}, {len(failures)} failed runs")
    values, smoke = expected_ranges(results)
    return report_check(out, "gpu_bench", values, failures, smoke=smoke)


def expected_ranges(results):
    """What is checked: lj/break/gpu on N ranks breaks as many bonds as CPU lj/break on N
    (within 2 %: the same forces in another summation order); with --compare, the energies
    and |F| agree to the tolerance, the break series exactly. The speeds and their ratios
    depend on the device and its load, with no bound to derive: a smoke run, reported."""
    values, smoke = {}, {}
    for case in results["cases"]:
        s, tag = case["summary"], f"{case['atoms']} {case['scene']}"
        for label in case["runs"]:
            smoke[f"{tag} {label} atom-steps/s"] = (s[label]["atom_steps_per_s"] or {}).get("median")
        for key, ratio in s.items():
            if " / " in key:
                smoke[f"{tag} {key}"] = (ratio or {}).get("median")
        for n in results["ranks"]["gpu"]:
            gpu, cpu = (s.get(f"{v} np{n}", {}).get("broken_timed") for v in ("ljbreak-gpu", "ljbreak-cpu"))
            if gpu and cpu and cpu["median"]:
                values[f"{tag} np{n} broken bonds gpu / cpu"] = (gpu["median"] / cpu["median"], 0.98, 1.02)
        for n, d in case.get("compare", {}).items():
            values[f"{tag} np{n} compare: rel. energy difference"] = (d["pe"], 0.0, results["tolerance"])
            values[f"{tag} np{n} compare: rel. abs(F) difference"] = (d["fnorm"], 0.0, results["tolerance"])
            values[f"{tag} np{n} compare: same broken-bond series"] = (float(d["same_breaks"]), 1, 1)
    return values, smoke


if __name__ == "__main__":
    sys.exit(main())
