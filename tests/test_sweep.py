"""The ljbreak command: sweeps end to end, continued after an interruption, bad input.

Real runs use the TINY soil-layer problem (ljbreak_sweeplib): a few
seconds each. Bad-input tests run no LAMMPS at all, or reuse one run folder.
"""

import hashlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from ljbreak.logio import log_text
from ljbreak.record import read_record
from ljbreak_testlib import HANG, child_env
from ljbreak_sweeplib import REPO, TINY, ljbreak, table_without_timing, wait_for

SET = [a for k, v in TINY.items() for a in ("--set", f"{k}={v}")]


def test_two_run_sweep_end_to_end(tmp_path):
    out = tmp_path / "sweep"
    p = ljbreak("sweep", out, *SET, "--grid", "preset=weak,strong", "-j", "2", "--no-movie")
    assert p.returncode == 0, p.stderr[-3000:]
    assert f"output folder: {out}" in p.stdout
    rows = table_without_timing(out / "results.csv")
    assert [r["preset"] for r in rows] == ["weak", "strong"]
    assert all(r["status"] == "ok" for r in rows)
    for col in ("final_sag", "peak_sag", "broken_fraction", "fragments", "first_break_time",
                "lammps_version", "plugin_version"):
        assert col in rows[0]
    weak, strong = rows
    for r in rows:
        # the -var columns as given, what the deck derived from them beside (its own values)
        assert (r["W"], r["H"], r["t_end"]) == (TINY["W"], TINY["H"], TINY["t_end"])
        held = json.loads((out / "runs" / r["run_id"] / "runner.json").read_text())["variables"]
        assert float(r["box_width"]) == pytest.approx(float(held["Wb"]), rel=1e-5)
        assert float(r["layer_thickness"]) == pytest.approx(float(held["Heff"]), rel=1e-5)
        assert float(r["layer_thickness"]) != float(TINY["H"])     # whole rows: not H itself
        assert float(r["t_last"]) == pytest.approx(float(TINY["t_end"]))
    assert float(weak["broken_fraction"]) > float(strong["broken_fraction"])
    assert float(weak["final_sag"]) > float(strong["final_sag"])
    # one stage-1 restart, computed by the first run and reused by the second
    cached = list((out / "stage1-cache").glob("*.restart"))
    assert len(cached) == 1, cached
    assert sorted(p.name for p in (out / "stage1-cache").iterdir()) == [
        cached[0].name, cached[0].name + ".sha256"]
    assert (cached[0].parent / (cached[0].name + ".sha256")).read_text().strip() == \
        hashlib.sha256(cached[0].read_bytes()).hexdigest()
    records = [read_record(out / "runs" / r["run_id"] / "out") for r in rows]
    assert [rec.stage1_computed for rec in records] == [True, False]
    assert [Path(rec.stage1).name for rec in records] == [cached[0].name] * 2
    for r in rows:
        rd = out / "runs" / r["run_id"]
        for name in ("params.json", "runner.json", "summary.json", "series.npz",
                     "out/log.lammps", "out/frames.lammpstrj", "out/COMPLETED"):
            assert (rd / name).is_file(), name
        assert json.loads((rd / "summary.json").read_text())["status"] == "ok"
    html = (out / "report.html").read_text()
    assert "<table>" in html and "figures/sweep-damage.png" in html
    assert (out / "figures" / "sweep-damage.png").stat().st_size > 10000
    # a second call continues the sweep: every run ended, nothing is redone
    before = {p: p.stat().st_mtime_ns for p in out.glob("runs/*/summary.json")}
    p = ljbreak("sweep", out, *SET, "--grid", "preset=weak,strong", "--no-report")
    assert p.returncode == 0, p.stderr[-2000:]
    assert "continuing sweep" in p.stderr
    assert before == {p: p.stat().st_mtime_ns for p in out.glob("runs/*/summary.json")}


# The second run is longer (10x: stage 1 is cheap since dt_stack, a 50-unit run could end
# before the signal came), so that the interruption finds it running.
CONTINUE_ARGS = [*(a for k, v in TINY.items() if k != "t_end" for a in ("--set", f"{k}={v}")),
               "--grid", "t_end=30,300", "--set", "preset=weak", "-j", "1", "--no-report",
               "--no-progress"]


