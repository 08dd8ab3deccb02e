"""What a sweep is: its runs, from a grid, a list or a sweep file (TOML or YAML).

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

A variable is either fixed (``set``) or varied (``grid``), never both. An explicit
run's own value of a ``set`` variable is its own: ``set`` is the default of the
listed runs (and the value of every grid run).
"""

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from itertools import product
from pathlib import Path

from .errors import LJBreakInputError
from .text import plural

_SPEC_KEYS = {"deck", "set", "grid", "runs", "jobs", "np", "run_timeout", "max_runs"}

#: Runs a sweep may have without ``--max-runs`` (``max_runs`` in a sweep file).
MAX_RUNS = 10_000


@dataclass(slots=True)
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


#: (made once: json.dumps(..., sort_keys=True) makes an encoder per call)
_SORTED_JSON = json.JSONEncoder(sort_keys=True)
_NOT_IN_ID = re.compile(r"[^A-Za-z0-9.+-]+")


def make_run_id(variables, name=""):
    """Stable folder name of a run: ``name`` or the values, then a hash of all values."""
    digest = hashlib.sha256(_SORTED_JSON.encode(variables).encode()).hexdigest()[:8]
    readable = name or "_".join(f"{k}{v}" for k, v in variables.items()) or "default"
    readable = _NOT_IN_ID.sub("-", readable).strip("-")[:48] or "run"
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
        With keys among ``deck``, ``set``, ``grid``, ``runs``, ``jobs``, ``np``,
        ``run_timeout``, ``max_runs``; the counts whole numbers, the deck an absolute path.

    Raises
    ------
    LJBreakInputError
        Unknown format, a syntax error (with its position) or a wrong structure.
    """
    path = Path(path)
    spec = _parse_spec_file(path)
    _check_structure(path, spec)
    for key in ("jobs", "np", "run_timeout", "max_runs"):
        if key in spec:
            spec[key] = _count(spec[key], f"{path}: {key}", zero_ok=key == "run_timeout")
    if "deck" in spec:
        spec["deck"] = str(_spec_deck(path, Path(spec["deck"])))
    return spec


def _parse_spec_file(path):
    """The sweep file's contents as its format (its suffix) reads them, not yet checked.

    Raises
    ------
    LJBreakInputError
        No such file, an unknown suffix, a syntax error, or an empty file.
    """
    if not path.is_file():
        raise LJBreakInputError(f"{path}: no such sweep file")
    parse = {".toml": _parse_toml, ".yaml": _parse_yaml, ".yml": _parse_yaml}.get(
        path.suffix.lower())
    if parse is None:
        raise LJBreakInputError(f"{path}: a sweep file must end in .toml, .yaml or .yml")
    try:
        spec = parse(path.read_text(errors="replace"))
    except Exception as err:  # tomllib.TOMLDecodeError, yaml.YAMLError
        raise LJBreakInputError(f"{path}: malformed sweep file: {err}") from None
    if spec is None or spec == {}:
        raise LJBreakInputError(f"{path}: the sweep file is empty: it defines no runs "
                                f"(give set, grid or runs)")
    return spec


def _parse_toml(text):
    import tomllib
    return tomllib.loads(text)


def _parse_yaml(text):
    import yaml
    return yaml.safe_load(text)


def _spec_deck(path, deck):
    """A sweep file's ``deck``: a relative one from the file's folder if it is there, else
    from the working folder."""
    if deck.is_absolute():
        return deck
    beside = path.parent / deck
    return beside.resolve() if beside.exists() else deck.resolve()


def count_runs(grid=None, runs=None):
    """How many runs :func:`build_runs` makes of these, without making them."""
    n = len(runs or []) + (math.prod(len(v) for v in grid.values()) if grid else 0)
    return n or 1


def check_size(grid=None, runs=None, limit=MAX_RUNS):
    """The number of runs; raise beyond ``limit`` (None: no limit), before any is made.

    Raises
    ------
    LJBreakInputError
        Naming the count, its grid and the option that allows it.
    """
    n = count_runs(grid, runs)
    if limit is not None and n > limit:
        shape = " x ".join(f"{len(v):,} {k}" for k, v in (grid or {}).items())
        extra = f" and {plural(len(runs), 'listed run')}" if runs and grid else ""
        raise LJBreakInputError(
            f"the sweep has {plural(n, 'run')}" + (f" (grid {shape}{extra})" if grid else "")
            + f", more than --max-runs {limit:,}: give --max-runs {n} (or max_runs = {n} in "
            f"the sweep file) to run them all, or a smaller grid (nothing was written)")
    return n


def _check_structure(path, spec):
    """Raise unless ``spec`` (a parsed sweep file) has the keys and types of one."""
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
        On non-scalar values, a variable both fixed and varied, or two runs with the
        same variables.
    """
    both = [k for k in (grid or {}) if k in (fixed or {})]
    if both:
        raise LJBreakInputError(
            f"{', '.join(both)}: both fixed (set, --set) and varied (grid, --grid); a variable "
            f"is one or the other: drop {'them' if len(both) > 1 else 'it'} from one")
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
