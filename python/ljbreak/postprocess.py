"""Post-process one soil-layer run folder into ``summary.json`` and ``series.npz``.

A run folder (made by :mod:`ljbreak.sweep`, or by hand) holds
``params.json`` (the ``-var`` values set), ``runner.json`` (versions and
the deck's variables as LAMMPS held them, from :mod:`ljbreak.runner`) and
``out/``, the deck's ``outdir``. ``summarize_run`` reads the stage-2
thermo data from the log (exact: the plugin's own counts) and the soil
particles from the dumps (MDAnalysis, :mod:`ljbreak.analysis`), and writes:

* ``summary.json``: status, parameters, the table's numbers (final and peak
  sag, broken-bond fraction, fragment count, time of first break, wall
  time, LAMMPS and plugin versions), and a one-word outcome;
* ``series.npz``: time series and per-frame arrays for the figures.
"""

import json
from pathlib import Path

import numpy as np

from . import scenario
from .analysis import DamageMap, Fragments, LayerProfile, MidspanSag, critical_distance
from .dumpio import open_dump, read_bond_dump
from .errors import LJBreakInputError
from .fileio import read_json, write_atomic
from .logio import last_error, read_log

#: Clusters smaller than this count as debris, not as fragments.
MIN_FRAGMENT = 3


def _float(variables, name, default=None):
    try:
        return float(variables[name])
    except (KeyError, TypeError, ValueError):
        if default is None:
            raise LJBreakInputError(f"the run's variables lack a numeric {name!r}") from None
        return default


def stage2_thermo(log, dt):
    """Stage-2 thermo rows (the blocks with the sag column), joined.

    The time is ``Step * dt``: stage 2 resets the step to 0 at t = 0, while
    the ``Time`` column of LAMMPS 2021 keeps counting stage 1 (its
    ``reset_timestep`` does not reset the elapsed time).

    Parameters
    ----------
    log : ljbreak.logio.LogData
    dt : float
        The deck's timestep.

    Returns
    -------
    dict of str to numpy.ndarray
        Keyed by meaning (:data:`ljbreak.scenario.THERMO`).

    Raises
    ------
    LJBreakInputError
        If the log has no stage-2 thermo output.
    """
    blocks = [i for i, b in enumerate(log.blocks) if scenario.STAGE2_COLUMN in b.columns]
    if not blocks:
        raise LJBreakInputError(f"{log.path}: no stage-2 thermo output (no column "
                                f"{scenario.STAGE2_COLUMN}); did stage 2 start?")
    raw = log.thermo(blocks)
    missing = [c for c in scenario.THERMO.values() if c not in raw]
    if missing:
        raise LJBreakInputError(f"{log.path}: stage-2 thermo lacks columns {' '.join(missing)}")
    out = {meaning: raw[col] for meaning, col in scenario.THERMO.items()}
    out["time"] = out["step"] * float(dt)
    return out


def run_folder_outdir(run_dir):
    """The deck's output folder of a run folder, after checking what the folder is.

    A sweep's run folder holds the deck's outdir as ``out/``; a folder that a
    deck run wrote by hand (``lmp -in soil_layer.in -var outdir DIR``) is its
    own outdir.

    Raises
    ------
    LJBreakInputError
        Naming what the folder is and what ``ljbreak analyse`` wants.
    """
    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise LJBreakInputError(f"{run_dir}: no such folder")
    if not run_dir.is_dir():
        raise LJBreakInputError(f"{run_dir} is a file, not a run folder")
    if (run_dir / "sweep.json").is_file():
        raise LJBreakInputError(
            f"{run_dir} is a sweep folder, not one run: analyse one of its runs "
            f"({run_dir / 'runs' / 'ID'}), or draw the sweep's report with 'ljbreak report {run_dir}'")
    if (run_dir / "out").is_dir():
        return run_dir / "out"
    if (run_dir / scenario.LOG).is_file() or (run_dir / scenario.MARKER).is_file():
        return run_dir
    raise LJBreakInputError(
        f"{run_dir} is not a run folder: expected a sweep's run folder (with out/{scenario.LOG} "
        f"and out/{scenario.MARKER}) or a soil-layer deck's outdir (with {scenario.LOG} and "
        f"{scenario.MARKER})")


def check_dump_end(path, last_time, t_end, dump_dt, dt):
    """Raise unless the dump's last frame is the last one the deck writes before ``t_end``."""
    if not t_end - dump_dt - 0.5 * dt <= last_time <= t_end + 0.5 * dt:
        raise LJBreakInputError(
            f"{path}: the last frame is at t = {last_time:g}, but the log ends at t_end = "
            f"{t_end:g} and frames come every {dump_dt:g}: the dump is truncated or belongs "
            f"to another run; not analysed")


def outcome(summary):
    """A one-word verdict: ``broke-through``, ``cracked`` or ``intact``.

    ``broke-through``: the soil fell apart into several fragments and the
    midspan dropped more than the layer is thick; ``cracked``: some bonds
    broke; ``intact``: none did.
    """
    if summary.get("broken_bonds", 0) == 0:
        return "intact"
    if summary.get("fragments", 1) >= 2 and summary.get("final_sag", 0) > summary.get("H", np.inf):
        return "broke-through"
    return "cracked"


