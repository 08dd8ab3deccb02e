#!/usr/bin/env python3
"""Speed benchmark of pair_style lj/break against lj/cut and a bond emulation.

Run inside the environment of one LAMMPS build:

    scripts/with-lammps debian  python bench/bench_pair.py [--quick] [--repeats N] [--out DIR]
    scripts/with-lammps current python bench/bench_pair.py [--quick] [--repeats N] [--out DIR]

(``bench/run.sh`` runs both and combines them.) Every measurement is one
serial ``lmp`` subprocess (one MPI rank, one OpenMP thread, ``-screen none
-log FILE``) of the build on PATH; speed, the Pair share of the MPI task
timing breakdown and the memory per rank are read from its log. The
variants of one scene are run side by side, interleaved, in a rotating order
(ABCD, BCDA, ...), so that a slow spell of a shared machine hits all of them
alike; the report gives the median over the repeats and the min-max spread,
and the ratios are also formed repeat by repeat (paired).

Scenes (2D triangular lattice, a = 1, NVE + enforce2d, dt 0.005, skin 0.3):
  intact      periodic, T = 0.01; nothing breaks.
  fracturing  non-periodic in x (boundary s p p), pre-stretched along x by
              --prestrain and pulled apart at a uniform strain rate --rate
              (linear velocity profile; the two edge columns are held at
              their velocities with fix setforce 0 0 0): the lattice fractures
              during the timed run (thousands of broken bonds).
Variants (critical distance b = a (13/7)^(1/6) everywhere):
  ljbreak     pair_style lj/break, pair_coeff 1 1 1.0 1.0
  ljcut       pair_style lj/cut b, epsilon 1, sigma 2^(-1/6) (no breaking):
              the speed reference
  emulation   atom_style bond, create_bonds many (pairs < b), bond_style
              table (LJ bond), fix bond/break every step at b, WCA lj/cut
              contacts for non-bonded pairs (special_bonds lj/coul 0 1 1)
  bpm         BPM package (LAMMPS >= 4May2022): bond_style + pair_style
              bpm/spring, k = Pi''(a) = 72 D/a^2, critical strain (b-a)/a
"""

import argparse
import datetime
import hashlib
import json
import os
import platform
import re
import shutil
import socket
import statistics
import subprocess
import sys
import time
from pathlib import Path

from ljbreak.lab.common import REPO, report_check
from ljbreak.logio import error_lines, log_text
from ljbreak.lab.pairbench import (SCENES, SIZES, STRAIN_C, VARIANTS, bond_counts, check_run, make_deck, timed_run,
                                   write_bond_table)


LABELS = {
    "ljbreak": "lj/break",
    "ljcut": "lj/cut (reference, no breaking)",
    "emulation": "emulation: bond table + fix bond/break + WCA",
    "bpm": "BPM bpm/spring",
}

SHORT = {"ljbreak": "lj/break", "ljcut": "lj/cut", "emulation": "emulation", "bpm": "BPM"}


# ---------------------------------------------------------------------------
# Running and parsing

def lmp_info(lmp):
    """Version string and whether the BPM styles exist, from `lmp -h`."""
    try:
        text = subprocess.run([lmp, "-h"], capture_output=True, text=True, timeout=120,
                              env=run_env()).stdout
    except (OSError, subprocess.TimeoutExpired) as exc:
        sys.exit(f"cannot run {lmp} -h: {exc}")
    m = re.search(r"Large-scale Atomic/Molecular Massively Parallel Simulator - (.+)", text)
    version = m.group(1).strip() if m else "unknown"
    bond_styles = re.search(r"\* Bond styles:(.*?)\n\n\* ", text, re.S)
    pair_styles = re.search(r"\* Pair styles:(.*?)\n\n\* ", text, re.S)
    has_bpm = bool(bond_styles and pair_styles
                   and re.search(r"\bbpm/spring\b", bond_styles.group(1))
                   and re.search(r"\bbpm/spring\b", pair_styles.group(1)))
    return version, has_bpm


