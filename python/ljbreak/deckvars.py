"""The variables that a LAMMPS input deck lets ``-var NAME VALUE`` override.

``-var`` defines an index variable before the deck runs, and LAMMPS then
ignores the deck's own ``variable NAME index ...`` line, so exactly the
index variables are overridable. They are read from the deck text (and
from files it pulls in with ``include``, also ``include ${deck}/FILE``: a file
beside the deck), with their defaults and any trailing ``# comment`` as the
description.
"""

import re
import shlex
from dataclasses import dataclass
from pathlib import Path

from .errors import LJBreakInputError

_VARIABLE = re.compile(r"^\s*variable\s+(\S+)\s+index\s+(.*)$")
# one defined only inside an if command's quoted branch (e.g. scale, from size)
_BRANCH_VARIABLE = re.compile(r"[\"']variable\s+(\w+)\s+index\s+([^\"']*)[\"']")
_INCLUDE = re.compile(r"^\s*include\s+(\S+)")
# a file the deck finds beside itself (soil_layer.in: "ljbreak/deck ... here deck")
_BESIDE = re.compile(r"^\$\{\w+\}/")
# an include anywhere on a line, also in an if command's branch
_ANY_INCLUDE = re.compile(r"\binclude\s+([^\s\"']+)")


@dataclass
class DeckVariable:
    """One index variable of a deck.

    Attributes
    ----------
    name : str
    default : str
        First value of the index list, as written (may hold ``${...}``).
    description : str
        Trailing comment of its line, or ''.
    """

    name: str
    default: str
    description: str = ""


def _logical_lines(text):
    """Lines with LAMMPS's ``&`` continuation joined."""
    buf = ""
    for line in text.splitlines():
        if line.rstrip().endswith("&"):
            buf += line.rstrip()[:-1] + " "
            continue
        yield buf + line
        buf = ""
    if buf:
        yield buf


def deck_variables(deck):
    """Index variables of a deck, in order of first definition.

    Parameters
    ----------
    deck : str or os.PathLike
        The input deck.

    Returns
    -------
    dict of str to DeckVariable

    Raises
    ------
    LJBreakInputError
        If the deck does not exist.
    """
    deck = Path(deck)
    if not deck.is_file():
        raise LJBreakInputError(f"{deck}: no such input deck")
    found = {}
    branches = {}
    seen = set()

    def scan(path):
        if path in seen or not path.is_file():
            return
        seen.add(path)
        for line in _logical_lines(path.read_text(errors="replace")):
            code, _, comment = line.partition("#")
            for name, value in _BRANCH_VARIABLE.findall(code):
                branches.setdefault(name, []).append(value.strip())
            m = _VARIABLE.match(code)
            if m and m.group(1) not in found:
                try:
                    words = shlex.split(m.group(2))
                except ValueError:
                    words = m.group(2).split()
                found[m.group(1)] = DeckVariable(m.group(1), words[0] if words else "",
                                                 comment.strip())
            for name in [m.group(1)] if (m := _INCLUDE.match(code)) else []:
                name = _BESIDE.sub("", name)
                if "$" not in name:
                    scan((path.parent / name).resolve())

    scan(deck.resolve())
    for name, values in branches.items():
        found.setdefault(name, DeckVariable(name, "|".join(dict.fromkeys(values)),
                                            "default: one of these, chosen by an if of the deck"))
    return found


def deck_files(deck):
    """The deck and every file it includes, directly or not (those that exist), in order.

    Parameters
    ----------
    deck : str or os.PathLike

    Returns
    -------
    list of pathlib.Path
    """
    files = []

    def scan(path):
        if path in files or not path.is_file():
            return
        files.append(path)
        for line in _logical_lines(path.read_text(errors="replace")):
            for name in _ANY_INCLUDE.findall(line.partition("#")[0]):
                name = _BESIDE.sub("", name)
                if "$" not in name:
                    scan((path.parent / name).resolve())

    scan(Path(deck).resolve())
    return files


def string_variable(deck, name):
    """The value of the deck's ``variable NAME string VALUE`` line ('' if it has none).

    Parameters
    ----------
    deck : str or os.PathLike
    name : str

    Returns
    -------
    str
        Without the quotes; ``${...}`` left as written.
    """
    try:
        text = Path(deck).read_text(errors="replace")
    except OSError:
        return ""
    for line in _logical_lines(text):
        code = line.partition("#")[0].split(None, 3)
        if code[:3] == ["variable", name, "string"] and len(code) == 4:
            words = shlex.split(code[3])
            return words[0] if len(words) == 1 else " ".join(words)
    return ""


def check_names(names, deck, reserved=()):
    """Raise if a name is not an index variable of the deck.

    Parameters
    ----------
    names : iterable of str
        Variable names a sweep sets.
    deck : str or os.PathLike
    reserved : iterable of str
        Names the sweep sets itself (e.g. ``outdir``); setting them is an error.

    Raises
    ------
    LJBreakInputError
        Naming the unknown variables, with close matches.
    """
    import difflib

    known = deck_variables(deck)
    bad = [n for n in names if n not in known]
    if bad:
        hints = []
        for n in bad:
            close = difflib.get_close_matches(n, known, n=2)
            hints.append(f"'{n}'" + (f" (did you mean {' or '.join(close)}?)" if close else ""))
        raise LJBreakInputError(
            f"unknown deck variable{'s' if len(bad) > 1 else ''} {', '.join(hints)}: "
            f"{deck} defines {' '.join(known) or 'no index variables'}")
    clash = [n for n in names if n in set(reserved)]
    if clash:
        raise LJBreakInputError(
            f"the sweep sets {', '.join(clash)} itself (one folder per run); "
            f"leave {'them' if len(clash) > 1 else 'it'} out of the sweep")