def summarize_run(run_dir, write=True):
    """Analyse a finished run folder.

    Parameters
    ----------
    run_dir : str or os.PathLike
    write : bool
        Write ``summary.json`` and ``series.npz`` into the folder.

    Returns
    -------
    dict
        The summary.

    Raises
    ------
    LJBreakInputError
        The run did not finish (no completion marker), or its log or dumps
        are missing, empty, truncated or lack columns.
    """
    run_dir = Path(run_dir)
    out = run_folder_outdir(run_dir)
    params = read_json(run_dir / "params.json")
    runner = read_json(run_dir / "runner.json")
    if not (out / scenario.MARKER).is_file():
        why = last_error(out / scenario.LOG) or last_error(run_dir / "startup.log") or "no error in the log"
        raise LJBreakInputError(f"{out}: the run did not finish (no {scenario.MARKER}): {why}")
    # a hand-run deck folder has no runner.json: the deck's parameter line has what is needed
    var = runner.get("variables") or scenario.logged_parameters(out / scenario.LOG)
    dt = _float(var, "dt")
    D, a, m = _float(var, "D"), _float(var, "a"), _float(var, "m")
    b = _float(var, "b", critical_distance(a))
    width = _float(var, "Wb", _float(var, "W", 0.0))
    t_remove = _float(var, "t_remove")

    log = read_log(out / scenario.LOG)
    th = stage2_thermo(log, dt)
    time, broken, intact, sag = th["time"], th["broken"], th["intact"], th["sag"]
    t_end = _float(var, "t_end")
    if time[-1] < t_end - 0.5 * dt:
        raise LJBreakInputError(
            f"{log.path}: the stage-2 thermo output ends at t = {time[-1]:g}, before "
            f"t_end = {t_end:g}: the log is truncated or the run was cut short; not analysed "
            f"(any summary.json already there is kept)")
    after = time >= t_remove - 1e-9
    first = np.nonzero(broken > 0)[0]

    u = open_dump(out / scenario.FRAMES, dt=dt, types=(scenario.SOIL_TYPE,), mass=m,
                  required=("id", "type", "x", "y", "damage"), extra=("damage",))
    soil = u.atoms
    check_dump_end(out / scenario.FRAMES, u.trajectory[-1].time, t_end, _float(var, "dump_dt"), dt)
    # Periodic in x (the deck's boundary p f p); y made long so nothing wraps there.
    box = np.array([width, 1e6, 1e6, 90, 90, 90]) if width > 0 else None
    sag_dump = MidspanSag(soil, x_mid=_float(var, "xmid", width / 2), width=2 * a).run()
    profile = LayerProfile(soil, n_bins=40).run()
    damage = DamageMap(soil, cutoff=b, method="column", grid=(60, 8)).run()
    bonds_file = out / scenario.BONDS
    if bonds_file.is_file():
        bonds = read_bond_dump(bonds_file, D=D, a=a)
        frag = Fragments(soil, cutoff=b, method="dumped", bonds=bonds,
                         min_size=MIN_FRAGMENT).run()
    else:  # dump_bonds no: rebuild the network from the t = 0 frame
        frag = Fragments(soil, cutoff=b, method="bonds", box=box, min_size=MIN_FRAGMENT).run()

    total = intact[-1] + broken[-1]
    summary = {
        "status": "ok",
        "run_id": params.get("run_id", run_dir.name),
        "name": params.get("name", ""),
        "params": params.get("vars", {}),
        "N": int(_float(var, "N", soil.n_atoms)),
        "D": D, "a": a, "H": _float(var, "Heff", _float(var, "H", np.nan)),
        "gap": _float(var, "gap", np.nan), "t_remove": t_remove, "t_end": float(time[-1]),
        "final_sag": float(sag[-1]),
        "peak_sag": float(sag[after].max()) if after.any() else float(sag.max()),
        "broken_bonds": int(broken[-1]),
        "broken_fraction": float(broken[-1] / total) if total else 0.0,
        "broken_before_removal": int(broken[~after].max()) if (~after).any() else 0,
        "fragments": int(frag.results.n_fragments[-1]),
        "debris_particles": int(frag.results.n_debris[-1]),
        "fragment_method": frag.method,
        "first_break_time": float(time[first[0]]) if len(first) else None,
        "mean_damage": float(damage.results.mean[-1]),
        "energy_drift_before_removal": float(np.ptp(th["budget"][~after])) if (~after).any() else None,
        "wall_time": runner.get("wall_time"),
        "lammps_version": log.version or str(runner.get("lammps_version", "")),
        "plugin_version": runner.get("plugin_version", "unknown"),
        "flavor": runner.get("flavor", ""),
        "n_frames": int(u.trajectory.n_frames),
    }
    summary["outcome"] = outcome(summary)
    if write:
        np.savez_compressed(
            run_dir / "series.npz",
            thermo_time=time, thermo_sag=sag, thermo_broken=broken, thermo_intact=intact,
            thermo_kinetic=th["kinetic"], thermo_potential=th["potential"],
            thermo_released=th["released"], thermo_budget=th["budget"],
            frame_time=sag_dump.results.time, frame_sag=sag_dump.results.sag,
            n_fragments=frag.results.n_fragments, largest=frag.results.largest,
            mean_damage=damage.results.mean, damage_grid=damage.results.grid,
            grid_xedges=damage.results.xedges, grid_yedges=damage.results.yedges,
            profile_x=profile.results.x, profile_top=profile.results.top,
            profile_bottom=profile.results.bottom, profile_deflection=profile.results.deflection,
        )
        write_atomic(run_dir / "summary.json", json.dumps(summary, indent=2, sort_keys=True) + "\n")
    return summary
