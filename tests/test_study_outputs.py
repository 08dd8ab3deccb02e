"""A study writes its committed tables (docs/data/) only when asked (--docs): by default
into its work folder (--out). studies/ensemble.py's predict and run-* commands, on a copy
of docs/data/ (the sweeps themselves replaced by a stub: what is tested is where the
table goes)."""

import shutil
import sys

import pytest

from ljbreak_benchlib import REPO, study_module

pytestmark = pytest.mark.python_only


@pytest.fixture
def ensemble(tmp_path, monkeypatch):
    module = study_module("ensemble")
    data = tmp_path / "data"
    shutil.copytree(REPO / "docs" / "data", data)
    monkeypatch.setattr(module, "DATA", data)
    files = {k: (v[0], data / v[1].name) for k, v in module.STUDY_FILES.items()}
    monkeypatch.setattr(module, "STUDY_FILES", files)
    row = {c: "1" for c in module.RUN_COLUMNS}
    monkeypatch.setattr(module, "run_sweeps", lambda out, jobs, files: ([dict(row, status="ok")], 0.0))
    return module, data


def run(module, monkeypatch, *argv):
    monkeypatch.setattr(sys, "argv", ["ensemble.py", *argv])
    return module.main()


@pytest.mark.parametrize("command, table", [("predict", "regime_predictions.csv"), ("run-form", "regime_form.csv")])
def test_committed_table_written_only_with_docs(ensemble, tmp_path, monkeypatch, command, table):
    module, data = ensemble
    committed = (data / table).read_bytes()
    out = tmp_path / "work"
    assert run(module, monkeypatch, command, "--out", str(out)) == 0
    assert (data / table).read_bytes() == committed
    assert (out / table).is_file()
    (data / table).unlink()
    assert run(module, monkeypatch, command, "--out", str(tmp_path / "other"), "--docs") == 0
    assert (data / table).is_file() and not (tmp_path / "other" / table).exists()