def tagint_size():
    """sizeof(tagint) of the running build, from its Python module (4 = smallbig)."""
    try:
        from lammps import lammps
        lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
        size = lmp.extract_setting("tagint")
        lmp.close()
        return int(size)
    except Exception:  # noqa: BLE001 - informative only
        return None


def plugin_file():
    """The ljbreakplugin.so that this environment loads (LJBREAK_PLUGIN or LAMMPS_PLUGIN_PATH)."""
    override = os.environ.get("LJBREAK_PLUGIN")
    if override:
        return Path(override)
    for d in os.environ.get("LAMMPS_PLUGIN_PATH", "").split(":"):
        if d and (Path(d) / "ljbreakplugin.so").is_file():
            return Path(d) / "ljbreakplugin.so"
    return None


def file_state(path):
    """sha256 (first 16 hex digits) and modification time of a file, or None."""
    if path is None or not Path(path).is_file():
        return None
    h = hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
    mtime = datetime.datetime.fromtimestamp(Path(path).stat().st_mtime).astimezone()
    return {"path": str(path), "sha256": h, "mtime": mtime.isoformat(timespec="seconds")}


def git_state():
    try:
        head = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=30).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--",
                                "plugin", "CMakeLists.txt"],
                               capture_output=True, text=True, timeout=30).stdout.strip()
        return head + ("+modified plugin sources" if dirty else "")
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"


PLUGIN_SNAPSHOT = None   # copy of the plugin library that every run of this call loads


def run_env():
    env = dict(os.environ)
    env["OMP_NUM_THREADS"] = "1"
    if PLUGIN_SNAPSHOT is not None:
        # current LAMMPS auto-loads from LAMMPS_PLUGIN_PATH; ljbreak.load (Debian) honours
        # LJBREAK_PLUGIN
        env["LAMMPS_PLUGIN_PATH"] = str(PLUGIN_SNAPSHOT.parent)
        env["LJBREAK_PLUGIN"] = str(PLUGIN_SNAPSHOT)
    return env


def run_one(lmp, deck_path, log_path, cpu, timeout):
    cmd = [lmp, "-nocite", "-in", str(deck_path), "-screen", "none", "-log", str(log_path)]
    preexec = (lambda: os.sched_setaffinity(0, {cpu})) if cpu is not None else None
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, env=run_env(),
                          preexec_fn=preexec, timeout=timeout)
    wall = time.monotonic() - t0
    text = log_text(log_path)
    if proc.returncode != 0:
        err = error_lines(text + proc.stdout + proc.stderr)
        raise RuntimeError(f"lmp exited with {proc.returncode}: "
                           + (err[-1] if err else (proc.stderr or proc.stdout)[-500:]))
    return text, wall


# ---------------------------------------------------------------------------
# Statistics and report

def med(xs):
    xs = [x for x in xs if x is not None]
    return statistics.median(xs) if xs else None


def summarize(runs):
    """Per (scene, variant) summary of its repeats."""
    sps = [r["steps_per_s"] for r in runs]
    atoms = runs[0]["atoms"]
    spc = [r["steps_per_cpu_s"] for r in runs if r.get("steps_per_cpu_s")]
    s = {
        "repeats": len(runs),
        "atoms": atoms,
        "steps": runs[0]["steps"],
        "steps_per_s": {"median": med(sps), "min": min(sps), "max": max(sps), "all": sps},
        "steps_per_cpu_s": ({"median": med(spc), "min": min(spc), "max": max(spc), "all": spc}
                            if spc else None),
        "cpu_percent": {"median": med([r.get("cpu_percent") for r in runs]),
                        "min": min((r.get("cpu_percent") or 0) for r in runs)},
        "pair_percent": med([r["pair_percent"] for r in runs]),
        "bond_percent": med([r["sections"].get("Bond", {}).get("percent") for r in runs]),
        "neigh_percent": med([r["sections"].get("Neigh", {}).get("percent") for r in runs]),
        "modify_percent": med([r["sections"].get("Modify", {}).get("percent") for r in runs]),
        "neigh_builds": med([r["neigh_builds"] for r in runs]),
        "mem_mb": med([r["mem_mb"] for r in runs]),
    }
    m = s["steps_per_s"]["median"]
    s["matom_steps_per_s"] = m * atoms / 1e6
    s["ns_per_atom_step"] = 1e9 / (m * atoms)
    s["mem_bytes_per_atom"] = s["mem_mb"] * 1024 * 1024 / atoms if s["mem_mb"] else None
    b = [r.get("bonds", {}) for r in runs]
    if b and b[0]:
        keys = b[0].keys()
        s["bonds"] = {k: [x.get(k) for x in b] for k in keys}
    return s


