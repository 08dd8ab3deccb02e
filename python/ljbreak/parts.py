"""A run made of parts: stage 2 continued with ``-var resume DIR`` into new outdirs.

Each continued part's log says where it came from (``soil_layer: stage 2: continuing DIR
from DIR/restart.STEP``). :func:`run_parts` follows those lines from the last part back to
the first; :func:`joined_dumps` writes the parts' frames and bond dumps as one file each, in
time order, without the overlap: a part's frames from the step its successor continued at on
are dropped (the successor wrote them again, from the restart). The obstacle is written at
t = 0, so it is the first part's. A run in one piece is one part, and its own files are used.
"""

import re
from dataclasses import dataclass
from pathlib import Path

from . import scenario
from .errors import LJBreakInputError

#: The deck's line in a continued part's log: the folder it continued and the restart's step.
CONTINUED = re.compile(r"^soil_layer: stage 2: continuing (.+) from .+/restart\.(\d+) \(t = ",
                       re.M)


@dataclass(frozen=True)
class Part:
    """One outdir of a run: its folder, and the step it continued from (None: the first)."""

    folder: Path
    start: int = None


def _locate(named, later):
    """The folder a log line names: as written (absolute, or from where the deck ran), else
    beside the part that continued it (a run folder moved or copied as a whole)."""
    for candidate in (Path(named), later.parent / Path(named).name):
        if (candidate / scenario.LOG).is_file():
            return candidate.resolve()
    raise LJBreakInputError(f"{later / scenario.LOG}: continues {named}, which is not there "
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
        m = CONTINUED.search((parts[0].folder / scenario.LOG).read_text(errors="replace"))
        if not m:
            return parts
        earlier = _locate(m.group(1), parts[0].folder)
        if any(p.folder == earlier for p in parts):
            raise LJBreakInputError(f"{parts[0].folder / scenario.LOG}: continues {earlier}, "
                                    f"which continues it again: not a run in parts")
        parts[0] = Part(parts[0].folder, int(m.group(2)))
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
