"""The variables that a LAMMPS input deck lets ``-var NAME VALUE`` override.

``-var`` defines an index variable before the deck runs, and LAMMPS then
ignores the deck's own ``variable NAME index ...`` line, so exactly the
index variables are overridable. They are read from the deck text (and
from files it pulls in with ``include``, also ``include ${deck}/FILE``: a file
beside the deck, and an include in an if command's branch; :func:`deck_files` lists
the same files), with their defaults and any trailing ``# comment`` as the
description.
"""

import ast
import math
import operator
import re
import shlex
from dataclasses import dataclass
from pathlib import Path

from .errors import LJBreakInputError

_VARIABLE = re.compile(r"^\s*variable\s+(\S+)\s+index\s+(.*)$")
# one defined only inside an if command's quoted branch (e.g. scale, from size)
_BRANCH_VARIABLE = re.compile(r"[\"']variable\s+(\w+)\s+index\s+([^\"']*)[\"']")
# an include anywhere on a line, also in an if command's branch
_INCLUDE = re.compile(r"\binclude\s+([^\s\"']+)")
# a file the deck finds beside itself (soil_layer.in: "ljbreak/deck ... here deck")
_BESIDE = re.compile(r"^\$\{\w+\}/")
# an if branch that sets a variable by another's value: "x${size} == xsmall" ... "variable ..."
_BRANCH_CASE = re.compile(r"[\"']x\$\{(\w+)\}\s*==\s*x(\w+)[\"']\s*(?:then\s*)?"
                          r"[\"']variable\s+(\w+)\s+index\s+([^\"']*)[\"']")
# an immediate formula $(EXPR) or $(EXPR:FORMAT)
_FORMULA = re.compile(r"^\$\((.*?)(?::(%[^)]*))?\)$")
# an internal (equal-style) variable of an immediate formula: what a default may be made of
_EQUAL = re.compile(r"^\s*variable\s+(\w+)\s+equal\s+(\$\(.*\))\s*$")
_FUNCTIONS = {"abs": abs, "sqrt": math.sqrt, "exp": math.exp, "ln": math.log, "log": math.log10,
              "sin": math.sin, "cos": math.cos, "floor": math.floor, "ceil": math.ceil,
              # LAMMPS rounds halves away from zero
              "round": lambda x: math.copysign(math.floor(abs(x) + 0.5), x)}
_ARITHMETIC = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
               ast.Div: operator.truediv, ast.Pow: operator.pow}
_OPS = {ast.Add: "+", ast.Sub: "−", ast.Mult: "×", ast.Div: "/", ast.Pow: "^"}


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
    cases: dict = None


@dataclass
class DefaultValue:
    """A variable's default as a reader wants it (:func:`evaluated_defaults`).

    Attributes
    ----------
    value : str
        The number it comes to at the deck's defaults (``%.10g``), the value itself when
        it is plain, or the readable formula when the deck computes it from internal
        variables.
    formula : str
        The formula in plain text (``200 × scale``), '' for a plain value.
    depends_on : frozenset of str
        The index variables it follows, directly or not (``size`` for one that scales).
    evaluated : bool
        Whether ``value`` is a number computed from the formula.
    by_deck : bool
        Whether the formula reads the deck's internal variables (its derived quantities):
        its text then says little to a reader, its value does.
    """

    value: str
    formula: str = ""
    depends_on: frozenset = frozenset()
    evaluated: bool = False
    by_deck: bool = False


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


def _deck_lines(deck, files=None):
    """Logical lines of a deck, each file it includes read in place of its include line.

    An include is followed wherever it stands (also in an if command's branch) when its
    file exists: a plain name, or ``${deck}/NAME`` (beside the including file); one whose
    name is built from other variables is left out. A file is read once.

    Parameters
    ----------
    deck : str or os.PathLike
    files : list, optional
        Filled with the files read, in the order they are first included.

    Yields
    ------
    (str, str)
        The line's code and its trailing comment (without the ``#``).
    """
    files = [] if files is None else files

    def read(path):
        if path in files or not path.is_file():
            return
        files.append(path)
        for line in _logical_lines(path.read_text(errors="replace")):
            code, _, comment = line.partition("#")
            yield code, comment
            for name in _INCLUDE.findall(code):
                name = _BESIDE.sub("", name)
                if "$" not in name:
                    yield from read((path.parent / name).resolve())

    yield from read(Path(deck).resolve())