@pytest.fixture(scope="module")
def uninterrupted_table(tmp_path_factory):
    full = tmp_path_factory.mktemp("full") / "sweep"
    p = ljbreak("sweep", full, *CONTINUE_ARGS)
    assert p.returncode == 0, p.stderr[-3000:]
    return table_without_timing(full / "results.csv")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_interrupted_sweep_continues_to_the_same_table(tmp_path, sig, uninterrupted_table):
    args = CONTINUE_ARGS
    expected = uninterrupted_table

    cut = tmp_path / "cut"
    # SIGINT at its default, as in a terminal: a suite started in the background (CI, `&`)
    # inherits it ignored, and the sweep would then rightly run on to the end
    proc = subprocess.Popen([sys.executable, "-m", "ljbreak", "sweep", str(cut), *args], cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL, env=child_env(),
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    runs = [r["run_id"] for r in expected]
    first, second = (cut / "runs" / rid for rid in runs)
    assert wait_for(lambda: (first / "summary.json").is_file() and (second / "params.json").is_file())
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=HANG)
    assert proc.returncode == (130 if sig == signal.SIGINT else -signal.SIGKILL), err
    assert not (second / "summary.json").exists()
    if sig == signal.SIGINT:
        assert "interrupted" in err and "again to continue the sweep" in err
        rows = table_without_timing(cut / "results.csv")
        assert [r["status"] for r in rows] == ["ok", "pending"]
    # the killed sweep's LAMMPS process is gone too (PR_SET_PDEATHSIG / killpg)
    assert wait_for(lambda: not _running(second))
    kept = (first / "summary.json").stat().st_mtime_ns
    p = ljbreak("sweep", cut, *args)
    assert p.returncode == 0, p.stderr[-3000:]
    assert (first / "summary.json").stat().st_mtime_ns == kept      # not redone
    got = table_without_timing(cut / "results.csv")
    assert got == expected


def _running(run_dir):
    """Is a process still working in this run folder (its command line names it)?"""
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                cmd = open(f"/proc/{pid}/cmdline", "rb").read().decode(errors="replace")
            except OSError:
                continue
            if str(run_dir) in cmd and "ljbreak.runner" in cmd:
                return True
    return False


def test_failed_run_is_recorded_and_the_sweep_goes_on(tmp_path):
    out = tmp_path / "sweep"
    # values that pass the deck's checks, but stage 1 does not come to rest in time: the
    # deck stops with its own ERROR line while running
    p = ljbreak("sweep", out, *SET, "--run", "name=bad stack_tmax=20", "--run", "name=ok preset=strong",
                "--no-report", "--no-progress")
    assert p.returncode == 1, p.stderr[-2000:]
    rows = {r["name"]: r for r in table_without_timing(out / "results.csv")}
    assert rows["ok"]["status"] == "ok"
    assert rows["bad"]["status"] == "failed"
    assert "stack_tmax = 20" in rows["bad"]["reason"] and "exit status" in rows["bad"]["reason"]
    assert "failed: bad-" in p.stderr


# ----------------------------------------------------------------- bad input
def _error(p, *words):
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    assert "Traceback" not in p.stderr
    for w in words:
        assert w in p.stderr, p.stderr


def test_unknown_deck_variable(tmp_path):
    out = tmp_path / "s"
    _error(ljbreak("sweep", out, "--grid", "Dd=1,2"), "unknown deck variable 'Dd'", "did you mean D")
    _error(ljbreak("sweep", out, "--set", "outdir=/tmp/x"), "outdir")
    _error(ljbreak("sweep", out, "--grid", "D"), "NAME=")
    assert not out.exists()


@pytest.mark.parametrize("name,text,words", [
    ("s.toml", "[grid]\nD = [0.1, 0.3\n", ["malformed sweep file"]),
    ("s.toml", "[grid]\nD = 0.1\n", ["grid.D must be a non-empty list"]),
    ("s.toml", "[gird]\nD = [1]\n", ["unknown key(s) gird"]),
    ("s.yaml", "- D: 1\n- D: 2\n", ["top level must be a table"]),
    ("s.yaml", "grid: {D: [1, 2]\n", ["malformed sweep file"]),
    ("s.yaml", "runs: [{D: [1, 2]}]\n", ["must be a number or a string"]),
    ("s.yaml", "grid: {nope: [1, 2]}\n", ["unknown deck variable 'nope'"]),
    ("s.json", "{}", [".toml, .yaml or .yml"]),
])
def test_malformed_sweep_file(tmp_path, name, text, words):
    f = tmp_path / name
    f.write_text(text)
    _error(ljbreak("sweep", tmp_path / "out", "--file", f), *words)
    assert not (tmp_path / "out").exists()