def paired_ratio(runs_a, runs_b, key="steps_per_s"):
    """Ratio of `key` A/B repeat by repeat (both lists in repeat order)."""
    byrep_b = {r["repeat"]: r.get(key) for r in runs_b}
    rs = [r[key] / byrep_b[r["repeat"]] for r in runs_a
          if r.get(key) and byrep_b.get(r["repeat"])]
    if not rs:
        return None
    return {"median": statistics.median(rs), "min": min(rs), "max": max(rs), "all": rs}


RATIOS = [
    # key, numerator, denominator, goal
    ("ljbreak_over_ljcut", "ljbreak", "ljcut", 0.9),
    ("ljbreak_over_emulation", "ljbreak", "emulation", 2.0),
    ("ljbreak_over_bpm", "ljbreak", "bpm", None),
]


def fmt(x, spec):
    return "n/a" if x is None else format(x, spec)


def broken_str(s):
    b = s.get("bonds")
    if not b or "broken_timed" not in b:
        return "n/a"
    vals = [v for v in b["broken_timed"] if v is not None]
    if not vals:
        return "n/a"
    lo, hi = min(vals), max(vals)
    return f"{lo}" if lo == hi else f"{lo}-{hi}"


def variant_table(sc):
    """A scene's table of variants (its summary), as markdown lines."""
    out = ["| variant | steps/s median (min-max) | Matom-step/s | ns/atom-step "
           "| CPU % median (min) | steps per CPU-s median (min-max) | Pair % "
           "| Bond % | Neigh % | neigh builds | MB/rank | bytes/atom | bonds broken in timed run |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for v in VARIANTS:
        s = sc["summary"].get(v)
        if s is None:
            why = sc.get("skipped", {}).get(v)
            if why:
                out.append(f"| {LABELS[v]} | skipped: {why} | | | | | | | | | | | |")
            continue
        st = s["steps_per_s"]
        sc_ = s.get("steps_per_cpu_s")
        cpu = s.get("cpu_percent") or {}
        cpus = (f"{fmt(cpu.get('median'), '.0f')} ({fmt(cpu.get('min'), '.0f')})")
        spcs = (f"{sc_['median']:.0f} ({sc_['min']:.0f}-{sc_['max']:.0f})" if sc_ else "n/a")
        out.append(
            f"| {LABELS[v]} | {st['median']:.0f} ({st['min']:.0f}-{st['max']:.0f}) "
            f"| {s['matom_steps_per_s']:.2f} | {s['ns_per_atom_step']:.1f} | {cpus} | {spcs} "
            f"| {fmt(s['pair_percent'], '.1f')} | {fmt(s['bond_percent'], '.1f')} "
            f"| {fmt(s['neigh_percent'], '.1f')} | {fmt(s['neigh_builds'], '.0f')} "
            f"| {fmt(s['mem_mb'], '.2f')} | {fmt(s['mem_bytes_per_atom'], '.0f')} "
            f"| {broken_str(s)} |")
    return out + [""]


def ratio_table(sc):
    """A scene's RATIOS (of medians, paired, per CPU second) against their goals, as markdown lines."""
    if not any(sc["ratios"].values()):
        return []
    out = ["| ratio of steps/s | of medians | paired per repeat: median (min-max) "
           "| per CPU-s: of medians | per CPU-s: paired median (min-max) | goal |",
           "|---|---|---|---|---|---|"]
    for k, num, den, goal in RATIOS:
        r = sc["ratios"].get(k)
        if not r:
            continue
        p = r["paired"]
        pc = r.get("per_cpu_s")
        ok = "" if goal is None else (" met" if r["of_medians"] >= goal else " NOT met")
        cpus = [((sc["summary"][x].get("cpu_percent") or {}).get("median") or 100)
                for x in (num, den)]
        if goal is not None and min(cpus) < 90:
            ok += " (CPU use < 90 %: contended, see per CPU-s)"
        pcs = (f"| {pc['of_medians']:.3f} | {pc['paired']['median']:.2f} "
               f"({pc['paired']['min']:.2f}-{pc['paired']['max']:.2f}) "
               if pc and pc.get("paired") else "| n/a | n/a ")
        out.append(f"| {SHORT[num]} / {SHORT[den]} "
                   f"| {r['of_medians']:.3f} | {p['median']:.2f} ({p['min']:.2f}-{p['max']:.2f}) "
                   + pcs + f"| {'-' if goal is None else '>= ' + str(goal)}{ok} |")
    return out + [""]


def memory_lines(sc):
    mem = {v: sc["summary"][v].get("mem_bytes_per_atom") for v in sc["summary"]}
    if not (mem.get("ljcut") and any(mem.get(v) for v in ("ljbreak", "emulation", "bpm"))):
        return []
    parts = [f"{SHORT[v]} {mem[v] - mem['ljcut']:+.0f}" for v in ("ljbreak", "emulation", "bpm") if mem.get(v)]
    return ["Memory per atom over lj/cut (bytes, from the log's MB per rank / atoms): " + ", ".join(parts) + ".", ""]


def markdown_build(res):
    """Markdown tables of one build's results."""
    meta = res["meta"]
    out = [f"### {meta['flavor']}: LAMMPS {meta['lammps_version']}", ""]
    out.append(f"{meta['date']}, host {meta['host']}, {meta['size']} size, "
               f"{meta['repeats']} interleaved repeats, one serial lmp process per run"
               + (f" pinned to CPU {meta['cpu']}" if meta.get("cpu") is not None else "")
               + f"; load average at start {meta['loadavg_start']}, at end {meta['loadavg_end']}.")
    pl = meta.get("plugin_used") or meta.get("plugin_start")
    if pl:
        out.append(f"Repository {meta.get('git', '?')}; plugin {pl.get('copied_from', pl['path'])} "
                   f"(sha256 {pl['sha256']}..., built {pl['mtime']}), a copy of which every run loaded.")
    for n in meta.get("notes", []):
        out.append(f"Note: {n}.")
    out.append("")
    for scene in SCENES:
        sc = res["scenes"].get(scene)
        if not sc:
            continue
        first = next(iter(sc["summary"].values()), None)
        natoms = first["atoms"] if first else "?"
        steps = first["steps"] if first else "?"
        out += [f"**{scene}** ({natoms} atoms, {steps} timed steps)", ""]
        out += variant_table(sc) + ratio_table(sc) + memory_lines(sc)
    if meta.get("tagint_bytes"):
        out.append(f"tagint is {meta['tagint_bytes']} bytes in this build. The log's memory counts "
                   "what the styles report (lj/break: its bond-list fix, atom->nmax slots); see "
                   "docs/benchmarks.md for the plugin's per-atom storage.")
        out.append("")
    if res.get("failures"):
        out.append("Failures:")
        for f in res["failures"]:
            out.append(f"- {f}")
        out.append("")
    return "\n".join(out)


def print_table(res):
    print()
    print(markdown_build(res))


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help="smoke test: 10,000 atoms, 50 + 500 steps")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved repeats (default 5)")
    ap.add_argument("--out", default=str(REPO / "build" / "bench"),
                    help="output folder (default build/bench/)")
    ap.add_argument("--scenes", default=",".join(SCENES), help="comma-separated subset")
    ap.add_argument("--variants", default=",".join(VARIANTS), help="comma-separated subset")
    ap.add_argument("--lmp", default=shutil.which("lmp") or "lmp", help="LAMMPS executable")
    ap.add_argument("--cpu", type=int, default=None, help="pin every lmp run to this CPU")
    ap.add_argument("--seed", type=int, default=4928459)
    ap.add_argument("--prestrain", type=float, default=None,
                    help="fracturing: x stretch before the run (default 1.05; 1.06 with --quick)")
    ap.add_argument("--rate", type=float, default=0.004,
                    help="fracturing: strain rate in 1/tau (default 0.004)")
    ap.add_argument("--bpm-strain", type=float, default=STRAIN_C,
                    help="BPM critical bond strain (default (b-a)/a = %.5f)" % STRAIN_C)
    ap.add_argument("--timeout", type=float, default=900, help="per run, seconds")
    ap.add_argument("--combine", nargs="+", metavar="JSON",
                    help="only combine results-*.json files into --out/results.{md,json}")
    return ap.parse_args(argv)


