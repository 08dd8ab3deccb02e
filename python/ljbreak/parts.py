"""A run made of parts: stage 2 continued with ``-var resume DIR`` into new outdirs.

Each continued part's record says where it came from (its ``resume`` event: the folder and
the restart's step, :mod:`ljbreak.record`). :func:`run_parts` follows them from the last part
back to the first; :func:`joined_dumps` writes the parts' frames and bond dumps as one file each, in
time order, without the overlap: a part's frames from the step its successor continued at on
are dropped (the successor wrote them again, from the restart). The obstacle is written at
t = 0, so it is the first part's. A run in one piece is one part, and its own files are used.

A sweep's run folder continued by a SLURM task (:func:`shelve`) keeps its earlier parts
beside ``out/`` as ``part-1``, ``part-2``, ...: ``out/`` is always the last part, so that
whatever reads a run folder's ``out/`` reads the whole run. ``parts.json`` in the run folder
lists the shelved parts (folder, wall time, the restart step each ended at).
"""

import json
from dataclasses import dataclass
from pathlib import Path

from . import layout, scenario
from .errors import LJBreakInputError
from .fileio import read_json, write_atomic
from .record import resume_point, read_record


@dataclass(frozen=True)
class Part:
    """One outdir of a run: its folder, and the step it continued from (None: the first)."""

    folder: Path
    start: int = None


def _locate(named, later):
    """The folder a record names: as written (absolute, or from where the deck ran), else
    beside the part that continued it (a run folder moved or copied as a whole)."""
    for candidate in (Path(named), later.parent / Path(named).name):
        if (candidate / scenario.LOG).is_file():
            return candidate.resolve()
    raise LJBreakInputError(f"{later / scenario.RECORD}: continues {named}, which is not there "
                            f"(nor beside it as {later.parent / Path(named).name}): the run's "
                            f"earlier parts are needed to analyse it")


def run_parts(outdir):
    """The parts of the run whose last outdir is ``outdir``, first to last.

    Raises
    ------
    LJBreakInputError
        An earlier part is missing, or the parts continue each other in a loop.
    """
    parts = [Part(Path(outdir).resolve())]
    while True:
        resumed = read_record(parts[0].folder).resumed
        if not resumed:
            return parts
        earlier = _locate(resumed["from"], parts[0].folder)
        if any(p.folder == earlier for p in parts):
            raise LJBreakInputError(f"{parts[0].folder / scenario.RECORD}: continues {earlier}, "
                                    f"which continues it again: not a run in parts")
        parts[0] = Part(parts[0].folder, int(resumed["step"]))
        parts.insert(0, Part(earlier))


def _copy_frames(path, stop, out):
    """Copy the frames of dump ``path`` whose step is below ``stop`` (None: all) to ``out``."""
    keep = True
    with open(path, errors="replace") as f:
        for line in f:
            if line.startswith("ITEM: TIMESTEP"):
                step = next(f, "")
                keep = stop is None or int(step) < stop
                line += step
            if keep:
                out.write(line)


def joined_dumps(parts, name, where):
    """Dump ``name`` of the run: the last part's own file for a run in one piece, else the
    parts' frames joined in ``where``. None when the last part has no such file."""
    last = parts[-1].folder / name
    if len(parts) == 1 or not last.is_file():
        return last if last.is_file() else None
    dest = Path(where) / name
    with open(dest, "w") as out:
        for part, after in zip(parts, [*parts[1:], None]):
            if not (part.folder / name).is_file():
                raise LJBreakInputError(f"{part.folder / name}: missing, but the run's last "
                                        f"part has {name}: the parts do not fit together")
            _copy_frames(part.folder / name, after.start if after else None, out)
    return dest


# -------------------------------------------------------------------- resuming a run folder
def whole_restart(outdir):
    """The step of the restart that ``-var resume outdir`` would continue from, or None
    (:func:`ljbreak.record.resume_point`: the deck's rule)."""
    restart = resume_point(outdir)
    return None if restart is None else int(restart.suffix[1:])


def earlier_parts(run_dir):
    """``[{"folder": "part-K", "wall_time": s, "restart": step}, ...]`` of a run folder, first
    to last ([] for a run in one piece)."""
    parts = read_json(Path(run_dir) / layout.PARTS, default=[], corrupt=[])
    return parts if isinstance(parts, list) else []


def earlier_wall(run_dir):
    """Seconds the run's earlier parts ran (0 for a run in one piece)."""
    return sum(float(p.get("wall_time") or 0) for p in earlier_parts(run_dir))


def shelve(run_dir):
    """Keep what a stopped attempt in ``run_dir`` did; the part folder to continue from, or None.

    An unfinished ``out/`` with a whole restart becomes the next ``part-K`` (its wall time,
    from ``params.json`` to its log's last write, goes into ``parts.json``); one without
    (stopped in stage 1, or before its first restart) is dropped: the part before it, if
    any, is continued again, else the run starts afresh (None).
    """
    run_dir = Path(run_dir)
    out, parts = run_dir / layout.OUT, earlier_parts(run_dir)
    step = whole_restart(out) if out.is_dir() else None
    if step is not None:
        wall = (out / scenario.LOG).stat().st_mtime - (run_dir / layout.PARAMS).stat().st_mtime
        parts.append({"folder": f"{layout.PART}{len(parts) + 1}", "wall_time": max(wall, 0.0),
                      "restart": step})
        out.rename(run_dir / parts[-1]["folder"])
        write_atomic(run_dir / layout.PARTS, json.dumps(parts, indent=2) + "\n")
    return run_dir / parts[-1]["folder"] if parts else None