def test_sweep_file_toml_and_yaml_give_the_same_runs(tmp_path):
    from ljbreak.sweep import build_runs, load_spec_file
    (tmp_path / "a.toml").write_text('[set]\nsize = "small"\n[grid]\nD = [0.1, 0.3]\n'
                                     '[[runs]]\nname = "weak"\npreset = "weak"\n')
    (tmp_path / "a.yaml").write_text("set: {size: small}\ngrid: {D: [0.1, 0.3]}\n"
                                     "runs: [{name: weak, preset: weak}]\n")
    a, b = (load_spec_file(tmp_path / n) for n in ("a.toml", "a.yaml"))
    ra, rb = (build_runs(s["grid"], s["runs"], s["set"]) for s in (a, b))
    assert [r.run_id for r in ra] == [r.run_id for r in rb]
    assert [r.vars for r in ra] == [{"size": "small", "preset": "weak"},
                                    {"size": "small", "D": "0.1"}, {"size": "small", "D": "0.3"}]


def test_folder_holding_another_sweep(tmp_path):
    from ljbreak.sweep import Sweep, build_runs
    out = tmp_path / "s"
    Sweep(out, build_runs({"D": ["0.1"]})).write_manifest()
    manifest = (out / "sweep.json").read_bytes()
    _error(ljbreak("sweep", out, "--grid", "D=0.2"), "holds another sweep")
    assert (out / "sweep.json").read_bytes() == manifest
    assert sorted(p.name for p in out.iterdir()) == ["sweep.json"]
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    _error(ljbreak("sweep", other, "--grid", "D=0.2"), "not a sweep folder")
    assert [p.name for p in other.iterdir()] == ["notes.txt"]


@pytest.mark.python_only
def test_status_and_report_read_a_folder_alike(tmp_path):
    """One reader of sweep.json (Sweep.open): the same refusal from status and report."""
    from ljbreak.sweep import Sweep, build_runs
    plain, damaged, moved = tmp_path / "plain", tmp_path / "damaged", tmp_path / "moved"
    plain.mkdir()
    damaged.mkdir()
    (damaged / "sweep.json").write_text('{"deck": "x", "nprocs": 1, "runs": "none"}')
    Sweep(moved, build_runs({"D": ["0.1", "0.2"]})).write_manifest()
    manifest = json.loads((moved / "sweep.json").read_text())
    manifest["runs"][0]["vars"]["D"] = "0.3"              # an ID that its variables do not give
    (moved / "sweep.json").write_text(json.dumps(manifest))
    for folder, words in ((tmp_path / "missing", "no such folder"),
                          (plain, "no sweep.json: not a sweep folder"),
                          (damaged, "damaged sweep manifest"),
                          (moved, "run IDs do not match")):
        for command in ("status", "report"):
            _error(ljbreak(command, folder), f"{folder}", words)


@pytest.mark.python_only
def test_a_lammps_that_does_not_start_is_named(tmp_path):
    """The pip route without MPICH found: the sweep says LAMMPS does not start, not that the
    deck refuses the values, and writes nothing."""
    fake = tmp_path / "fake" / "lammps"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text(
        "class lammps:\n    def __init__(self, *a, **k):\n"
        "        raise OSError('libmpi.so.12: cannot open shared object file')\n")
    env = {**child_env(), "PYTHONPATH": f"{fake.parent}:{os.environ.get('PYTHONPATH', '')}"}
    out = tmp_path / "s"
    p = subprocess.run([sys.executable, "-m", "ljbreak", "sweep", str(out), *SET], cwd=REPO,
                       env=env, capture_output=True, text=True, timeout=HANG)
    _error(p, "cannot start LAMMPS's Python module", "libmpi.so.12", "nothing was written")
    assert "refuses" not in p.stderr and not out.exists()