def subset(text, known, what):
    """The comma-separated names of ``text``, each one of ``known`` (else exit)."""
    names = [n for n in text.split(",") if n]
    for n in names:
        if n not in known:
            sys.exit(f"unknown {what} {n}")
    return names


def deck_config(args):
    """The decks' settings (:func:`ljbreak.lab.pairbench.make_deck`) of a command line."""
    c = dict(SIZES["quick" if args.quick else "full"])
    c.update(seed=args.seed, prestrain=args.prestrain or (1.06 if args.quick else 1.05), rate=args.rate,
             table_n=4000, bpm_strain=args.bpm_strain)
    return c


def snapshot_plugin(work, meta):
    """Copy the plugin library that every run of this call loads: a rebuild during the call
    (by someone else) cannot then mix two builds in one comparison."""
    global PLUGIN_SNAPSHOT
    src = plugin_file()
    if src is None:
        return
    snapdir = work / "plugin"
    snapdir.mkdir(exist_ok=True)
    PLUGIN_SNAPSHOT = (snapdir / "ljbreakplugin.so").resolve()
    shutil.copy2(src, PLUGIN_SNAPSHOT)
    meta["plugin_used"] = dict(file_state(PLUGIN_SNAPSHOT), copied_from=str(src))


def run_meta(args, flavor, version, c):
    size = "quick" if args.quick else "full"
    return {
        "flavor": flavor, "lammps_version": version, "lmp": args.lmp,
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "host": socket.gethostname(), "cpus": os.cpu_count(), "platform": platform.platform(),
        "size": size, "repeats": args.repeats, "cpu": args.cpu, "config": c,
        "loadavg_start": " ".join(f"{x:.2f}" for x in os.getloadavg()),
        "tagint_bytes": tagint_size(), "maxbond": 16,
        "command": " ".join([Path(sys.argv[0]).name] + sys.argv[1:]),
        "git": git_state(),
        "plugin_start": file_state(plugin_file()),
    }


