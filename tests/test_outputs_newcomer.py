"""What a newcomer reads: the results table's columns, a report of a deck run by
hand, ``ljbreak variables``, ``--help``, the counts in messages, and the dumps' time.

The hand-run tests run the deck itself (``lmp -in inputs/soil_layer.in -var outdir DIR``,
the TINY problem of ``ljbreak_sweeplib``: 150 particles, 30 time units) once per build; the
others need no LAMMPS (``python_only``).
"""

import csv
import math
import json
import re
import shutil
import warnings

import numpy as np
import pytest

from ljbreak import scenario
from ljbreak.errors import LJBreakInputError
from ljbreak_sweeplib import REPO, TINY, ljbreak, soil_deck
from ljbreak_testlib import write_dump

python_only = pytest.mark.python_only

#: reST that must not reach a terminal: double backticks, literal-block colons, roles, links
REST = re.compile(r"``|::\s*$|:(func|mod|class|meth|data|attr|ref|doc):`|`[^`\s][^`]*`_?", re.M)


# ----------------------------------------------------------------- the results table
@python_only
def test_one_outcome_column_and_every_column_explained():
    """results.csv has one outcome (crack_outcome) and any_bond_broken, not the old
    ``outcome`` that said "cracked" for one broken bond; every column is explained, in
    the glossary the report prints and in docs/python.md."""
    from ljbreak.table import GLOSSARY, METRICS
    assert "outcome" not in METRICS
    assert {"crack_outcome", "any_bond_broken"} <= set(METRICS)
    missing = [c for c in ("run_id", "name", "status", *METRICS, "reason") if c not in GLOSSARY]
    assert missing == []
    docs = (REPO / "docs" / "python.md").read_text()
    glossary = docs[docs.index("**The columns of `results.csv`**"):]
    glossary = glossary[:glossary.index("\n\n", glossary.index("| column |"))]
    for column in METRICS:
        assert f"`{column}`" in glossary, column


@python_only
def test_outcome_by_cracks_and_any_bond_broken_apart():
    """The medium preset's case: bonds broke, no crack of H/4: intact, any_bond_broken yes."""
    from ljbreak.postprocess import CRACK_MIN, broke_through, crack_outcome
    base = dict(H=10.0, fragments=1, final_sag=1.0, broken_bonds=3, longest_crack=1.0)
    assert crack_outcome(base) == "intact" and not broke_through(base)
    assert crack_outcome({**base, "longest_crack": CRACK_MIN * 10.0}) == "cracked"
    through = {**base, "fragments": 2, "final_sag": 11.0}
    assert crack_outcome(through) == "broke-through"
    # without the bonds dump a run that broke through is still named, the rest is no verdict
    assert crack_outcome({**through, "longest_crack": None}) == "broke-through"
    assert crack_outcome({**base, "longest_crack": None}) is None


