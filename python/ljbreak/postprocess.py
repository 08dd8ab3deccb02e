"""Post-process one soil-layer run folder into ``summary.json`` and ``series.npz``.

A run folder (:mod:`ljbreak.layout`: made by :mod:`ljbreak.sweep`, or a
deck's outdir run by hand) holds the deck's outputs. :func:`summarize_run`
checks that they are whole, reads the stage-2 thermo data from the log
(exact: the plugin's own counts) and the soil particles from the dumps
(MDAnalysis, :mod:`ljbreak.analysis`), with the run's parameters from
:class:`ljbreak.runparams.RunParams`, and writes:

* ``summary.json``: status, parameters (``W``, ``H``, ``t_end`` as given; the
  derived ``box_width``, ``layer_thickness`` and the last thermo time
  ``t_last`` under their own names), the table's numbers (final and peak
  sag, broken-bond fraction, fragment count, time of first break, wall
  time, LAMMPS and plugin versions), the outcome by cracks (``crack_outcome``),
  whether any bond broke (``any_bond_broken``, yes/no) and why stage 2 ended
  (``ended_by``: rest, fallen or t_max with ``-var t_end auto``, t_end); in 3D
  (``-var dimension 3``) also the subsidence bowl and the crater (:mod:`ljbreak.sinkhole`);
* ``series.npz``: the analysis results (:class:`ljbreak.series.RunResults`),
  which the figures and the report draw; in 3D also ``sinkhole.npz``
  (:class:`ljbreak.sinkhole.SinkholeResults`). The 2D analyses then see the layer from
  the side (x and y; the sag is over the disc's axis, the cracks and fragments are 3D).

:func:`finish_run` is what the runner calls as its last step.
"""

import json
import tempfile
from pathlib import Path

import numpy as np

from . import layout, scenario
from .analysis import DamageMap, Fragments, LayerProfile, MidspanSag, Snapshots
from .cracks import Cracks
from .dumpio import open_dump, read_bond_dump, read_frames
from .errors import LJBreakInputError
from .fileio import read_json, write_atomic
from .logio import last_error, read_log
from .parts import joined_dumps, run_parts
from .record import read_record
from .runparams import RunParams
from .series import RunResults
from .sinkhole import SERIES_3D, analyse_3d
from .units import run_units, si_values

#: Clusters smaller than this count as debris, not as fragments.
MIN_FRAGMENT = 3
#: A crack this long (in H) makes a run ``cracked`` by :func:`crack_outcome`.
CRACK_MIN = 0.25
#: Bonds born longer than this times b: counted apart, and left out of ``longest_crack_formed``.
BORN_BELOW = 0.98
#: Work to break a bond from rest, Pi(b) - Pi(a) = (1 - (a/b)^6)^2 D = (6/13)^2 D at the default b.
FRACTURE_WORK = (6 / 13) ** 2


def _write_json(path, data):
    write_atomic(path, json.dumps(data, indent=2, sort_keys=True, default=str) + "\n")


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


def check_dump_end(path, last_time, t_end, dump_dt, dt):
    """Raise unless the dump's last frame is the last one the deck writes before ``t_end``."""
    if not t_end - dump_dt - 0.5 * dt <= last_time <= t_end + 0.5 * dt:
        raise LJBreakInputError(
            f"{path}: the last frame is at t = {last_time:g}, but the log ends at t = "
            f"{t_end:g} and frames come every {dump_dt:g}: the dump is truncated or belongs "
            f"to another run; not analysed")


def _thickness(summary):
    """The layer's whole-row thickness: ``layer_thickness`` (a summary from before it had
    the key held it under ``H``)."""
    return summary.get("layer_thickness", summary.get("H", np.inf))


def broke_through(summary):
    """Whether the soil fell apart into several fragments and the midspan dropped more than
    the layer is thick (bonds broke, ``fragments >= 2`` and ``final_sag > layer_thickness``)."""
    return (summary.get("broken_bonds", 0) > 0 and summary.get("fragments", 1) >= 2
            and summary.get("final_sag", 0) > _thickness(summary))