def measure(args, deck, log, scene, variant, c):
    """One timed run: its record and the problems :func:`check_run` finds in it."""
    text, wall = run_one(args.lmp, deck, log, args.cpu, args.timeout)
    rec = timed_run(text)
    rec.update(wall_s=wall, bonds=bond_counts(variant, rec, text), log=str(log))
    probs = check_run(scene, variant, rec, c)
    rec.pop("thermo_rows", None)
    return rec, probs


def run_all(args, decks, scenes, variants, c, work):
    """Every repeat of every scene and variant, interleaved in a rotating order.

    Returns the runs by (scene, variant), the failures as text, and the (scene, variant)
    pairs that failed (not retried)."""
    runs = {(s, v): [] for s in scenes for v in variants}
    failures, failed = [], set()
    n_total, n_done = args.repeats * len(scenes) * len(variants), 0
    for rep in range(args.repeats):
        for si, s in enumerate(scenes):
            k = (rep + si) % len(variants)
            for v in variants[k:] + variants[:k]:          # rotate: ABCD, BCDA, ...
                n_done += 1
                if (s, v) in failed:
                    continue
                try:
                    rec, probs = measure(args, decks[s, v], work / f"{s}-{v}-r{rep}.log", s, v, c)
                except (RuntimeError, subprocess.TimeoutExpired, OSError) as exc:
                    print(f"[bench] FAILED {s}/{v} repeat {rep}: {exc}", flush=True)
                    failures.append(f"{s}/{v} repeat {rep}: {exc}")
                    failed.add((s, v))       # do not retry a variant that fails
                    continue
                rec["repeat"] = rep
                failures += [m for m in (f"{s}/{v} repeat {rep}: {p}" for p in probs) if m not in failures]
                runs[s, v].append(rec)
                print_run(f"{n_done}/{n_total} {s:10s} {v:9s} r{rep}", rec, probs)
    return runs, failures, failed