@python_only
def test_committed_run_tables_read_with_todays_names():
    """The committed regime tables of before the rename (old column ``outcome``; derived
    values written over W, H and t_end) read through the one loader: ``any_bond_broken``
    from ``outcome`` (intact: no; cracked, broke-through: yes), agreeing with broken_bonds;
    W, H, t_end under the names of what they held (box_width, layer_thickness: whole rows,
    t_last), every other column as it was. The tables written since (a layer_thickness
    column) read as they are."""
    from ljbreak.table import read_rows, upgrade_row
    derived = {"W": "box_width", "H": "layer_thickness", "t_end": "t_last"}
    tables = sorted((REPO / "docs" / "data").glob("regime_*.csv"))
    tables = [t for t in tables if "predictions" not in t.name]
    before = []
    for path in tables:
        with open(path, newline="") as f:
            raw = list(csv.DictReader(f))
        rows = read_rows(path)
        assert len(rows) == len(raw) > 0
        if "layer_thickness" in raw[0]:
            assert rows == raw, path
            continue
        before.append(path)
        for old, new in zip(raw, rows):
            assert "outcome" not in new and not set(derived) & set(new)
            assert {k: v for k, v in new.items() if k != "any_bond_broken"} == \
                {derived.get(k, k): v for k, v in old.items() if k != "outcome"}
            if old["status"] == "ok":
                assert new["any_bond_broken"] == ("yes" if int(old["broken_bonds"]) else "no"), path
    assert len(before) >= 5
    long = read_rows(REPO / "docs" / "data" / "regime_long.csv")[0]
    assert float(long["layer_thickness"]) == pytest.approx(12 * math.sqrt(3) / 2, rel=1e-5)
    # a table with today's names is left as it is: its W, H, t_end are the values given
    today = {"run_id": "x", "status": "ok", "W": "100", "H": "10", "t_end": "70", "crack_outcome": "intact",
             "any_bond_broken": "yes", "box_width": "100", "layer_thickness": "10.3923",
             "t_last": "70"}
    assert upgrade_row(today) == today
    # a table that is no run table (no status: docs/data/packings.csv) keeps its H
    packing = read_rows(REPO / "docs" / "data" / "packings.csv")[0]
    assert "H" in packing and "layer_thickness" not in packing


@python_only
def test_the_regime_map_keeps_its_bond_label():
    """studies/regime.py's map labels by single bonds, from old and new tables alike."""
    import sys
    sys.path.insert(0, str(REPO / "studies"))
    from regime import bond_outcome
    assert bond_outcome({"any_bond_broken": "no", "crack_outcome": "intact"}) == "intact"
    assert bond_outcome({"any_bond_broken": "yes", "crack_outcome": "intact"}) == "cracked"
    assert bond_outcome({"any_bond_broken": "yes", "crack_outcome": ""}) == "cracked"
    assert bond_outcome({"any_bond_broken": "yes", "crack_outcome": "broke-through"}) \
        == "broke-through"


# ----------------------------------------------------------------- a run by hand
@pytest.fixture(scope="module")
def hand_run(tmp_path_factory):
    """The deck run by hand, as a LAMMPS user does: its outdir (nothing else)."""
    root = tmp_path_factory.mktemp("hand")
    out = root / "weak"
    p = soil_deck({**TINY, "preset": "weak", "outdir": out, "cache": root / "cache"},
                  cwd=root, args=["-screen", "none"])
    assert p.returncode == 0, (p.stdout + p.stderr)[-3000:]
    assert (out / scenario.MARKER).is_file()
    return out


def _images(md):
    return re.findall(r"^!\[[^\]]*\]\(([^)]+)\)$", md, re.M)


def _not_blank(path):
    from PIL import Image
    img = np.asarray(Image.open(path).convert("RGB"), dtype=float)
    assert img.shape[0] >= 100 and img.shape[1] >= 300, (path, img.shape)
    assert img.std() > 5, path


def test_report_of_a_hand_run(hand_run, tmp_path):
    """``ljbreak report OUTDIR`` on a plain ``lmp -in soil_layer.in -var outdir OUTDIR``
    folder: analysed, then the same figures and report as a sweep's, the table explained."""
    out = tmp_path / "weak"
    shutil.copytree(hand_run, out)
    p = ljbreak("report", out, "--no-movie")
    assert p.returncode == 0, p.stderr[-3000:]
    assert (out / "summary.json").is_file() and (out / "series.npz").is_file()
    md = (out / "report.md").read_text()
    assert "1 run of the deck by hand" in md and "1 runs" not in md
    row = next(line for line in md.splitlines() if line.startswith("| weak |"))
    assert "| weak | small | 0.2 |" in row and "| ok |" in row
    assert "- `crack_outcome`: THE outcome" in md and "- `any_bond_broken`: yes if" in md
    images = _images(md)
    assert len(images) >= 8, images
    for rel in images:
        _not_blank(out / rel)
    with open(out / "results.csv", newline="") as f:
        (table,) = list(csv.DictReader(f))
    assert table["status"] == "ok" and "outcome" not in table
    assert table["crack_outcome"] in ("intact", "cracked", "broke-through")
    assert table["any_bond_broken"] == ("yes" if int(table["broken_bonds"]) else "no")
    # drawn again from what is there: not analysed a second time
    p = ljbreak("report", out, "--no-movie")
    assert p.returncode == 0 and "analysed" not in p.stderr, p.stderr[-2000:]


