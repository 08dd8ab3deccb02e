"""The deck's record of a run, ``record.jsonl`` in its outdir: the one reader.

``inputs/soil_layer.in`` appends one JSON object a line as it goes, each with an
``"event"``: ``parameters`` (``given``: every ``-var`` value as the deck resolved it,
as text; ``derived``: the values it computed, numbers: ``box_width``,
``layer_thickness``, ``nrows``, ``N``, ``b``, ``xmid``, ``dt_stab``, ``T0``, ...),
``rest`` (a settling part at rest: ``stage`` 1a, 1b or 2a, ``t``, ``clock``, ``ke``,
``weight``, ``reaction``), ``packing`` (stage 1's packing, when computed: ``N``, ``ymax``,
``layer_thickness``, ``density``), ``stage1`` (the cached packing: ``restart``,
``computed``), ``network`` (the bonds at t = 0: ``intact``, ``soil_soil``,
``soil_obstacle``, ``coordination``, ``coordination_with_obstacle``, ``weight``,
``reaction``),
``restart`` (a restart file the deck wrote itself: ``file``, ``step``, ``t``),
``removal`` (at ``t_remove``: ``t``, ``intact``, ``broken``, ``sag``, ``weight``,
``reaction``, ``removed``), ``resume`` (a run continued with ``-var resume``:
``from``, ``restart``, ``step``, ``t``, ``skipped``), ``result`` (at ``t_end``:
``intact``, ``broken``, ``broken_fraction``, ``sag``, ``released``), ``end`` (how stage 2
ended, just before ``result``: ``reason``, one of ``rest``, ``fallen``, ``t_max`` with
``-var t_end auto``, ``t_end`` with a number; ``t``; ``frozen``, the soil particles frozen
below the floor) and ``completed``.
The deck's ``soil_layer: ...`` log lines say the same for people; no code parses them.

This module is also the one reader of the content of ``COMPLETED`` (the marker the deck
writes last): a run folder from before the record has only that, and its
``parameters:``, ``stage1=`` and ``result:`` lines give what they can
(:func:`read_record`). The restart a resumed run continues from is the deck's rule,
``inputs/resume_point.sh``, which :func:`resume_point` runs.
"""

import json
import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

from .errors import LJBreakInputError
from .scenario import DECK, MARKER, RECORD

#: The deck's rule for the restart that ``-var resume`` continues from (a sh script).
RESUME_RULE = "resume_point.sh"

#: The deck's variable names of the derived values that the deck's formulas use.
DECK_NAMES = {"box_width": "Wb", "layer_thickness": "Heff"}
#: The old COMPLETED line's names of the derived values (it wrote them over the -var names).
_LEGACY_DERIVED = {"W": "box_width", "H": "layer_thickness", "rows": "nrows", "N": "N",
                   "b": "b", "xmid": "xmid"}


class RecordError(LJBreakInputError):
    """A line of ``record.jsonl`` that is not a JSON object with an ``event``."""


@dataclass
class Record:
    """What the deck recorded of one run (one outdir; a resumed run's parts have one each).

    Attributes
    ----------
    given : dict of str to str
        The ``-var`` parameters as the deck resolved them (defaults included), as text.
    derived : dict of str to float
        The values the deck computed (``box_width``, ``layer_thickness``, ``b``, ...).
    events : list of dict
        Every line, in order.
    """

    given: dict = field(default_factory=dict)
    derived: dict = field(default_factory=dict)
    events: list = field(default_factory=list)

    def last(self, name):
        """The last event named ``name`` (e.g. ``"packing"``, ``"network"``), or None."""
        return next((e for e in reversed(self.events) if e.get("event") == name), None)

    def rest(self, stage):
        """The settle-to-rest event of stage ``"1a"``, ``"1b"`` or ``"2a"`` (keys ``t``,
        ``clock``, ``ke``, ``weight``, ``reaction``), or None: not settled in this run."""
        return next((e for e in self.events if e.get("event") == "rest" and e.get("stage") == stage),
                    None)

    def _fields(self, name, *drop):
        """The last ``name`` event's fields but its name (and ``drop``), or None."""
        event = self.last(name)
        return event and {k: v for k, v in event.items() if k not in ("event", *drop)}

    @property
    def stage1(self):
        """The stage-1 restart (the cache entry) the run used, or None."""
        event = self.last("stage1")
        return event and event.get("restart")

    @property
    def stage1_computed(self):
        """Whether this run computed stage 1 (False: it reused the cache)."""
        event = self.last("stage1")
        return bool(event and event.get("computed"))

    @property
    def at_removal(self):
        """The state at ``t_remove`` (``t``, ``intact``, ``broken``, ``sag``, ``weight``,
        ``reaction``), or None: the run did not remove the gap (a resumed part after it)."""
        return self._fields("removal", "removed")

    @property
    def removed(self):
        """How many obstacle particles the gap's removal deleted, or None."""
        event = self.last("removal")
        return event and event.get("removed")

    @property
    def result(self):
        """At ``t_end``: ``intact``, ``broken``, ``broken_fraction``, ``sag``, ``released``."""
        return self._fields("result")

    @property
    def ended(self):
        """How stage 2 ended (``reason``, ``t``, ``frozen``), or None: not recorded (a run
        made before the deck recorded it, or one that did not reach its end)."""
        return self._fields("end")

    @property
    def ended_by(self):
        """Why stage 2 ended: ``rest`` or ``fallen`` (``-var t_end auto``: the outcome
        settled), ``t_max`` (auto's cap), ``t_end`` (a number t_end); None: not recorded."""
        ended = self.ended
        return ended and ended.get("reason")

    @property
    def resumed(self):
        """The ``resume`` event (``from``: the outdir continued, ``restart``, ``step``, ``t``,
        ``skipped``), or None: the run began at stage 1 or 2."""
        return self.last("resume")

    @property
    def restarts(self):
        """The restart files the deck wrote itself (t0, t_remove, final, stage2a), in order."""
        return [e["file"] for e in self.events if e.get("event") == "restart"]

    @property
    def completed(self):
        """The run reached its end (the stage it was asked for)."""
        return self.last("completed") is not None

    def variables(self):
        """The parameters under the deck's variable names: ``given``, and the derived values
        as the deck's formulas name them (``Wb``, ``Heff``, ``b``, ``xmid``, ``N``, ...)."""
        return {**self.given, **{DECK_NAMES.get(k, k): v for k, v in self.derived.items()}}