def crack_outcome(summary, min_length=CRACK_MIN):
    """The run's outcome (the ``crack_outcome`` column): ``broke-through``, ``cracked`` or
    ``intact``, by cracks, not single bonds.

    ``broke-through``: :func:`broke_through`; ``cracked``: the longest crack of broken
    soil-soil bonds (:mod:`ljbreak.cracks`) is at least ``min_length`` times the layer's
    thickness (``layer_thickness``) long; ``intact``:
    neither. Without the bonds dump (no ``longest_crack``) a run that did not break through
    gets None: no verdict. Whether any bond at all broke is ``any_bond_broken``, apart.
    """
    if broke_through(summary):
        return "broke-through"
    if summary.get("longest_crack") is None:
        return None
    return "cracked" if summary["longest_crack"] >= min_length * _thickness(summary) else "intact"


def crack_numbers(soil, bonds, p, removed_ids):
    """The table's crack columns (:class:`ljbreak.cracks.Cracks` at the end of the run):
    broken soil-soil and soil-obstacle bonds, cracks, the longest one (in a, absolute) with
    and without the bonds born within 2 % of b, and when a crack first reached CRACK_MIN
    times the layer's thickness."""
    kw = dict(bonds=bonds, a=p.a, b=p.b, width=p.box_width, ignore=removed_ids,
              dimension=p.dimension)
    cracks = Cracks(soil, **kw).run()
    formed = Cracks(soil, born_below=BORN_BELOW, **kw).run()
    r = cracks.results
    return {"broken_soil": int(r.broken_soil[-1]), "broken_support": int(r.broken_support[-1]),
            "cracks": int(r.n_cracks[-1]), "longest_crack": float(r.longest[-1]),
            "longest_crack_formed": float(formed.results.longest[-1]),
            "born_near_b": formed.results.born_near_b,
            "first_crack_time": cracks.first_time(CRACK_MIN * p.layer_thickness)}


def gravity_work(u, soil, p):
    """Work of gravity on the soil from the last frame before ``t_remove`` (the layer at
    rest on the whole obstacle) to the last one: N m g times the drop of its mean height."""
    times = np.array([ts.time for ts in u.trajectory])
    before = np.nonzero(times <= p.t_remove + 0.5 * p.dt)[0]
    if not len(before):
        return {"work_gravity": None}
    u.trajectory[int(before[-1])]
    y0 = float(soil.positions[:, 1].mean())
    u.trajectory[-1]
    return {"work_gravity": soil.n_atoms * p.m * p.g * (y0 - float(soil.positions[:, 1].mean()))}


def after_removal(logs, p):
    """The first stage-2 thermo row after the gap's removal (the run that starts at
    ``t_remove``; the joined series keeps the row before it), as a dict; None if absent."""
    step = round(p.t_remove / p.dt)
    for log in logs:
        for block in log.blocks:
            if scenario.STAGE2_COLUMN in block.columns and len(block.data) \
                    and block.data[0, block.columns.index("Step")] == step:
                return {m: block.data[0, block.columns.index(c)]
                        for m, c in scenario.THERMO.items() if c in block.columns}
    return None


def removal_energies(th, start, p, work_gravity):
    """Energies from just after the removal (thermo row ``start``) to ``t_end``; pe holds
    gravity's: the kinetic energy at the end and its peak, the change of the pair (elastic)
    energy, the energy released by breaking, and the bonds broken times the work to break
    one from rest (FRACTURE_WORK D)."""
    if start is None:
        return {}
    after = th["time"] >= p.t_remove - 0.5 * p.dt
    out = {"kinetic_end": float(th["kinetic"][-1]), "kinetic_peak": float(th["kinetic"][after].max()),
           "released_after_removal": float(th["released"][-1] - start["released"]),
           "fracture_work": FRACTURE_WORK * p.D * float(th["broken"][-1] - start["broken"])}
    pe_change = float(th["potential"][-1] - start["potential"])
    out["elastic_change"] = None if work_gravity is None else pe_change + work_gravity
    return out