@pytest.mark.python_only
def test_help_shows_the_options_a_newcomer_needs():
    top = ljbreak("--help").stdout
    for option in ("--gpu", "--run-timeout", "--retry-failed", "--launcher", "--no-movie"):
        assert option in top, option
    report = ljbreak("report", "--help").stdout
    for option, words in (("--times", "snapshot figures"), ("--no-movie", "no GIF")):
        assert re.search(rf"^  {option}\b.*{words}", report, re.M), report


@pytest.mark.python_only
def test_a_task_refuses_a_deck_changed_since_the_sweep_was_made(tmp_path):
    """Sweep.open(check_deck=True), as a SLURM task opens its sweep: the deck must be the one
    sweep.json hashed; status and report (no check) do not read it."""
    from ljbreak.errors import LJBreakInputError
    from ljbreak.sweep import Sweep, build_runs
    shutil.copytree(REPO / "inputs", tmp_path / "inputs")      # (with whatever it includes)
    deck = tmp_path / "inputs" / "soil_layer.in"
    out = tmp_path / "s"
    Sweep(out, build_runs({"D": ["0.1", "0.2"]}), deck=deck).write_manifest()
    assert [r.vars for r in Sweep.open(out, check_deck=True).runs] == [{"D": "0.1"}, {"D": "0.2"}]
    deck.write_text(deck.read_text() + "# edited\n")
    with pytest.raises(LJBreakInputError, match="changed since this sweep was made"):
        Sweep.open(out, check_deck=True)
    deck.unlink()
    assert Sweep.open(out).deck == deck
    with pytest.raises(LJBreakInputError, match="is gone"):
        Sweep.open(out, check_deck=True)


def _copy(tiny_weak_run, tmp_path):
    rd = tmp_path / "run"
    shutil.copytree(tiny_weak_run, rd)
    return rd


def _untouched(rd, p, *words):
    before = (rd / "summary.json").read_bytes()
    _error(p, *words)
    assert (rd / "summary.json").read_bytes() == before


def test_dump_without_needed_columns(tiny_weak_run, tmp_path):
    rd = _copy(tiny_weak_run, tmp_path)
    frames = rd / "out" / "frames.lammpstrj"
    frames.write_text(frames.read_text().replace(" c_dmg[3]\n", "\n").replace("ATOMS id type x y",
                                                                               "ATOMS id type x y"))
    lines = []
    for line in frames.read_text().splitlines():  # drop the damage values too
        words = line.split()
        lines.append(" ".join(words[:-1]) if len(words) == 9 and not line.startswith("ITEM") else line)
    frames.write_text("\n".join(lines) + "\n")
    _untouched(rd, ljbreak("analyse", rd), "no 'damage' column")
    _error(ljbreak("check", frames, "--require", "damage"), "no 'damage' column")


@pytest.mark.parametrize("what", ["empty dump", "truncated dump", "empty log", "truncated log"])
def test_empty_or_truncated_files(tiny_weak_run, tmp_path, what):
    rd = _copy(tiny_weak_run, tmp_path)
    frames, log = rd / "out" / "frames.lammpstrj", rd / "out" / "log.lammps"
    path, text = (frames, frames.read_text()) if "dump" in what else (log, log_text(log))
    if what.startswith("empty"):
        path.write_text("")
    elif "dump" in what:
        path.write_text(text[: int(len(text) * 0.6)])
    else:  # cut inside the last run's thermo output
        path.write_text(text[: text.rindex("Loop time") - 200])
    word = {"empty dump": "empty", "truncated dump": "truncated", "empty log": "empty",
            "truncated log": "truncated"}[what]
    _untouched(rd, ljbreak("analyse", rd), str(path), word)
    _error(ljbreak("check", path), word)


def test_analyse_a_run_that_did_not_finish(tiny_weak_run, tmp_path):
    rd = _copy(tiny_weak_run, tmp_path)
    (rd / "out" / "COMPLETED").unlink()
    _untouched(rd, ljbreak("analyse", rd), "did not finish")


MINI_DECK = """\
# a 2D lj/break strip pulled apart: index variables D and v, outdir set by the sweep
if "$(version) < 20220000" then "python ljbreak_load input 1 SELF format p here 'from ljbreak import load as ljbreak_load'" "python ljbreak_load invoke"
variable D index 1.0
variable v index 0.05
variable outdir index /tmp
variable cache index /tmp
units lj
dimension 2
boundary f f p
lattice hex 1.1547
region box block 0 20 0 4 -0.5 0.5
create_box 1 box
create_atoms 1 box
mass 1 1.0
pair_style lj/break
pair_coeff * * ${D} 1.0
compute net all pair lj/break
variable left atom x<3
variable right atom x>17
group left variable left
group right variable right
velocity right set ${v} 0 0
fix hold left setforce 0 0 0
fix nve all nve
fix e2d all enforce2d
thermo_style custom step pe c_net[1] c_net[2]
thermo 100
run 1000
shell mkdir ${outdir}
print "done" file ${outdir}/done.txt
"""


