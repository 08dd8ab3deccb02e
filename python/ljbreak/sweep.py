"""Parameter sweeps over deck variables: plan, run side by side, resume, tabulate.

A sweep is a list of runs, each a set of ``-var NAME VALUE`` overrides of
one input deck. It comes from a grid (every combination), a list, or a
small TOML/YAML file::

    # sweep.toml
    deck = "inputs/soil_layer.in"      # optional, default: the soil-layer deck
    [set]                              # every run
    size = "small"
    [grid]                             # all combinations
    D = [0.1, 0.3, 1.0]
    gap = [20, 30]
    [[runs]]                           # and/or explicit runs (a name is optional)
    name = "weak"
    preset = "weak"

The sweep folder::

    SWEEP/sweep.json        what the sweep is (deck and its hash, runs): resume checks it
    SWEEP/stage1-cache/     the deck's stage-1 restarts, shared by all runs (-var cache)
    SWEEP/runs/ID/          params.json, runner.json, startup.log, stdout.txt,
                            out/ (the deck's outdir), summary.json, series.npz
    SWEEP/results.csv       one row per run, rewritten after every run

Every run is its own process (:mod:`ljbreak.runner`), at most ``jobs`` at a
time, or each under ``mpirun -np N``. A run is finished once its
``summary.json`` exists: ``status`` ``ok``, or ``failed`` with the reason
(exit status, the log's last ``ERROR`` line). A restarted sweep skips
finished runs, clears and redoes unfinished ones. Runs that share every
stage-1 variable share one stage-1 restart: the first of them runs alone
and computes it, the others start once it is there.
"""

import csv
import fcntl
import hashlib
import io
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path

from . import scenario
from .deckvars import check_names
from .errors import LJBreakInputError
from .fileio import read_json, write_atomic
from .logio import last_error
from .mpirun import mpirun_prefix

#: Columns of results.csv after the parameters.
METRICS = ("final_sag", "peak_sag", "broken_fraction", "broken_bonds", "fragments",
           "first_break_time", "outcome", "wall_time", "lammps_version", "plugin_version")

_SPEC_KEYS = {"deck", "set", "grid", "runs", "jobs", "np", "run_timeout"}


@dataclass
class Run:
    """One run of a sweep.

    Attributes
    ----------
    vars : dict of str to str
        ``-var`` overrides (``outdir`` and ``cache`` are added by the sweep).
    name : str
        Optional label (e.g. the preset), shown in tables and figures.
    run_id : str
        Folder name: a readable part and a hash of ``vars``.
    """

    vars: dict
    name: str = ""
    run_id: str = field(default="")

    def __post_init__(self):
        if not self.run_id:
            self.run_id = make_run_id(self.vars, self.name)

    @property
    def label(self):
        return self.name or " ".join(f"{k}={v}" for k, v in self.vars.items()) or self.run_id


def _value(v):
    """A sweep value as the string LAMMPS gets; only scalars are allowed."""
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float, str)):
        return str(v)
    raise LJBreakInputError(f"a deck variable's value must be a number or a string, not {v!r}")


def _count(value, what, zero_ok=False):
    """``value`` as a whole number > 0 (or >= 0), else a named error."""
    try:
        n = int(value)
        if isinstance(value, bool) or n != float(value):
            raise ValueError
    except (TypeError, ValueError):
        n = None
    if n is None or n < 0 or (n == 0 and not zero_ok):
        raise LJBreakInputError(f"{what} = {value!r}: must be a whole number "
                                f"{'>= 0' if zero_ok else '> 0'}")
    return n


def make_run_id(variables, name=""):
    """Stable folder name of a run: ``name`` or the values, then a hash of all values."""
    digest = hashlib.sha256(json.dumps(variables, sort_keys=True).encode()).hexdigest()[:8]
    readable = name or "_".join(f"{k}{v}" for k, v in variables.items()) or "default"
    readable = re.sub(r"[^A-Za-z0-9.+-]+", "-", readable).strip("-")[:48] or "run"
    return f"{readable}-{digest}"


def parse_assignment(text, multi=True):
    """``NAME=V1,V2,...`` to ``(NAME, [V1, V2, ...])``.

    Raises
    ------
    LJBreakInputError
        Without ``=``, an empty name or no value.
    """
    name, sep, values = text.partition("=")
    name = name.strip()
    items = [v.strip() for v in values.split(",")] if multi else [values.strip()]
    if not sep or not name or not all(items) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        raise LJBreakInputError(f"cannot read {text!r}: expected NAME=VALUE"
                                + (" or NAME=V1,V2,..." if multi else ""))
    return name, items