def _check_finished(out, run_dir):
    if not (out / scenario.MARKER).is_file():
        why = (last_error(out / scenario.LOG) or last_error(run_dir / layout.STARTUP)
               or "no error in the log")
        raise LJBreakInputError(f"{out}: the run did not finish (no {scenario.MARKER}): {why}")


def end_of_run(parts, p):
    """When and why stage 2 ended: (time, reason). The last part's record says it (its
    ``end`` event); a run made before the deck recorded it ended at its number ``t_end``
    (reason None).

    Raises
    ------
    LJBreakInputError
        A ``-var t_end auto`` run whose record does not say when it ended.
    """
    ended = read_record(parts[-1].folder).ended
    if ended and ended.get("t") is not None:
        return float(ended["t"]), ended.get("reason")
    if p.t_end is None:
        raise LJBreakInputError(f"{parts[-1].folder / scenario.RECORD}: a t_end auto run whose "
                                f"record has no end event: not analysed")
    return p.t_end, None


def _check_thermo_end(log, time, p, t_stop):
    if time[-1] < t_stop - 0.5 * p.dt:
        raise LJBreakInputError(
            f"{log.path}: the stage-2 thermo output ends at t = {time[-1]:g}, before "
            f"its end t = {t_stop:g}: the log is truncated or the run was cut short; not analysed "
            f"(any summary.json already there is kept)")


def obstacle(path, p, removed_count):
    """The obstacle at t = 0 (dump ``path``) and the part of it that the deck deletes at
    ``t_remove``.

    The deck deletes the particles of its region block ``|x - xmid| <= gap/2``
    (bounds included; in 3D of its cylinder, within gap/2 of the axis x = z = xmid);
    the count is checked against ``removed_count``, the one the deck recorded (None:
    not checked).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray, numpy.ndarray)
        x, y, the removed mask and the atom IDs.
    """
    (frame,) = read_frames(path, item="ATOMS")
    x, y = frame["x"], frame["y"]
    off = np.abs(x - p.xmid)
    if p.dimension == 3:
        off = np.hypot(off, frame["z"] - p.xmid)
    removed = off <= 0.5 * p.gap + 1e-9 * max(1.0, p.box_width)
    n = int(removed.sum())
    if removed_count is not None and int(removed_count) != n:
        raise LJBreakInputError(
            f"{path}: {n} obstacle {'particle lies' if n == 1 else 'particles lie'} within "
            f"gap/2 of {'the axis' if p.dimension == 3 else 'xmid'}, but the deck's record says {removed_count} "
            f"{'was' if removed_count == 1 else 'were'} removed")
    return x, y, removed, frame["id"].astype(np.int64)


def joined_thermo(logs, parts, dt):
    """:func:`stage2_thermo` of a run's parts as one series: each part's rows before the
    step its successor continued from, then the successor's."""
    series = [stage2_thermo(log, dt) for log in logs]
    stops = [after.start for after in parts[1:]] + [None]
    keep = [np.ones(len(th["step"]), bool) if stop is None else th["step"] < stop
            for th, stop in zip(series, stops)]
    return {k: np.concatenate([th[k][m] for th, m in zip(series, keep)]) for k in series[0]}