def _index_variable(code, comment):
    """The :class:`DeckVariable` that a ``variable NAME index ...`` line defines, or None."""
    m = _VARIABLE.match(code)
    if not m:
        return None
    try:
        words = shlex.split(m.group(2))
    except ValueError:
        words = m.group(2).split()
    return DeckVariable(m.group(1), words[0] if words else "", comment.strip())


def _branch_variable(name, values, by, table):
    """A variable defined only in if branches: ``values`` its definitions there, ``table``
    (when an if on the variable ``by`` picks them) ``by``'s value to the definition."""
    default = "|".join(dict.fromkeys(values))
    if not table:
        return DeckVariable(name, default, "default: one of these, chosen by an if of the deck")
    return DeckVariable(name, default,
                        f"set by {by}: " + ", ".join(f"{v} at {by} {k}" for k, v in table.items()),
                        cases={by: table})


def deck_variables(deck, internal=None):
    """Index variables of a deck, in order of first definition.

    Parameters
    ----------
    deck : str or os.PathLike
        The input deck.
    internal : dict, optional
        Filled with the deck's internal variables of an immediate formula
        (``variable h equal $(v_a*sqrt(3)/2)``): name to formula, for
        :func:`evaluated_defaults`.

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
    cases = {}
    for code, comment in _deck_lines(deck):
        for name, value in _BRANCH_VARIABLE.findall(code):
            branches.setdefault(name, []).append(value.strip())
        for by, case, name, value in _BRANCH_CASE.findall(code):
            cases.setdefault(name, (by, {}))[1][case] = value.strip()
        if internal is not None and (e := _EQUAL.match(code)):
            internal.setdefault(e.group(1), e.group(2))
        v = _index_variable(code, comment)
        if v is not None:
            found.setdefault(v.name, v)
    for name, values in branches.items():
        found.setdefault(name, _branch_variable(name, values, *cases.get(name, (None, {}))))
    return found


_PRECEDENCE = {ast.Add: 1, ast.Sub: 1, ast.Mult: 2, ast.Div: 2, ast.Pow: 3}


def _readable(node, names, outer=0, right=False):
    """A formula's AST as plain text (``v_scale`` as ``scale``, ``PI`` as π), with the
    parentheses it needs."""
    if isinstance(node, ast.BinOp):
        mine = _PRECEDENCE.get(type(node.op), 0)
        text = f"{_readable(node.left, names, mine)} {_OPS.get(type(node.op), '?')} " \
               f"{_readable(node.right, names, mine, right=True)}"
        return f"({text})" if mine < outer or (right and mine == outer) else text
    if isinstance(node, ast.UnaryOp):
        return f"−{_readable(node.operand, names, 3)}"
    if isinstance(node, ast.Call):
        return f"{node.func.id}({', '.join(_readable(a, names) for a in node.args)})"
    if isinstance(node, ast.Name):
        names.add(node.id)
        return "π" if node.id == "PI" else node.id.removeprefix("v_")
    return f"{node.value:g}" if isinstance(node, ast.Constant) else "?"


def _evaluate(node, values):
    """The value of a formula's AST; KeyError for a variable without a number."""
    if isinstance(node, ast.BinOp):
        a, b = _evaluate(node.left, values), _evaluate(node.right, values)
        if isinstance(node.op, ast.Div) and not b:
            return math.inf
        return _ARITHMETIC[type(node.op)](a, b)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        return -_evaluate(node.operand, values)
    if isinstance(node, ast.Compare) and len(node.ops) == 1:   # LAMMPS: 1 or 0
        a, b = _evaluate(node.left, values), _evaluate(node.comparators[0], values)
        return float({ast.Lt: a < b, ast.LtE: a <= b, ast.Gt: a > b, ast.GtE: a >= b,
                      ast.Eq: a == b, ast.NotEq: a != b}[type(node.ops[0])])
    if isinstance(node, ast.Call) and node.func.id in _FUNCTIONS:
        return _FUNCTIONS[node.func.id](*[_evaluate(a, values) for a in node.args])
    if isinstance(node, ast.Name):
        return math.pi if node.id == "PI" else values[node.id.removeprefix("v_")]
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
        return node.value
    raise KeyError(ast.dump(node))