def load_spec_file(path):
    """Read a sweep file (``.toml``, ``.yaml`` or ``.yml``).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    dict
        With keys among ``deck``, ``set``, ``grid``, ``runs``, ``jobs``, ``np``.

    Raises
    ------
    LJBreakInputError
        Unknown format, a syntax error (with its position) or a wrong structure.
    """
    path = Path(path)
    if not path.is_file():
        raise LJBreakInputError(f"{path}: no such sweep file")
    text = path.read_text(errors="replace")
    suffix = path.suffix.lower()
    try:
        if suffix == ".toml":
            import tomllib
            spec = tomllib.loads(text)
        elif suffix in (".yaml", ".yml"):
            import yaml
            spec = yaml.safe_load(text)
        else:
            raise LJBreakInputError(f"{path}: a sweep file must end in .toml, .yaml or .yml")
    except LJBreakInputError:
        raise
    except Exception as err:  # tomllib.TOMLDecodeError, yaml.YAMLError
        raise LJBreakInputError(f"{path}: malformed sweep file: {err}") from None
    if spec is None or spec == {}:
        raise LJBreakInputError(f"{path}: the sweep file is empty: it defines no runs "
                                f"(give set, grid or runs)")
    if not isinstance(spec, dict):
        raise LJBreakInputError(f"{path}: malformed sweep file: the top level must be a table "
                                f"with keys {', '.join(sorted(_SPEC_KEYS))}")
    unknown = set(spec) - _SPEC_KEYS
    if unknown:
        raise LJBreakInputError(f"{path}: malformed sweep file: unknown key(s) "
                                f"{', '.join(sorted(unknown))}; allowed: {', '.join(sorted(_SPEC_KEYS))}")
    for key, kind in (("set", dict), ("grid", dict), ("runs", list)):
        if key in spec and not isinstance(spec[key], kind):
            raise LJBreakInputError(f"{path}: malformed sweep file: '{key}' must be a "
                                    f"{'table' if kind is dict else 'list of tables'}")
    for name, values in spec.get("grid", {}).items():
        if not isinstance(values, list) or not values:
            raise LJBreakInputError(f"{path}: malformed sweep file: grid.{name} must be a "
                                    f"non-empty list of values")
    for k, r in enumerate(spec.get("runs", [])):
        if not isinstance(r, dict):
            raise LJBreakInputError(f"{path}: malformed sweep file: runs[{k}] must be a table")
    if not (spec.get("set") or spec.get("grid") or spec.get("runs")):
        raise LJBreakInputError(f"{path}: the sweep file defines no runs (its set, grid and "
                                f"runs are empty or missing)")
    for key in ("jobs", "np", "run_timeout"):
        if key in spec:
            spec[key] = _count(spec[key], f"{path}: {key}", zero_ok=key == "run_timeout")
    if "deck" in spec:
        deck = Path(spec["deck"])
        spec["deck"] = str(deck if deck.is_absolute() else (path.parent / deck).resolve()
                           if (path.parent / deck).exists() else deck.resolve())
    return spec


def build_runs(grid=None, runs=None, fixed=None):
    """The runs of a sweep: explicit ``runs`` then every combination of ``grid``.

    Parameters
    ----------
    grid : dict of str to list, optional
    runs : list of dict, optional
        Each a mapping of variables (``name`` is a label, not a variable).
    fixed : dict, optional
        Variables of every run (a run's own values win).

    Returns
    -------
    list of Run

    Raises
    ------
    LJBreakInputError
        On non-scalar values or two runs with the same variables.
    """
    fixed = {k: _value(v) for k, v in (fixed or {}).items()}
    out = []
    for r in runs or []:
        r = dict(r)
        name = str(r.pop("name", ""))
        out.append(Run({**fixed, **{k: _value(v) for k, v in r.items()}}, name))
    grid = grid or {}
    if grid:
        names = list(grid)
        for combo in product(*[[_value(v) for v in grid[n]] for n in names]):
            out.append(Run({**fixed, **dict(zip(names, combo))}))
    if not out:
        out.append(Run(dict(fixed)))
    seen = {}
    for r in out:
        if r.run_id in seen:
            raise LJBreakInputError(f"two runs of the sweep have the same variables: {r.label}")
        seen[r.run_id] = r
    return out


def deck_hash(deck):
    return hashlib.sha256(Path(deck).read_bytes()).hexdigest()


