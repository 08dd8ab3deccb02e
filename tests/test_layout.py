"""``ljbreak.layout`` is the one owner of the sweep and run folders' file names."""

import ast
from pathlib import Path

import pytest

from ljbreak import layout

PACKAGE = Path(layout.__file__).parent
# The names that cannot be anything else (a bare "out" or "runs" is also a JSON key).
FILE_NAMES = {v for k, v in vars(layout).items()
              if k.isupper() and isinstance(v, str) and ("." in v or "-" in v)}


def spelled_names(path):
    """(line, name) of every string constant in ``path`` that is one of the layout's file names."""
    tree = ast.parse(path.read_text())
    return [(node.lineno, node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in FILE_NAMES]


@pytest.mark.python_only
def test_the_layout_names_its_files():
    assert {"sweep.json", "params.json", "summary.json", "series.npz", "jobs.json"} <= FILE_NAMES


@pytest.mark.python_only
@pytest.mark.parametrize("module", sorted(p.name for p in PACKAGE.glob("*.py") if p.name != "layout.py"))
def test_no_module_spells_a_folder_path_itself(module):
    assert spelled_names(PACKAGE / module) == []


@pytest.mark.python_only
def test_a_module_named_like_a_file_is_about_that_file():
    """No double meanings: a module of the package whose name is a layout file's stem
    (``series.py``, ``series.npz``) owns that file, and its docstring names it (as params.py
    did not for params.json, results.py for results.csv, jobs.py for slurm/jobs.json)."""
    for name in sorted(FILE_NAMES):
        module = PACKAGE / f"{Path(name).stem}.py"
        if module.is_file():
            doc = ast.get_docstring(ast.parse(module.read_text())) or ""
            assert name in doc, f"{module.name} is not about {name}"