def print_run(head, rec, probs):
    bb = rec["bonds"]
    extra = f", broken in timed run {bb.get('broken_timed')}" if "broken_timed" in bb else ""
    print(f"[bench] {head}: {rec['steps_per_s']:8.1f} steps/s, CPU {fmt(rec['cpu_percent'], '.0f')} %, "
          f"Pair {fmt(rec['pair_percent'], '.1f')} %, {fmt(rec['mem_mb'], '.2f')} MB{extra}"
          + (f"  CHECK: {'; '.join(probs)}" if probs else ""), flush=True)


def scene_ratios(summ, runs, s):
    """The RATIOS of a scene's summaries: of the medians, paired, and per CPU second."""
    ratios = {}
    for key, num, den, goal in RATIOS:
        if num not in summ or den not in summ:
            continue
        ratios[key] = {"of_medians": summ[num]["steps_per_s"]["median"] / summ[den]["steps_per_s"]["median"],
                       "paired": paired_ratio(runs[s, num], runs[s, den]), "goal": goal}
        if summ[num]["steps_per_cpu_s"] and summ[den]["steps_per_cpu_s"]:
            ratios[key]["per_cpu_s"] = {
                "of_medians": summ[num]["steps_per_cpu_s"]["median"] / summ[den]["steps_per_cpu_s"]["median"],
                "paired": paired_ratio(runs[s, num], runs[s, den], "steps_per_cpu_s"),
            }
    return ratios


def results(meta, runs, failures, failed, scenes, variants, skipped):
    res = {"meta": meta, "scenes": {}, "failures": failures, "runs": {}}
    for s in scenes:
        summ = {v: summarize(runs[s, v]) for v in variants if runs[s, v]}
        sk = dict(skipped, **{v: "failed (see Failures)" for v in variants if (s, v) in failed and not runs[s, v]})
        res["scenes"][s] = {"summary": summ, "ratios": scene_ratios(summ, runs, s), "skipped": sk}
        res["runs"][s] = {v: runs[s, v] for v in variants}
    return res