def _die_with_parent():
    """In the child: get SIGTERM when the sweep process dies, even by SIGKILL (Linux)."""
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def _stop_leftovers(run_dir, timeout=30.0):
    """Kill what still runs in ``run_dir`` from an interrupted sweep (Linux /proc).

    A sweep killed outright (SIGKILL) leaves its runners to the parent-death
    signal, which a runner may outlive for a while; one that still runs would
    write into the folder that the resumed sweep clears and reuses.
    """
    mark = f"--run-dir\0{run_dir}\0".encode()
    proc_dir = Path("/proc")
    if not proc_dir.is_dir():
        return
    deadline = time.time() + timeout
    while time.time() < deadline:
        alive = []
        for entry in proc_dir.iterdir():
            if not entry.name.isdigit() or int(entry.name) == os.getpid():
                continue
            try:
                if mark in (entry / "cmdline").read_bytes():
                    alive.append(int(entry.name))
            except OSError:
                continue
        if not alive:
            return
        for pid in alive:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        time.sleep(0.1)


class Sweep:
    """A sweep in a folder: create or resume it, run it, write its table.

    Parameters
    ----------
    folder : str or os.PathLike
    runs : list of Run
    deck : str or os.PathLike
    nprocs : int
        MPI ranks per run (1: no mpirun).
    stage1_vars : sequence of str, optional
        Variables that decide stage 1 (default: the deck's, see
        :func:`ljbreak.scenario.stage1_variables`).

    Raises
    ------
    LJBreakInputError
        Unknown deck variables, or a folder that holds something else
        (checked before anything is written).
    """

    def __init__(self, folder, runs, deck=scenario.DECK, nprocs=1, stage1_vars=None):
        self.folder = Path(folder).resolve()
        self.deck = Path(deck).resolve()
        self.runs = list(runs)
        self.nprocs = int(nprocs)
        names = sorted({k for r in self.runs for k in r.vars})
        check_names(names, self.deck, reserved=scenario.RESERVED)
        self.stage1_vars = tuple(stage1_vars or scenario.stage1_variables(self.deck))
        self.identity = {
            "deck": str(self.deck), "deck_sha256": deck_hash(self.deck), "nprocs": self.nprocs,
            "runs": [{"run_id": r.run_id, "name": r.name, "vars": r.vars} for r in self.runs],
        }
        self._check_folder()

    # -- the folder -------------------------------------------------------------
    @property
    def manifest(self):
        return self.folder / "sweep.json"

    def run_dir(self, run):
        return self.folder / "runs" / run.run_id

    def _check_folder(self):
        f = self.folder
        if f.exists() and not f.is_dir():
            raise LJBreakInputError(f"{f} is a file, not a sweep folder")
        # (a lone sweep.lock: a sweep that died before writing its manifest)
        if not f.exists() or not [p for p in f.iterdir() if p.name != "sweep.lock"]:
            self.resuming = False
            return
        if not self.manifest.is_file():
            raise LJBreakInputError(
                f"{f} is not empty and holds no sweep.json: it is not a sweep folder; "
                f"give a new or empty folder")
        old = read_json(self.manifest)
        mine = self.identity
        theirs = {k: old.get(k) for k in mine}
        if mine != theirs:
            what = [k for k in mine if mine[k] != theirs[k]]
            raise LJBreakInputError(
                f"{f} holds another sweep (its {', '.join(what).replace('deck_sha256', 'deck contents')} "
                f"differ from this one's); give a new folder, or rerun that sweep's own command "
                f"to resume it")
        self.resuming = True

    def lock(self):
        """Take the folder's lock (refuse a second sweep process in it)."""
        self.folder.mkdir(parents=True, exist_ok=True)
        # "a": a refused second sweep must not truncate the running one's pid
        self._lock_file = open(self.folder / "sweep.lock", "a")
        try:
            fcntl.flock(self._lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise LJBreakInputError(f"{self.folder}: another sweep process is running in this "
                                    f"folder") from None
        self._lock_file.truncate(0)
        self._lock_file.write(f"{os.getpid()}\n")
        self._lock_file.flush()

    def write_manifest(self):
        """Write ``sweep.json`` once (kept on resume)."""
        if self.manifest.is_file():
            return
        from . import __version__
        self.folder.mkdir(parents=True, exist_ok=True)
        data = {**self.identity, "created": time.strftime("%Y-%m-%d %H:%M:%S"),
                "ljbreak_version": __version__, "stage1_vars": list(self.stage1_vars)}
        write_atomic(self.manifest, json.dumps(data, indent=2) + "\n")

    # -- state of runs ----------------------------------------------------------
    def summary(self, run):
        """A run's ``summary.json`` (None while unfinished, or when damaged: it is redone)."""
        s = read_json(self.run_dir(run) / "summary.json", default=None, corrupt=None)
        return s if isinstance(s, dict) and s.get("status") in ("ok", "failed") else None

    def finished(self, run, retry_failed=False):
        s = self.summary(run)
        return s is not None and (s.get("status") == "ok" or not retry_failed)

    def stage1_key(self, run):
        return tuple((k, run.vars.get(k)) for k in self.stage1_vars)

    # -- running ----------------------------------------------------------------
    def run_command(self, run, launcher=None):
        """The argv of one run: ``launcher`` (default: mpirun for ``nprocs`` ranks) and the runner."""
        rd = self.run_dir(run)
        variables = {**run.vars, "outdir": str(rd / "out"), "cache": str(self.folder / "stage1-cache")}
        launcher = mpirun_prefix(self.nprocs) if launcher is None else list(launcher)
        cmd = [*launcher, sys.executable, "-m", "ljbreak.runner",
               "--deck", str(self.deck), "--run-dir", str(rd)]
        for k, v in variables.items():
            cmd += ["--var", k, v]
        return cmd

    def prepare_run(self, run, launcher=None):
        """Clear an unfinished attempt, write ``params.json`` and ``command.txt``; the argv."""
        rd = self.run_dir(run)
        if rd.exists():  # an unfinished attempt: clear it (nothing finished is in it)
            _stop_leftovers(rd)
            shutil.rmtree(rd)
        rd.mkdir(parents=True)
        write_atomic(rd / "params.json", json.dumps(
            {"run_id": run.run_id, "name": run.name, "vars": run.vars,
             "deck": str(self.deck), "nprocs": self.nprocs}, indent=2) + "\n")
        cmd = self.run_command(run, launcher)
        write_atomic(rd / "command.txt", " ".join(cmd) + "\n")
        return cmd

    def _start(self, run):
        rd = self.run_dir(run)
        cmd = self.prepare_run(run)
        out = open(rd / "stdout.txt", "w")
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True, preexec_fn=_die_with_parent)
        out.close()
        return proc

    def record(self, run, rc, wall, timed_out=None):
        """Record a run whose process ended (or was stopped after ``timed_out`` s); its summary."""
        rd = self.run_dir(run)
        s = self.summary(run)
        if rc == 0 and s is not None and s.get("status") == "ok" and not timed_out:
            s["wall_time"] = wall
        else:
            reason = None
            if timed_out:
                reason = (f"timed out: still running after {timed_out:g} s, stopped "
                          f"(the sweep's --run-timeout)")
            elif s is not None and s.get("reason"):
                reason = s["reason"]
            runner = read_json(rd / "runner.json", corrupt={})
            reason = (reason or last_error(rd / "out" / scenario.LOG)
                      or last_error(rd / "startup.log") or runner.get("reason")
                      or _reason_from_output(rd / "stdout.txt"))
            if not reason and rc == 0:
                reason = "the runner exited without writing summary.json"
            code = f"killed by signal {-rc}" if rc < 0 else f"exit status {rc}"
            s = {"status": "failed", "reason": f"{reason} ({code})" if reason else code,
                 "exit_code": rc, "wall_time": wall, "run_id": run.run_id, "name": run.name,
                 "params": run.vars, "lammps_version": runner.get("lammps_version", ""),
                 "plugin_version": runner.get("plugin_version", "")}
        write_atomic(rd / "summary.json", json.dumps(s, indent=2, sort_keys=True) + "\n")
        return s

    def run(self, jobs=1, progress=True, retry_failed=False, stream=None, run_timeout=None):
        """Run every unfinished run; return the list of summaries (None: not run).

        Parameters
        ----------
        jobs : int
            Runs at the same time.
        run_timeout : float, optional
            Seconds a run may take; a run still going then is stopped and
            recorded as failed (timed out). None or 0: no limit.
        progress : bool
            A tqdm bar (done, running, failed, ETA); else one line per run.
        retry_failed : bool
            Run again the runs recorded as failed.
        stream : file, optional
            Where progress goes (default stderr).

        Raises
        ------
        KeyboardInterrupt
            After stopping the running runs (they are redone on resume).
        """
        from tqdm import tqdm

        stream = stream or sys.stderr
        self.lock()
        self.write_manifest()
        (self.folder / "stage1-cache").mkdir(exist_ok=True)
        pending = [r for r in self.runs if not self.finished(r, retry_failed)]
        done_before = len(self.runs) - len(pending)
        failed = sum(1 for r in self.runs if (self.summary(r) or {}).get("status") == "failed"
                     and r not in pending)
        # A stage-1 group is seeded once one of its runs has finished ok: its restart exists.
        # (After a failed first run, the next run of the group computes it, again alone.)
        seeded = {self.stage1_key(r) for r in self.runs
                  if (self.summary(r) or {}).get("status") == "ok"}
        running = {}
        bar = tqdm(total=len(self.runs), initial=done_before, unit="run", file=stream,
                   disable=not progress, dynamic_ncols=True, desc="sweep")

        def status():
            bar.set_postfix_str(f"running {len(running)}, failed {failed}", refresh=True)

        status()
        try:
            while pending or running:
                for r in list(pending):
                    if len(running) >= max(1, jobs):
                        break
                    key = self.stage1_key(r)
                    if key not in seeded and any(self.stage1_key(o) == key for o, _, _ in running.values()):
                        continue  # the group's first run is computing stage 1
                    running[r.run_id] = (r, self._start(r), time.time())
                    pending.remove(r)
                    status()
                for rid, (r, proc, t0) in list(running.items()):
                    rc = proc.poll()
                    late = run_timeout and rc is None and time.time() - t0 > run_timeout
                    if rc is None and not late:
                        continue
                    if late:
                        _stop(proc)
                        rc = proc.returncode
                    del running[rid]
                    s = self.record(r, rc, time.time() - t0, timed_out=run_timeout if late else None)
                    if s["status"] == "ok":
                        seeded.add(self.stage1_key(r))
                    else:
                        failed += 1
                    bar.update(1)
                    status()
                    if not progress:
                        print(f"[sweep] {r.label}: {s['status']}"
                              + (f" ({s.get('reason')})" if s["status"] != "ok" else ""),
                              file=stream, flush=True)
                    self.write_table()
                time.sleep(0.1)
        except BaseException:
            for r, proc, _ in running.values():
                _stop(proc)
            try:
                self.write_table()
            except OSError:
                pass  # the error being raised (e.g. the disk is full) is the one to report
            raise
        finally:
            bar.close()
        self.write_table()
        return [self.summary(r) for r in self.runs]

    # -- the table ----------------------------------------------------------------
    def table_rows(self):
        """Rows of the results table (dicts), in sweep order."""
        params = []
        for r in self.runs:
            params += [k for k in r.vars if k not in params]
        rows = []
        for r in self.runs:
            s = self.summary(r) or {"status": "pending"}
            row = {"run_id": r.run_id, "name": r.name, "status": s.get("status")}
            row.update({k: r.vars.get(k, "") for k in params})
            row.update({k: _cell(s.get(k)) for k in METRICS})
            row["reason"] = s.get("reason", "") if s.get("status") != "ok" else ""
            rows.append(row)
        return rows

    def write_table(self):
        """Write ``results.csv`` atomically; return its path."""
        rows = self.table_rows()
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
        path = self.folder / "results.csv"
        write_atomic(path, buf.getvalue())
        return path


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return v


