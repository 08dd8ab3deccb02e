"""The ljbreak command: sweeps, post-processing, figures and reports.

Commands:

    ljbreak sweep OUT [--file sweep.toml] [--grid D=0.1,0.3] [--run "name=weak preset=weak"]
                      [--set size=small] [-j JOBS] [--np RANKS] [--gpu G] [--deck DECK]
                      [--run-timeout SECONDS] [--retry-failed] [--no-report] [--no-movie]
    ljbreak presets OUT [--size default]    the shipped parameter sets (weak, medium, strong)
    ljbreak report OUT [--times 20,40,60] [--no-movie]
                                            figures and report.md/.html of a sweep folder,
                                            or of a deck's outdir run by hand (lmp -in
                                            soil_layer.in -var outdir OUT), or of a folder
                                            of such outdirs
    ljbreak analyse RUN_DIR                 summary.json and series.npz of one run
    ljbreak calibrate FILE --density RHO --a A --sigma-t S [--E E] [--ucs U] --H H --gap G [--dimension 3]
                                            a soil and scene in SI -> the deck's -var set and
                                            its units, as a sweep file (docs/calibration.md)
    ljbreak check FILE...                   check LAMMPS dumps and logs
    ljbreak variables [--deck DECK]         the deck's overridable variables
    ljbreak status OUT                      each run: queued, running, ok, failed
    ljbreak deck-hash [--deck DECK]         the deck's identity (with its includes)
    ljbreak sweep|presets OUT ... --scheduler slurm [--partition P] [--time T] [--nodes N]
                      [--account A] [--sbatch 'OPTS'] [--launcher auto|srun|mpirun]
                      [--resubmit [S]]      submit as a SLURM job array

"ljbreak COMMAND --help" lists every option of a command. results.csv's columns
are explained under the report's table and in docs/python.md.

Exit status: 0 all runs ok (check: every file whole); 1 some runs
failed (recorded in results.csv); 2 bad input (check: a damaged,
truncated or incomplete file; message on stderr, no run that ended
touched); 4 a file could not be
written (a full disk, no permission: one line names it; no half-written file
is left); 130 interrupted (rerun the same command to continue the sweep).
"""

import argparse
import errno
import json
import os
import signal
import sys
from pathlib import Path

from . import layout, scenario
from .errors import LJBreakInputError
from .plan import MAX_RUNS
from .processes import STOP, check_stop
from .text import plural


#: Seconds a run of a sweep may take before it is stopped and recorded as failed:
#: generous (the ``large`` deck's stage 1 takes 15 min on 2 ranks), against a hang.
DEFAULT_RUN_TIMEOUT = 6 * 3600