def note_rebuild(meta):
    meta["loadavg_end"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    meta["plugin_end"] = file_state(plugin_file())
    if meta["plugin_start"] != meta["plugin_end"]:
        meta["notes"] = meta.get("notes", []) + [
            f"{meta['plugin_start']['path'] if meta['plugin_start'] else 'the plugin'} was rebuilt "
            "during this call; every run used the snapshot taken at the start "
            f"(sha256 {(meta.get('plugin_used') or {}).get('sha256')})"]


def main(argv=None):
    args = parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.combine:
        return combine(args.combine, out)

    flavor = os.environ.get("LJBREAK_FLAVOR", "unknown")
    c = deck_config(args)
    scenes, variants = subset(args.scenes, SCENES, "scene"), subset(args.variants, VARIANTS, "variant")
    version, has_bpm = lmp_info(args.lmp)
    skipped = {}
    if "bpm" in variants and not has_bpm:
        variants.remove("bpm")
        skipped["bpm"] = f"no BPM package (bond/pair bpm/spring) in LAMMPS {version}"

    work = out / f"work-{flavor}"
    work.mkdir(parents=True, exist_ok=True)
    c["table_file"] = str((work / "ljbond.table").resolve())
    write_bond_table(c["table_file"], 2001, 0.75, 1.5)
    decks = {}
    for s in scenes:
        for v in variants:
            decks[s, v] = work / f"{s}-{v}.in"
            decks[s, v].write_text(make_deck(s, v, c))
    meta = run_meta(args, flavor, version, c)
    snapshot_plugin(work, meta)
    print(f"[bench] {flavor}: LAMMPS {version}, {meta['size']}, {args.repeats} repeats, "
          f"scenes {scenes}, variants {variants}" + (f"; skipped {skipped}" if skipped else ""),
          flush=True)

    runs, failures, failed = run_all(args, decks, scenes, variants, c, work)
    note_rebuild(meta)
    res = results(meta, runs, failures, failed, scenes, variants, skipped)
    (out / f"results-{flavor}.json").write_text(json.dumps(res, indent=1))
    md = f"# lj/break benchmark: {flavor}\n\n" + markdown_build(res) + "\n"
    (out / f"results-{flavor}.md").write_text(md)
    print_table(res)
    print(f"[bench] wrote {out / f'results-{flavor}.json'} and {out / f'results-{flavor}.md'}")
    values, smoke = expected_ranges(res, c)
    return report_check(out, "bench_pair", values, failures, name=f"check-{flavor}.json", smoke=smoke)


def expected_ranges(res, c):
    """The numbers of a run that are checked (:func:`ljbreak.lab.common.report_check`), and
    those only reported (its ``smoke``).

    Checked, exactly: each variant's atoms (2 nx ny) and, where it has a network, the bonds
    it formed (3 per atom less the cut edges' for the fracturing scene). Speeds, memory and
    their ratios depend on the machine and its load, so no bound on them is derived: they
    are a smoke run, which must only give finite numbers."""
    values, smoke = {}, {}
    natoms = 2 * c["nx"] * c["ny"]
    for s, scene in res["scenes"].items():
        formed = 3 * natoms if s == "intact" else 3 * natoms - 4 * c["ny"]
        for v, summ in scene["summary"].items():
            values[f"{s}/{v} atoms"] = (summ["atoms"], natoms, natoms)
            counts = set(summ.get("bonds", {}).get("formed", ()))
            if counts:
                values[f"{s}/{v} bonds formed"] = (counts.pop() if len(counts) == 1 else None, formed, formed)
            smoke[f"{s}/{v} steps/s"] = summ["steps_per_s"]["median"]
            smoke[f"{s}/{v} MB per rank"] = summ["mem_mb"]
        for key, ratio in scene["ratios"].items():
            smoke[f"{s}: {key}"] = (ratio["paired"] or {}).get("median")
    return values, smoke


def combine(paths, out):
    results = []
    for p in paths:
        try:
            results.append(json.loads(Path(p).read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            print(f"[bench] cannot read {p}: {exc}", file=sys.stderr)
    if not results:
        return 1
    md = ["# lj/break benchmark results", ""]
    md.append("Produced by `bench/run.sh` (see docs/benchmarks.md). Each build's variants were "
              "measured side by side, interleaved; steps/s are medians over the repeats, "
              "(min-max) their spread; paired ratios are formed repeat by repeat.")
    md.append("")
    for r in results:
        md.append(markdown_build(r))
    (out / "results.md").write_text("\n".join(md) + "\n")
    (out / "results.json").write_text(json.dumps(
        {r["meta"]["flavor"]: r for r in results}, indent=1))
    print("\n".join(md))
    print(f"[bench] wrote {out / 'results.md'} and {out / 'results.json'}")
    return 1 if any(r.get("failures") for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