def _number(text):
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def evaluated_defaults(variables, internal=None):
    """Every variable's default as a reader wants it: ``$(200*v_scale:%.10g)`` comes to 200
    at the deck's defaults (size default); one of the deck's internal variables comes to its
    value where ``internal`` gives their formulas, else stays a formula.

    Parameters
    ----------
    variables : dict of str to DeckVariable
        :func:`deck_variables`' answer.
    internal : dict of str to str, optional
        The deck's internal variables (:func:`deck_variables`' ``internal``).

    Returns
    -------
    dict of str to DefaultValue
        In the order of ``variables``.
    """
    out = {}

    internal = internal or {}

    def resolve(name, busy=()):
        if name not in out:
            if name in busy:
                return None
            if name in variables:
                v = variables[name]
            elif name in internal:
                v = DeckVariable(name, internal[name])
            else:
                return None
            d = _default(v, lambda n: resolve(n, (*busy, name)))
            if name not in variables and d.formula:
                d.by_deck = True
            out[name] = d
        return out[name]

    for name in variables:
        resolve(name)
    return {name: out[name] for name in variables}


def _default(v, resolve):
    """:class:`DefaultValue` of one variable; ``resolve(name)`` gives another's."""
    if v.cases:  # set by another variable's value: the value at that one's default
        ((by, table),) = v.cases.items()
        chosen = table.get(getattr(resolve(by), "value", None))
        return DefaultValue(chosen or v.default, depends_on=frozenset({by}),
                            evaluated=chosen is not None)
    m = _FORMULA.match(v.default)
    if not m:
        return DefaultValue(v.default)
    try:
        tree = ast.parse(m.group(1).replace("^", "**"), mode="eval").body
    except SyntaxError:
        return DefaultValue(v.default)
    names = set()
    formula = _readable(tree, names)
    used = [n.removeprefix("v_") for n in names if n != "PI"]
    values, deps, by_deck = {}, set(used), False
    for n in used:
        d = resolve(n)
        if d is not None:
            deps |= d.depends_on
            by_deck |= d.by_deck
            if _number(d.value) is not None:
                values[n] = _number(d.value)
    try:
        value = _evaluate(tree, values)
        shown = m.group(2) % value if m.group(2) else f"{value:.10g}"
    except (KeyError, ValueError, OverflowError, ZeroDivisionError, TypeError):
        return DefaultValue(formula, formula, frozenset(deps), by_deck=by_deck)
    return DefaultValue(shown, formula, frozenset(deps), True, by_deck)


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
    for _ in _deck_lines(deck, files):
        pass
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


def check_names(names, deck, reserved=(), declared=()):
    """Raise if a name is not an index variable of the deck.

    Parameters
    ----------
    names : iterable of str
        Variable names a sweep sets.
    deck : str or os.PathLike
    reserved : iterable of str
        Names the sweep sets itself (e.g. ``outdir``); setting them is an error.
    declared : iterable of str
        Names of the user's own that the runs declare with ``extra_vars`` (the deck lets
        them pass: a calibration's units, ljbreak.units).

    Raises
    ------
    LJBreakInputError
        Naming the unknown variables, with close matches.
    """
    import difflib

    known = deck_variables(deck)
    bad = [n for n in names if n not in known and n not in set(declared)]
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
