"""Every output of the deck has one reader, and nothing else parses it.

:mod:`ljbreak.record` reads the deck's record (``record.jsonl``) and the content of
``COMPLETED``; :mod:`ljbreak.logio` reads LAMMPS's log format (``log.lammps``: thermo,
timings, errors). The scan below goes through every .py file of the repository (python/,
bench/, studies/, scripts/, tests/) and reports, outside those two modules:

* ``record``: ``record.jsonl`` or ``COMPLETED`` read (``read_text``, ``read_bytes``,
  ``open``), by name or through the names of :mod:`ljbreak.scenario`;
* ``log``: a log read as text (``log.lammps``, ``scenario.LOG``, or a name with ``log`` in
  it): call :func:`ljbreak.logio.log_text`, :func:`~ljbreak.logio.read_log`, ...;
* ``line``: a string that begins like one of the deck's ``soil_layer: ...`` log lines (a
  regex, a ``startswith``, an ``in`` test): those lines are for people; the record says the
  same for programs.

A name assigned a file in the same function counts as that file (``log = d / "log.lammps"``).
"""

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: The readers themselves.
READERS = {"record": "python/ljbreak/record.py", "log": "python/ljbreak/logio.py"}
FILE_WORDS = {"record": ("record.jsonl", "COMPLETED"), "log": ("log.lammps",)}
#: The names :mod:`ljbreak.scenario` gives those files.
FILE_NAMES = {"record": ("RECORD", "MARKER"), "log": ("LOG",)}
READS = ("read_text", "read_bytes", "open")
DECK_LINE = re.compile(r"^(\^|\\n|\n|\s|\(\?m\))*soil_layer: ")


def _denotes(node, kind, aliases):
    """Whether expression ``node`` holds the name of a file of ``kind``."""
    for sub in ast.walk(node):
        if isinstance(sub, ast.Constant) and isinstance(sub.value, str) \
                and any(w in sub.value for w in FILE_WORDS[kind]):
            return True
        name = sub.attr if isinstance(sub, ast.Attribute) else sub.id if isinstance(sub, ast.Name) else None
        if name in FILE_NAMES[kind] or name in aliases[kind] \
                or (kind == "log" and name is not None and "log" in name.lower()
                    and not name.startswith("read_")):
            return True
    return False


def _read_target(call):
    """The expression a call reads from (``X.read_text()``, ``open(X)``), or None."""
    func = call.func
    if isinstance(func, ast.Attribute) and func.attr in READS:
        return func.value
    if isinstance(func, ast.Name) and func.id == "open" and call.args:
        return call.args[0]
    return None


def _scopes(tree):
    return [tree, *(n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)))]


def _own_nodes(scope):
    """The nodes of ``scope`` outside the functions defined in it."""
    stack = list(ast.iter_child_nodes(scope))
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            continue
        yield node
        stack.extend(ast.iter_child_nodes(node))


def offences(path):
    """(kind, line) of every read of a deck output in the Python file ``path``."""
    tree = ast.parse(Path(path).read_text(), str(path))
    found = set()
    for scope in _scopes(tree):
        nodes = list(_own_nodes(scope))
        aliases = {kind: set() for kind in FILE_WORDS}
        for node in nodes:
            if isinstance(node, ast.Assign):
                for kind in FILE_WORDS:
                    if _denotes(node.value, kind, aliases):
                        aliases[kind] |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        for node in nodes:
            target = _read_target(node) if isinstance(node, ast.Call) else None
            for kind in FILE_WORDS:
                if target is not None and _denotes(target, kind, aliases):
                    found.add((kind, node.lineno))
            if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                    and DECK_LINE.match(node.value):
                found.add(("line", node.lineno))
    return sorted(found)


def python_files():
    for top in ("python", "bench", "studies", "scripts", "tests"):
        yield from sorted((REPO / top).rglob("*.py"))