def _event(line, where):
    try:
        event = json.loads(line)
    except ValueError as err:
        raise RecordError(f"{where}: not a JSON line ({err}): {line[:200]!r}") from None
    if not isinstance(event, dict) or "event" not in event:
        raise RecordError(f"{where}: not a JSON object with an 'event': {line[:200]!r}")
    return event


def _legacy(marker):
    """A Record from the COMPLETED of a run made before the record (its three lines)."""
    text = marker.read_text(errors="replace")
    rec = Record()
    m = re.search(r"^parameters: (.*)$", text, re.M)
    if m:
        for name, value in re.findall(r"(\w+)=(\S+)", m.group(1)):
            if name in _LEGACY_DERIVED:
                rec.derived[_LEGACY_DERIVED[name]] = float(value)
            else:
                rec.given[name] = value
    m = re.search(r"^stage1=(.*)$", text, re.M)
    if m:
        rec.events.append({"event": "stage1", "restart": m.group(1)})
    m = re.search(r"^result: (.*)$", text, re.M)
    if m:
        rec.events.append({"event": "result", **{k: float(v) for k, v in
                                                 re.findall(r"(\w+)=(\S+)", m.group(1))}})
    rec.events.append({"event": "completed"})
    return rec


def read_record(outdir):
    """The record of the run in ``outdir``.

    A folder without ``record.jsonl`` gives what its ``COMPLETED`` says if it has one (a
    run made before the record), else an empty Record.

    Raises
    ------
    RecordError
        A line that is not a JSON object with an ``event`` (a record cut by a kill ends
        with a whole line or none: the deck writes a line at a time; a partial last line is
        skipped).
    """
    outdir = Path(outdir)
    path = outdir / RECORD
    if not path.is_file():
        return _legacy(outdir / MARKER) if (outdir / MARKER).is_file() else Record()
    text = path.read_text(errors="replace")
    lines = text.splitlines()
    if lines and not text.endswith("\n"):
        lines.pop()
    rec = Record()
    for n, line in enumerate(lines, 1):
        if line.strip():
            rec.events.append(_event(line, f"{path}:{n}"))
    params = next((e for e in rec.events if e["event"] == "parameters"), {})
    rec.given = {k: str(v) for k, v in params.get("given", {}).items()}
    rec.derived = dict(params.get("derived", {}))
    return rec


def resume_point(outdir, deck_folder=None):
    """The restart that ``-var resume outdir`` continues from, or None.

    The deck's own rule (``inputs/resume_point.sh``, which resume.in runs): the newest
    ``restart.<step>`` that the log shows reached and that ends with LAMMPS's end-of-file
    mark, in an unfinished outdir that reached stage 2b; None for a complete run, one
    stopped in stage 1, or before its first restart.

    Parameters
    ----------
    outdir : str or os.PathLike
    deck_folder : str or os.PathLike, optional
        The folder of the deck's files (default: the deck :mod:`ljbreak.scenario` names).

    Returns
    -------
    pathlib.Path or None
    """
    outdir = Path(outdir)
    if not outdir.is_dir():
        return None
    rule = Path(deck_folder or DECK.parent) / RESUME_RULE
    done = subprocess.run(["sh", str(rule), str(outdir)], capture_output=True, text=True,
                          check=False)
    m = re.search(r"^variable rstep equal (-?\d+)$", done.stdout, re.M)
    if done.returncode or not m:
        raise LJBreakInputError(f"{rule} {outdir}: failed ({done.returncode}): "
                                f"{done.stderr.strip() or done.stdout.strip()}")
    step = int(m.group(1))
    return outdir / f"restart.{step}" if step >= 0 else None