def analyse(frames, bonds_file, obstacle_file, p, removed_count, th):
    """Run the analyses on a finished run's dumps (joined over its parts, :mod:`ljbreak.parts`);
    (summary numbers, :class:`RunResults`, :class:`ljbreak.sinkhole.SinkholeResults` in 3D
    else None)."""
    u, columns = open_dump(frames, dt=p.dt, mass=p.m,
                           required=("id", "type", "x", "y", "z", "damage"), extra=("damage",))
    soil = u.atoms
    check_dump_end(frames, u.trajectory[-1].time, float(th["time"][-1]), p.dump_dt, p.dt)
    # Periodic in x (the deck's boundary p f p; 3D: in z too); y made long so nothing wraps there.
    box = np.array([p.box_width, 1e6, p.box_width if p.dimension == 3 else 1e6, 90, 90, 90])
    axis = dict(z_mid=p.xmid, dimension=3) if p.dimension == 3 else {}
    sag = MidspanSag(soil, x_mid=p.xmid, width=2 * p.a, **axis).run()
    profile = LayerProfile(soil, n_bins=40).run()
    damage = DamageMap(soil, cutoff=p.b, method="columns", grid=(60, 8), columns=columns).run()
    snaps = Snapshots(soil, width=p.box_width, columns=columns).run()
    ox, oy, removed, oid = obstacle(obstacle_file, p, removed_count)
    numbers = {}
    if bonds_file is not None:
        bonds = read_bond_dump(bonds_file, D=p.D, a=p.a)
        frag = Fragments(soil, cutoff=p.b, method="dumped", bonds=bonds,
                         min_size=MIN_FRAGMENT).run()
        numbers.update(crack_numbers(soil, bonds, p, oid[removed]))
    else:  # dump_bonds no: rebuild the network from the t = 0 frame, as the deck formed it
        frag = Fragments(soil, cutoff=p.bond_form * p.b, method="bonds", box=box, min_size=MIN_FRAGMENT).run()
    numbers.update(gravity_work(u, soil, p))
    extra = None
    if p.dimension == 3:
        more, extra = analyse_3d(soil, p, columns)
        numbers.update(more)
    results = RunResults(
        thermo_time=th["time"], thermo_sag=th["sag"], thermo_broken=th["broken"],
        thermo_intact=th["intact"], thermo_kinetic=th["kinetic"],
        thermo_potential=th["potential"], thermo_released=th["released"],
        thermo_budget=th["budget"],
        frame_time=sag.results.time, frame_sag=sag.results.sag,
        n_fragments=frag.results.n_fragments, largest=frag.results.largest,
        mean_damage=damage.results.mean, damage_grid=damage.results.grid,
        grid_xedges=damage.results.xedges, grid_yedges=damage.results.yedges,
        profile_x=profile.results.x, profile_top=profile.results.top,
        profile_bottom=profile.results.bottom, profile_deflection=profile.results.deflection,
        soil_x=snaps.results.x, soil_y=snaps.results.y, soil_damage=snaps.results.damage,
        soil_displacement=snaps.results.displacement,
        obstacle_x=ox, obstacle_y=oy, obstacle_removed=removed,
        a=p.a, width=p.box_width, t_remove=p.t_remove)
    numbers.update({
        "fragments": int(frag.results.n_fragments[-1]),
        "debris_particles": int(frag.results.n_debris[-1]),
        "fragment_method": frag.method,
        "mean_damage": float(damage.results.mean[-1]),
        "n_frames": int(u.trajectory.n_frames),
    })
    return numbers, results, extra


def thermo_numbers(th, p):
    """The table's numbers from the joined stage-2 thermo rows ``th``: the last thermo time
    (``t_last``), final and peak sag, broken bonds and fraction, breaks before the removal,
    the first break and the energy drift before the removal."""
    time, broken, intact, sag = th["time"], th["broken"], th["intact"], th["sag"]
    after = time >= p.t_remove - 1e-9
    first = np.nonzero(broken > 0)[0]
    total = intact[-1] + broken[-1]
    return {
        "t_last": float(time[-1]),
        "final_sag": float(sag[-1]),
        "peak_sag": float(sag[after].max()) if after.any() else float(sag.max()),
        "broken_bonds": int(broken[-1]),
        "broken_fraction": float(broken[-1] / total) if total else 0.0,
        "broken_before_removal": int(broken[~after].max()) if (~after).any() else 0,
        "first_break_time": float(time[first[0]]) if len(first) else None,
        "energy_drift_before_removal": float(np.ptp(th["budget"][~after])) if (~after).any() else None,
    }


def parameter_numbers(p):
    """The run's parameters in the summary: the given W, H and t_end under their ``-var``
    names, the derived box width and whole-row thickness under their own."""
    return {"N": p.N, "D": p.D, "a": p.a, "m": p.m, "W": p.W, "H": p.H, "box_width": p.box_width,
            "layer_thickness": p.layer_thickness, "g": p.g, "gap": p.gap,
            "t_remove": p.t_remove, "t_end": "auto" if p.t_end is None else p.t_end,
            "t_max": p.t_max, "dt_stack": p.dt_stack}