def _reason_from_output(path):
    """The telling line of a dead run's output: an ERROR, a signal, a Python error."""
    try:
        lines = [s.strip() for s in Path(path).read_text(errors="replace").splitlines() if s.strip()]
    except OSError:
        return None
    for pattern in (r"^ERROR", r"Segmentation fault|signal \d+|Killed|Aborted",
                    r"^\w*(Error|Exception)\b.*:"):
        hits = [s for s in lines if re.search(pattern, s)]
        if hits:
            return hits[-1]
    return lines[-1] if lines else None


def _stop(proc):
    """Stop a run's process group: SIGTERM, then SIGKILL after 5 s."""
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=5)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    except ProcessLookupError:
        pass


def read_table(path):
    """``results.csv`` as a list of dicts.

    Raises
    ------
    LJBreakInputError
        No such file, or one that cannot be read as the table.
    """
    path = Path(path)
    if not path.is_file():
        raise LJBreakInputError(f"{path}: no results table (has the sweep run?)")
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise LJBreakInputError(f"{path}: unreadable results table ({err}); rerun the sweep's "
                                f"command, which rewrites it") from None
    if rows and not {"run_id", "status"} <= set(rows[0]):
        raise LJBreakInputError(f"{path}: not a results table of a sweep (no run_id and "
                                f"status columns)")
    return rows