@pytest.mark.python_only
def test_no_deck_output_is_parsed_outside_its_reader():
    wrong = []
    for path in python_files():
        rel = str(path.relative_to(REPO))
        wrong += [f"{rel}:{line}: {kind}" for kind, line in offences(path)
                  if READERS.get(kind) != rel]
    assert not wrong, "deck outputs read outside ljbreak.record / ljbreak.logio:\n" + "\n".join(wrong)


OFFENDER = '''
import re
from pathlib import Path
from ljbreak import scenario

def params(outdir):
    text = (outdir / "COMPLETED").read_text()
    return re.search(r"^soil_layer: parameters: (.*)$", text, re.M)

def events(outdir):
    return open(outdir / scenario.RECORD).readlines()

def rows(d):
    log = d / "log.lammps"
    return [l for l in log.read_text().splitlines() if l.startswith("\\nsoil_layer: t_end")]
'''

CLEAN = '''
from ljbreak.logio import log_text, read_log
from ljbreak.record import read_record

def numbers(outdir):
    log = outdir / "log.lammps"
    return read_record(outdir).result, read_log(log).blocks, log_text(log)

def ok(outdir):
    return (outdir / "COMPLETED").is_file() and "ERROR: soil_layer.in: x" in log_text(outdir)
'''


@pytest.mark.python_only
def test_the_scan_finds_each_kind_of_reading(tmp_path):
    """The scan on a file written to offend in each way, and on one that reads through the
    readers (names of the files, existence checks and error words are no reading)."""
    bad, good = tmp_path / "bad.py", tmp_path / "good.py"
    bad.write_text(OFFENDER)
    good.write_text(CLEAN)
    assert offences(bad) == [("line", 8), ("line", 15), ("log", 15), ("record", 7),
                             ("record", 11)]
    assert offences(good) == []


# ------------------------------------------------------------------ the reader itself
@pytest.mark.python_only
def test_a_folder_from_before_the_record_is_read_from_its_marker(tmp_path):
    """The old COMPLETED wrote the box width and whole-row thickness over W and H: they come
    back as the derived values, the rest as given, with the stage-1 file and the result."""
    from ljbreak.record import read_record
    (tmp_path / "COMPLETED").write_text(
        "parameters: preset=weak size=small D=0.2 W=30 H=4.33013 rows=5 "
        "N=150 b=1.1087 xmid=15 gap=12 t_end=30 dt=0.005\nstage1=/c/stage1-x.restart\n"
        "result: intact=371 broken=12 broken_fraction=0.031332 sag=1.7481 released=1.88735\n")
    rec = read_record(tmp_path)
    assert rec.derived == {"box_width": 30.0, "layer_thickness": 4.33013, "nrows": 5.0,
                           "N": 150.0, "b": 1.1087, "xmid": 15.0}
    assert rec.given == {"preset": "weak", "size": "small", "D": "0.2", "gap": "12",
                         "t_end": "30", "dt": "0.005"}
    assert rec.stage1 == "/c/stage1-x.restart" and rec.completed
    assert rec.result == {"intact": 371, "broken": 12, "broken_fraction": 0.031332,
                          "sag": 1.7481, "released": 1.88735}
    assert rec.variables()["Wb"] == 30.0 and rec.variables()["Heff"] == 4.33013


@pytest.mark.python_only
def test_a_record_cut_mid_line_or_damaged(tmp_path):
    """A kill can leave half a last line: it is not an event. A damaged line is named."""
    from ljbreak.record import RecordError, read_record
    first = '{"event": "parameters", "given": {"W": "30"}, "derived": {"box_width": 30}}\n'
    (tmp_path / "record.jsonl").write_text(first + '{"event": "rest", "sta')
    rec = read_record(tmp_path)
    assert [e["event"] for e in rec.events] == ["parameters"] and not rec.completed
    assert rec.given == {"W": "30"} and rec.rest("1a") is None and rec.result is None
    (tmp_path / "record.jsonl").write_text(first + "[1, 2]\n")
    with pytest.raises(RecordError, match=r"record\.jsonl:2: not a JSON object"):
        read_record(tmp_path)
    assert read_record(tmp_path / "nothing").events == []