def run_facts(run_dir, logs, parts):
    """What the summary says of the run itself: its id and name, the ``-var`` values the
    sweep gave, wall time, versions, parts and build flavor (``params.json``,
    ``runner.json``, the logs)."""
    params = read_json(run_dir / layout.PARAMS)
    runner = read_json(run_dir / layout.RUNNER)
    return {
        "run_id": params.get("run_id", run_dir.name),
        "name": params.get("name", ""),
        "params": params.get("vars", {}),
        "wall_time": runner.get("wall_time"),
        "lammps_version": logs[-1].version or str(runner.get("lammps_version", "")),
        # the log's own line (a deck run by hand has no runner.json), else the library's
        "plugin_version": next((lg.plugin_version for lg in reversed(logs) if lg.plugin_version),
                               None) or runner.get("plugin_version") or "unknown",
        "parts": len(parts),
        "flavor": runner.get("flavor", ""),
    }


def read_run(run_dir):
    """A finished run folder's parameters, parts and their logs, its stage-2 thermo rows
    joined over the parts (checked to reach its end), and that end (:func:`end_of_run`)."""
    out = layout.outdir(run_dir)
    _check_finished(out, run_dir)
    p = RunParams.from_run_dir(run_dir)
    parts = run_parts(out)                     # one, unless continued with -var resume
    # (an earlier part's log ends where its job was stopped)
    logs = [read_log(part.folder / scenario.LOG, allow_truncated=part is not parts[-1])
            for part in parts]
    th = joined_thermo(logs, parts, p.dt)
    end = end_of_run(parts, p)
    _check_thermo_end(logs[-1], th["time"], p, end[0])
    return p, parts, logs, th, end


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
    p, parts, logs, th, end = read_run(run_dir)
    # the gap is removed in the part that ran through t_remove
    removed = next((r for r in (read_record(part.folder).removed for part in parts)
                    if r is not None), None)
    with tempfile.TemporaryDirectory(prefix="ljbreak-parts-") as joined:
        numbers, results, extra = analyse(joined_dumps(parts, scenario.FRAMES, joined),
                                   joined_dumps(parts, scenario.BONDS, joined),
                                   parts[0].folder / scenario.OBSTACLE, p, removed, th)
    summary = {
        "status": "ok",
        **run_facts(run_dir, logs, parts),
        **parameter_numbers(p),
        **thermo_numbers(th, p),
        **numbers,
        **removal_energies(th, after_removal(logs, p), p, numbers.get("work_gravity")),
    }
    summary["ended_by"] = end[1]
    summary["crack_outcome"] = crack_outcome(summary)
    summary["any_bond_broken"] = "yes" if summary["broken_bonds"] > 0 else "no"
    units = run_units(summary["params"])      # a calibrated run (ljbreak calibrate) only
    if units:
        summary["units"] = units
        summary["si"] = si_values(summary, units, p.dimension)
    if write:
        results.save(run_dir / layout.SERIES)
        if extra is not None:
            extra.save(run_dir / SERIES_3D)
        _write_json(run_dir / layout.SUMMARY, summary)
    return summary


def finish_run(run_dir, outdir, info):
    """The runner's last step after a finished deck: ``summary.json``; the exit status.

    A deck that is not soil-layer-like (no completion marker, no frames) has
    nothing to analyse: the run itself is the result. A failed analysis is
    recorded, not raised: the sweep goes on.

    Returns
    -------
    int
        0, or 3 when the post-processing failed.
    """
    run_dir, outdir = Path(run_dir), Path(outdir)
    if not ((outdir / scenario.MARKER).exists() or (outdir / scenario.FRAMES).exists()):
        _write_json(run_dir / layout.SUMMARY, {
            "status": "ok", "wall_time": info["wall_time"], "analysed": False,
            "lammps_version": info["lammps_version"], "plugin_version": info["plugin_version"]})
        return 0
    try:
        summarize_run(run_dir)
    except Exception as err:  # noqa: BLE001 - recorded, not raised: the sweep goes on
        _write_json(run_dir / layout.SUMMARY, {
            "status": "failed", "reason": f"post-processing: {type(err).__name__}: {err}"})
        return 3
    return 0