def test_sweep_under_mpirun(tmp_path):
    """--np 2: each run under mpirun; rank 0 alone writes the run's files."""
    deck = tmp_path / "mini.in"
    deck.write_text(MINI_DECK)
    out = tmp_path / "s"
    p = ljbreak("sweep", out, "--deck", deck, "--grid", "v=0.0,0.2", "--np", "2", "--no-report",
                "--no-progress")
    assert p.returncode == 0, (p.stdout + p.stderr)[-3000:]
    rows = table_without_timing(out / "results.csv")
    assert [r["status"] for r in rows] == ["ok", "ok"]
    for r in rows:
        rd = out / "runs" / r["run_id"]
        assert "2 procs" in (rd / "startup.log").read_text()
        assert json.loads((rd / "runner.json").read_text())["status"] == "ok"
        assert (rd / "out" / "done.txt").is_file()


SHIPPED_SWEEPS = sorted((REPO / "inputs" / "sweeps").glob("*.toml"))


@pytest.mark.python_only
@pytest.mark.parametrize("path", SHIPPED_SWEEPS, ids=lambda p: p.name)
def test_shipped_sweep_files_name_only_deck_variables(path):
    """Every study's sweep file parses, builds distinct runs and sets only variables the deck
    has: a typo (t_ned) or a variable the deck lost would otherwise surface only when the
    study is run, after its first runs."""
    from ljbreak.deckvars import check_names
    from ljbreak.plan import build_runs, load_spec_file

    spec = load_spec_file(path)
    runs = build_runs(spec.get("grid"), spec.get("runs"), spec.get("set"))
    assert runs
    assert len({r.run_id for r in runs}) == len(runs)
    check_names({k for r in runs for k in r.vars}, spec.get("deck", REPO / "inputs" / "soil_layer.in"))


@pytest.mark.python_only
def test_a_row_keeps_the_values_given_beside_the_derived_ones():
    """The -var columns W, H, t_end hold what was given; box_width, layer_thickness, t_last
    what the deck derived, from a summary.json of today or of before the rename (whose W, H
    and t_end held the derived values)."""
    from ljbreak.table import row
    given = {"W": "30", "H": "4", "t_end": "30"}
    derived = {"box_width": 30.0, "layer_thickness": 3.4641016, "t_last": 29.99}
    today = row("r-1", "", given, {"status": "ok", **derived})
    before = row("r-1", "", given, {"status": "ok", "W": 30.0, "H": 3.4641016, "t_end": 29.99})
    assert today == before
    assert (today["W"], today["H"], today["t_end"]) == ("30", "4", "30")
    assert (today["box_width"], today["layer_thickness"], today["t_last"]) == \
        ("30", "3.4641", "29.99")


def test_a_sweep_with_t_end_auto_records_how_each_run_ended(tmp_path):
    """t_end auto through a sweep (the TINY scene: the weak layer breaks through and falls, the
    strong one stands): each row says why its run ended, as its record does, and its t_last
    is when."""
    out = tmp_path / "sweep"
    p = ljbreak("sweep", out, *SET, "--set", "t_end=auto", "--set", "t_max=200",
                "--grid", "preset=weak,strong", "-j", "2", "--no-movie", "--no-report")
    assert p.returncode == 0, p.stderr[-3000:]
    rows = table_without_timing(out / "results.csv")
    assert [r["t_end"] for r in rows] == ["auto", "auto"] and all(r["status"] == "ok" for r in rows)
    for r in rows:
        ended = read_record(out / "runs" / r["run_id"] / "out").ended
        assert r["ended_by"] == ended["reason"]
        assert float(r["t_last"]) == pytest.approx(ended["t"]) and float(r["t_last"]) < 200
    assert [(r["ended_by"], r["crack_outcome"]) for r in rows] == [("fallen", "broke-through"), ("rest", "intact")]