def _positive(text):
    """argparse type: a whole number > 0."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be a whole number > 0")
    return n


def _seconds(text):
    """argparse type: seconds >= 0 (0: no limit)."""
    try:
        t = float(text)
    except ValueError:
        t = -1.0
    if not t >= 0 or t == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a number of seconds >= 0")
    return t


def _default_jobs(nprocs):
    return max(1, (os.cpu_count() or 1) // max(1, nprocs))


def _times(text):
    if not text:
        return None
    try:
        return [float(t) for t in text.split(",")]
    except ValueError:
        raise LJBreakInputError(f"--times {text!r}: expected numbers separated by commas") from None


def _runs_from_args(args):
    from .plan import check_size
    from .sweep import build_runs, load_spec_file, parse_assignment

    spec = load_spec_file(args.file) if args.file else {}
    fixed = dict(spec.get("set", {}))
    for item in args.set:
        name, (value,) = parse_assignment(item, multi=False)
        fixed[name] = value
    grid = dict(spec.get("grid", {}))
    for item in args.grid:
        name, values = parse_assignment(item)
        grid[name] = values
    runs = list(spec.get("runs", []))
    for item in args.run:
        entry = {}
        for word in item.split():
            name, (value,) = parse_assignment(word, multi=False)
            entry[name] = value
        runs.append(entry)
    deck = args.deck or spec.get("deck") or scenario.DECK
    jobs = args.jobs or spec.get("jobs")
    nprocs = args.np or spec.get("np") or 1
    if args.run_timeout is None and "run_timeout" in spec:
        args.run_timeout = spec["run_timeout"]
    # the size first, before any work that grows with it
    n = check_size(grid, runs, args.max_runs or spec.get("max_runs") or MAX_RUNS)
    _say(f"[ljbreak] planning a sweep of {plural(n, 'run')}")
    return build_runs(grid, runs, fixed), deck, jobs, int(nprocs)


def _say(line):
    print(line, file=sys.stderr, flush=True)


def _stop_on_sigterm():
    """SIGTERM (timeout, a batch system) stops a sweep like Ctrl-C, also while it plans.

    Both also set :data:`ljbreak.processes.STOP`, which the sweep's loops check: a
    KeyboardInterrupt raised while Python runs a destructor is lost.
    """
    def stop(signum, frame):
        STOP.set()
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # (not if ignored)
        signal.signal(signal.SIGINT, stop)


def _run_sweep(folder, runs, deck, jobs, nprocs, args):
    from . import slurm
    from .precheck import check_values
    from .runner import lammps_problem
    from .sweep import Sweep

    if args.scheduler == "slurm":
        opts = _slurm_options(args, nprocs)
        slurm.check(opts, runs=len(runs))
    else:
        given = [f"--{k}" for k in SLURM_ONLY if getattr(args, k, None) is not None]
        if given:
            raise LJBreakInputError(f"{', '.join(given)}: only with --scheduler slurm (this "
                                    f"sweep would run here)")
        slurm.refuse_if_active(Path(folder))
    # after the options' own checks, which need no LAMMPS, and before the deck's, which do
    why = lammps_problem(gpu=bool(args.gpu))
    if why:
        raise LJBreakInputError((f"--gpu {args.gpu}: " if args.gpu else "") + why
                                + " (nothing was written)")
    sweep = Sweep(folder, runs, deck=deck, nprocs=nprocs, gpus=args.gpu)
    check_stop()
    if not sweep.continuing:
        check_values(sweep.deck, runs, folder=sweep.folder, log=_say)
    if args.scheduler == "slurm":
        return _submit(sweep, opts, args)
    jobs = int(jobs or _default_jobs(nprocs))
    timeout = DEFAULT_RUN_TIMEOUT if args.run_timeout is None else args.run_timeout
    state = "continuing" if sweep.continuing else "starting"
    _say(f"[ljbreak] {state} sweep of {plural(len(runs), 'run')} in {sweep.folder} "
         f"({min(jobs, len(runs))} at a time, {plural(nprocs, 'rank')} each)")
    try:
        summaries = sweep.run(jobs=jobs, progress=not args.no_progress,
                              retry_failed=args.retry_failed, run_timeout=timeout or None)
    except KeyboardInterrupt:
        ended = getattr(sweep, "ended_count", None)
        _say("\n[ljbreak] interrupted: " + (f"{ended:,} of " if ended is not None else "")
             + f"{plural(len(sweep.runs), 'run')}" + (" ended" if ended is not None else "")
             + "; run the same command again to continue the sweep")
        return 130
    failed = [s for s in summaries if s and s.get("status") != "ok"]
    table = sweep.folder / layout.TABLE
    if not args.no_report:
        from .report import make_figures, write_report
        figs = make_figures(sweep.folder, times=_times(args.times), movie=not args.no_movie,
                            log=_say)
        md, html = write_report(sweep.folder, figs)
        for note in figs["notes"]:
            print(f"[ljbreak] note: {note}", file=sys.stderr)
        print(f"[ljbreak] report: {html} ({md.name}), figures in {sweep.folder / layout.FIGURES}")
    print(f"[ljbreak] results: {table}")
    for s in failed:
        whose = (" (environment: retried on the next run of the sweep)"
                 if s.get("failure") == "environment" else "")
        _say(f"[ljbreak] failed{whose}: {s.get('run_id')}: {s.get('reason')}")
    print(f"[ljbreak] output folder: {sweep.folder}")
    return 1 if failed else 0


#: Options of ``--scheduler slurm`` that a local sweep refuses.
SLURM_ONLY = ("partition", "time", "nodes", "account", "sbatch", "resubmit")
#: ``--resubmit``'s default: SLURM may signal up to a minute late; stopping and sbatch take less.
DEFAULT_RESUBMIT = 300


def _slurm_options(args, nprocs):
    """:class:`ljbreak.slurm.Options` from the command line."""
    import shlex

    from .slurm import Options
    return Options(ranks=nprocs, partition=args.partition, time=args.time, nodes=args.nodes,
                   account=args.account, extra=shlex.split(args.sbatch or ""),
                   launcher=args.launcher, throttle=args.jobs, resubmit=args.resubmit)


def _submit(sweep, opts, args):
    """``--scheduler slurm``: submit what is left of the sweep and return; exit status 0."""
    from .slurm import submit

    res = submit(sweep, opts, retry_failed=args.retry_failed,
                 log=lambda line: print(line, file=sys.stderr))
    _say(f"[ljbreak] {plural(len(res['submitted']), 'run')} submitted, {len(res['active']):,} "
         f"still queued or running, {res['ended']:,} ended, in {sweep.folder}")
    print(f"[ljbreak] follow: ljbreak status {sweep.folder}; when done: ljbreak report "
          f"{sweep.folder}")
    print(f"[ljbreak] output folder: {sweep.folder}")
    return 0


def cmd_sweep(args):
    _stop_on_sigterm()
    try:
        runs, deck, jobs, nprocs = _runs_from_args(args)
        check_stop()
        return _run_sweep(args.folder, runs, deck, jobs, nprocs, args)
    except KeyboardInterrupt:  # (one while the runs run is told in _run_sweep)
        _say("\n[ljbreak] interrupted before any run started")
        return 130


def cmd_presets(args):
    from .sweep import build_runs

    _stop_on_sigterm()

    runs = build_runs(runs=[{"name": p, "preset": p} for p in scenario.PRESETS],
                      fixed={"size": args.size} if args.size else None)
    return _run_sweep(args.folder, runs, args.deck or scenario.DECK, args.jobs, args.np or 1, args)


def cmd_report(args):
    from .report import collect, make_figures, write_report

    folder = Path(args.folder)
    runs = collect(folder, _say)
    figs = make_figures(folder, times=_times(args.times), movie=not args.no_movie, log=_say,
                        runs=runs)
    md, html = write_report(folder, figs, title=runs.title, runs=runs)
    for note in figs["notes"]:
        print(f"[ljbreak] note: {note}", file=sys.stderr)
    print(f"[ljbreak] report: {html} ({md.name})")
    return 0


def cmd_analyse(args):
    from .postprocess import summarize_run

    summary = summarize_run(args.run_dir)
    print(json.dumps(summary, indent=2, sort_keys=True))
    return 0


def cmd_calibrate(args):
    import shlex

    from . import calibrate as cal
    from .fileio import write_atomic
    from .loader import CHECKOUT

    q = cal.quantity
    targets = {k: q(v, "stress", f"--{k.replace('_', '-')}") for k, v in
               (("E", args.E), ("sigma_t", args.sigma_t), ("ucs", args.ucs)) if v is not None}
    lab = cal.Lab.read(args.lab or (CHECKOUT or Path.cwd()) / "docs" / "data" / cal.LAB_TABLES[args.dimension])
    if lab.dimension != args.dimension:
        raise LJBreakInputError(f"--lab {args.lab}: a {lab.dimension}D table (stresses in D/a^{lab.dimension}), "
                                f"but --dimension is {args.dimension}")
    result = cal.calibrate(
        q(args.density, "density", "--density"), q(args.a, "length", "--a"), targets,
        q(args.gravity, "acceleration", "--gravity"), q(args.H, "length", "--H"),
        q(args.gap, "length", "--gap"), W=q(args.W, "length", "--W") if args.W else None,
        duration=q(args.duration, "time", "--duration") if args.duration else None,
        match=args.match, poisson=args.poisson, lab=lab, D=args.lj_D, a_lj=args.lj_a, m=args.lj_m)
    given = {k: v for k, v in vars(args).items() if v is not None and k not in ("func", "command", "file")}
    command = shlex.join(["ljbreak", "calibrate", args.file,
                          *[w for k, v in given.items() for w in (f"--{k.replace('_', '-')}", str(v))]])
    write_atomic(args.file, cal.sweep_text(result, command))
    print("\n".join(cal.report_lines(result)))
    print(f"[ljbreak] constants: {lab.source} (D = a = 1, {lab.packings} packings); "
          f"sweep file: {args.file} (ljbreak sweep OUT --file {args.file})")
    return 0


def _check_file(path, require):
    """One line on one file for ``check``; LJBreakInputError if it is damaged."""
    from .dumpio import read_bond_dump, scan_dump
    from .logio import read_log

    head = path.read_bytes()[:4096] if path.is_file() else b""
    if b"ITEM: ENTRIES" in head:
        return f"{path}: local dump, {plural(len(read_bond_dump(path)), 'frame')}"
    if head.startswith(b"ITEM:") or path.suffix in (".lammpstrj", ".dump"):
        index = scan_dump(path, required=("id", "x", "y", *require), constant_count=False)
        steps = (f"step {index.steps[0]}" if index.n_frames == 1
                 else f"steps {index.steps[0]}..{index.steps[-1]}")
        return (f"{path}: dump, {plural(index.n_frames, 'frame')}, {steps}, "
                f"{plural(index.n_atoms, 'atom')} in the first, columns {' '.join(index.columns)}")
    log = read_log(path)
    if not log.finished and not log.errors:
        raise LJBreakInputError(
            f"{path}: the log is truncated or incomplete: its runs are whole, but LAMMPS "
            f"never printed 'Total wall time' (cut short, killed, or still going)")
    rows = sum(len(b.data) for b in log.blocks)
    return (f"{path}: log, LAMMPS {log.version or 'version unknown'}, "
            f"{plural(len(log.blocks), 'run')}, {plural(rows, 'thermo row')}"
            + (f", last error: {log.errors[-1]}" if log.errors else ""))


def cmd_check(args):
    for name in args.files:
        print(_check_file(Path(name), args.require))
    return 0


def variable_lines(deck):
    """The lines of ``ljbreak variables``: name, default, what it is.

    A default that the deck computes shows the number it comes to at the deck's own
    defaults (size default) and its formula in plain text; one that follows the size says
    so; one computed from the deck's internal variables shows the number (its formula's
    words would be the deck's internal names).
    """
    from .deckvars import deck_variables, evaluated_defaults

    internal = {}
    variables = deck_variables(deck, internal)
    defaults = evaluated_defaults(variables, internal)
    size = variables.get("size")
    lines = []
    for v in variables.values():
        d = defaults[v.name]
        note = "[set by the sweep] " if v.name in scenario.RESERVED else ""
        shown, desc = d.value, v.description
        scales = size is not None and "size" in d.depends_on and v.name != "scale"
        where = f" at size {size.default}" if scales else ""
        if d.evaluated and d.by_deck:   # its formula's words are the deck's internal names
            desc += f" (default computed by the deck from the values above: {d.value}{where}"
            desc += ", scales with size)" if scales else ")"
        elif d.evaluated and d.formula:
            desc += f" (default {d.formula}: {d.value}{where}"
            desc += ", scales with size)" if scales else ")"
        elif d.formula:
            shown, desc = "computed", f"{desc} (default {d.formula}, computed by the deck)"
        lines.append(f"{v.name:14s} {shown:10s} {note}{desc}")
    return lines


def cmd_variables(args):
    for line in variable_lines(args.deck or scenario.DECK):
        print(line)
    return 0


def cmd_status(args):
    from .status import cmd_status as status

    return status(args)


def cmd_deck_hash(args):
    from .sweep import deck_hash

    deck = Path(args.deck or scenario.DECK)
    if not deck.is_file():
        raise LJBreakInputError(f"--deck {deck}: no such file")
    digest = deck_hash(deck)
    print(digest[:8] if args.short else digest)
    return 0


def _scheduler_options(p):
    g = p.add_argument_group("scheduler", "run the sweep as a SLURM job array (docs/cluster.md)")
    g.add_argument("--scheduler", choices=("local", "slurm"), default="local",
                   help="local: here, -j at a time (default); slurm: submit with sbatch and return")
    g.add_argument("--partition", help="SLURM partition (checked with sinfo)")
    g.add_argument("--time", help="time limit per run: MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS")
    g.add_argument("--nodes", type=_positive, help="nodes per run (the --np ranks spread over them)")
    g.add_argument("--account", help="SLURM account to charge")
    g.add_argument("--resubmit", type=_positive, nargs="?", const=DEFAULT_RESUBMIT, metavar="S",
                   help="S seconds before the --time limit (default %(const)s), a task stops its "
                        "run and submits its successor, which continues it from its last restart")
    g.add_argument("--sbatch", metavar="'OPTIONS'", help="more sbatch options, e.g. '--mem=4G --qos=long'")
    g.add_argument("--launcher", choices=("auto", "srun", "mpirun"), default="auto",
                   help="how a task starts its --np ranks (auto: mpirun for MPICH, else srun)")


def _sweep_options(p):
    p.add_argument("-j", "--jobs", type=_positive, help="runs at the same time (default: cores / ranks)")
    p.add_argument("--np", type=_positive, help="MPI ranks per run: each run under mpirun -np N "
                                                "(LJBREAK_MPIRUN overrides the launcher)")
    p.add_argument("--gpu", type=_positive, default=0, metavar="G",
                   help="each run on G devices of LAMMPS's GPU package (-sf gpu -pk gpu G "
                        "neigh no; the gpu flavour: scripts/with-lammps gpu)")
    p.add_argument("--run-timeout", type=_seconds, metavar="SECONDS",
                   help=f"stop a run still going after this long and record it as failed "
                        f"(default {DEFAULT_RUN_TIMEOUT} s; 0: no limit)")
    p.add_argument("--deck", help=f"input deck (default {scenario.DECK})")
    p.add_argument("--no-progress", action="store_true",
                   help="one line per run, no progress bar (away from a terminal: plain lines)")
    p.add_argument("--max-runs", type=_positive, metavar="N",
                   help=f"allow a sweep of up to N runs (default {MAX_RUNS:,}: a larger one is "
                        f"refused before any work)")
    p.add_argument("--retry-failed", action="store_true",
                   help="redo runs recorded as failed by themselves (those failed by their "
                        "environment, a full disk or a kill, are redone anyway)")
    p.add_argument("--no-report", action="store_true", help="no figures and report")
    _report_options(p)
    _scheduler_options(p)


def _report_options(p):
    p.add_argument("--times", metavar="T1,T2,...",
                   help="times of the snapshot figures, comma-separated (default: from t_remove "
                        "to the end)")
    p.add_argument("--no-movie", action="store_true", help="no GIF of the first run's frames")


def parser():
    p = argparse.ArgumentParser(prog="ljbreak", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=__doc__.split("\n\n", 1)[1])
    from ._version import full_version
    p.add_argument("--version", action="version", version=f"ljbreak {full_version()}")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("sweep", help="run a sweep over deck variables")
    s.add_argument("folder", help="sweep folder (new, empty, or this sweep's own to continue it)")
    s.add_argument("--file", help="sweep file (.toml, .yaml)")
    s.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2",
                   help="vary NAME over the values (all combinations with other --grid)")
    s.add_argument("--run", action="append", default=[], metavar="'NAME=V ...'",
                   help="one run with these variables (name=LABEL labels it)")
    s.add_argument("--set", action="append", default=[], metavar="NAME=V", help="for every run")
    _sweep_options(s)
    s.set_defaults(func=cmd_sweep)
    s = sub.add_parser("presets", help="the shipped parameter sets weak, medium, strong")
    s.add_argument("folder")
    s.add_argument("--size", default=None, help="the deck's size (small, default, large)")
    _sweep_options(s)
    s.set_defaults(func=cmd_presets)
    s = sub.add_parser("report", help="figures and report of a sweep folder or of hand runs")
    s.add_argument("folder", help="a sweep folder (ljbreak sweep OUT), a deck's outdir run by "
                                  "hand (lmp -in soil_layer.in -var outdir DIR), or a folder "
                                  "of such outdirs")
    _report_options(s)
    s.set_defaults(func=cmd_report)
    s = sub.add_parser("analyse", help="post-process one run folder")
    s.add_argument("run_dir")
    s.set_defaults(func=cmd_analyse)
    s = sub.add_parser("calibrate", help="a soil and scene in SI -> the deck's values and units")
    s.add_argument("file", help="the sweep file to write (.toml)")
    s.add_argument("--density", required=True, help="the soil's density, e.g. '1800 kg/m3'")
    s.add_argument("--a", "--grain", dest="a", required=True, help="the particle size (bond length), e.g. '0.4 m'")
    s.add_argument("--E", help="Young's modulus, e.g. '30 MPa'")
    s.add_argument("--sigma-t", dest="sigma_t", help="tensile strength, e.g. '30 kPa'")
    s.add_argument("--ucs", help="unconfined compressive strength, e.g. '150 kPa'")
    s.add_argument("--poisson", type=float, help="the soil's Poisson's ratio (compared, not matched)")
    s.add_argument("--match", choices=["E", "sigma_t", "ucs"], help="the stress target that fixes D")
    s.add_argument("--gravity", default="9.81 m/s2", help="default '9.81 m/s2'")
    s.add_argument("--H", required=True, help="the layer's thickness, e.g. '5 m'")
    s.add_argument("--gap", required=True, help="the cavity's width, e.g. '8 m'")
    s.add_argument("--W", help="the periodic window (default 10/3 gap, at least gap + 4 H)")
    s.add_argument("--dimension", type=int, choices=[2, 3], default=2,
                   help="2 (default; a slab of unit depth) or 3 (a W x W layer over a disc of diameter gap)")
    s.add_argument("--duration", help="a fixed time after the removal (default t_end auto: when the outcome "
                                      "is settled)")
    s.add_argument("--lab", help="the lab table (default docs/data/lab_summary.csv, 3D lab3d_summary.csv)")
    for name in ("D", "a", "m"):
        s.add_argument(f"--lj-{name}", dest=f"lj_{name}", type=float, default=1.0,
                       help=f"the deck's {name} (the LJ unit system is free; default 1)")
    s.set_defaults(func=cmd_calibrate)
    s = sub.add_parser("check", help="check LAMMPS dump and log files")
    s.add_argument("files", nargs="+")
    s.add_argument("--require", action="append", default=[], metavar="COLUMN",
                   help="a column a dump must have (e.g. damage)")
    s.set_defaults(func=cmd_check)
    s = sub.add_parser("variables", help="list the deck's overridable variables")
    s.add_argument("--deck")
    s.set_defaults(func=cmd_variables)
    s = sub.add_parser("status", help="each run of a sweep: queued, running, ok, failed")
    s.add_argument("folder")
    s.set_defaults(func=cmd_status)
    s = sub.add_parser("deck-hash", help="the deck's SHA-256 with the files it includes "
                                         "(sweep.json's deck_sha256)")
    s.add_argument("--deck", help=f"input deck (default {scenario.DECK})")
    s.add_argument("--short", action="store_true", help="its first 8 hex digits")
    s.set_defaults(func=cmd_deck_hash)
    return p


def main(argv=None):
    """Entry point of the ``ljbreak`` console script."""
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except LJBreakInputError as err:
        print(f"ljbreak: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a full disk, a read-only folder: say where, not a traceback
        where = f"{err.filename}: " if err.filename else ""
        print(f"ljbreak: error: {where}{err.strerror or err} "
              f"(errno {err.errno}{', ' + errno.errorcode.get(err.errno, '') if err.errno else ''})",
              file=sys.stderr)
        return 4


if __name__ == "__main__":
    sys.exit(main())