def test_report_of_a_folder_of_hand_runs(hand_run, tmp_path):
    for name in ("first", "second"):
        shutil.copytree(hand_run, tmp_path / "runs" / name)
    p = ljbreak("report", tmp_path / "runs", "--no-movie")
    assert p.returncode == 0, p.stderr[-3000:]
    md = (tmp_path / "runs" / "report.md").read_text()
    assert "2 runs of the deck by hand" in md
    assert "| first |" in md and "| second |" in md
    assert "figures/first/energy.png" in md and "figures/second/energy.png" in md


@python_only
def test_report_still_refuses_a_folder_with_nothing_to_draw(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    p = ljbreak("report", tmp_path)
    assert p.returncode == 2
    assert "no sweep.json: not a sweep folder" in p.stderr
    assert "outdir run by hand" in p.stderr


def test_hand_run_dump_time_is_lj_time(hand_run):
    """The frames' times are the simulation's (LJ units, t = 0 at stage 2's start), from
    the timestep in the log beside the dump: the last frame is at t_end, not at its step."""
    from ljbreak.dumpio import open_dump
    with warnings.catch_warnings():
        warnings.simplefilter("error")           # no "set to 1.0 ps"
        u, _ = open_dump(hand_run / scenario.FRAMES)
    times = np.array([ts.time for ts in u.trajectory])
    steps = np.array([ts.data["step"] for ts in u.trajectory])
    np.testing.assert_allclose(times, steps * 0.005)
    assert times[0] == 0.0 and times[-1] == pytest.approx(float(TINY["t_end"]))
    np.testing.assert_allclose(np.diff(times), float(TINY["dump_dt"]))
    assert u.trajectory.units["time"] is None


# ----------------------------------------------------------------- the dumps' time
@python_only
def test_synthetic_dump_time_from_the_log_beside_it(tmp_path):
    rng = np.random.default_rng(25)
    x = rng.uniform(0, 10, (3, 20, 2))
    steps = [0, 400, 800]
    write_dump(tmp_path / "frames.lammpstrj", steps, x, [[-1, 11], [-1, 11], [-0.5, 0.5]])
    # the stage-2 dt of the deck's record, not the log's last timestep command (stage 1's)
    (tmp_path / "log.lammps").write_text("timestep     0.02\nrun 800\n")
    given = {"D": "1", "dt_stack": "0.02", "dt": "0.0025", "g": "0.01"}
    (tmp_path / "record.jsonl").write_text(json.dumps({"event": "parameters", "given": given,
                                                       "derived": {}}) + "\n")
    from ljbreak.dumpio import log_timestep, open_dump
    assert log_timestep(tmp_path / "frames.lammpstrj") == 0.0025
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        u, _ = open_dump(tmp_path / "frames.lammpstrj")
    assert [ts.time for ts in u.trajectory] == pytest.approx([0.0, 1.0, 2.0])
    assert u.trajectory.dt == pytest.approx(0.0025)
    u.trajectory[-1]
    np.testing.assert_allclose(u.atoms.positions[:, :2], x[-1], atol=1e-4)
    u2, _ = open_dump(tmp_path / "frames.lammpstrj", dt=0.01, time_offset=5.0)
    assert [ts.time for ts in u2.trajectory] == pytest.approx([5.0, 9.0, 13.0])
    (tmp_path / "record.jsonl").unlink()
    with pytest.raises(LJBreakInputError, match="no timestep"):
        open_dump(tmp_path / "frames.lammpstrj")


# ----------------------------------------------------------------- variables, help, counts
@python_only
def test_variables_show_defaults_not_formulas():
    p = ljbreak("variables")
    assert p.returncode == 0, p.stderr
    assert "$(" not in p.stdout and "v_" not in p.stdout, p.stdout
    lines = {line.split()[0]: line for line in p.stdout.splitlines()}
    for name, value in (("W", "200"), ("H", "20"), ("gap", "60"), ("t_end", "120"),
                        ("g", "0.01"), ("dump_dt", "3"), ("pit", "52")):
        assert lines[name].split()[1] == value, lines[name]
        assert "at size default, scales with size" in lines[name], lines[name]
    assert "(default 200 × scale: 200 at size default" in lines["W"]
    assert "(default t_remove + 100 × scale: 120" in lines["t_end"]
    assert lines["scale"].split()[1] == "1" and "0.5 at size small" in lines["scale"]
    # computed from the deck's internal variables: the number, not their names. At the
    # defaults the layer has round(20 / h) = 23 rows of h = sqrt(3)/2; drag = pi m c_t / H,
    # c_t = sqrt(27 D_stack/m); rest_window = max(1, 4 H / c_t); dt_stack = min(0.02, 0.4 x
    # the stage-1 bound, 0.0524 at the defaults as checks.in's comment says)
    heff, ct = 23 * np.sqrt(3) / 2, np.sqrt(27.0)
    for name, value in (("drag", f"{np.pi * ct / heff:.4g}"), ("rest_window", f"{4 * heff / ct:.10g}"),
                        ("dt_stack", "0.02")):
        assert lines[name].split()[1] == value, lines[name]
        assert "computed by the deck from the values above" in lines[name], lines[name]
        assert not {"Heff", "ct", "dt_max1"} & set(re.findall(r"\w+", lines[name])), lines[name]
    assert lines["D"].split()[1] == "1.0" and "scales" not in lines["D"]


@python_only
def test_no_help_shows_rest_markup():
    from ljbreak.cli import parser
    p = parser()
    sub = next(a for a in p._actions if a.dest == "command")
    texts = {"ljbreak": p.format_help()}
    texts.update({f"ljbreak {name}": s.format_help() for name, s in sub.choices.items()})
    assert len(texts) >= 8
    for name, text in texts.items():
        assert not REST.search(text), (name, REST.search(text).group(0))
    top = ljbreak("--help").stdout
    assert not REST.search(top) and "ljbreak report OUT" in top
    report = ljbreak("report", "--help").stdout
    assert "run by hand" in " ".join(report.split()) and not REST.search(report)


@python_only
def test_counts_in_messages_agree_with_their_number(tmp_path):
    from ljbreak.text import plural
    assert [plural(n, "run") for n in (0, 1, 2)] == ["0 runs", "1 run", "2 runs"]
    x = np.zeros((1, 1, 2))
    write_dump(tmp_path / "one.lammpstrj", [0], x, [[-1, 1], [-1, 1], [-0.5, 0.5]])
    p = ljbreak("check", tmp_path / "one.lammpstrj")
    assert p.returncode == 0, p.stderr
    assert "1 frame, step 0, 1 atom in the first" in p.stdout, p.stdout
    write_dump(tmp_path / "two.lammpstrj", [0, 10], np.zeros((2, 3, 2)),
               [[-1, 1], [-1, 1], [-0.5, 0.5]])
    assert "2 frames, steps 0..10, 3 atoms" in ljbreak("check", tmp_path / "two.lammpstrj").stdout


def test_check_counts_of_a_hand_run(hand_run):
    p = ljbreak("check", hand_run / scenario.LOG, hand_run / scenario.BONDS)
    assert p.returncode == 0, p.stderr
    assert re.search(r"log, LAMMPS \S+, \d+ runs, \d+ thermo rows", p.stdout), p.stdout
    assert re.search(r"local dump, 31 frames", p.stdout), p.stdout
