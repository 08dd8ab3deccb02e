"""Hostile inputs to the soil-layer deck: values at the edge of a double,
misspelt variables, integers past their range, folders that cannot be written, silent
fallbacks, and what ``stage check`` leaves behind.

Each case is one ``lmp -in inputs/soil_layer.in`` process (a deck's ``quit`` ends the
process on 2021), mostly ``-var stage check`` at the small size. A refusal is the deck's
own ``ERROR: soil_layer.in: ...`` line, exit status 1, nothing written; never an abort,
an exception or a message about another variable.
"""

import os
import re
import subprocess
from concurrent.futures import ThreadPoolExecutor

import pytest

from ljbreak.logio import log_text
from ljbreak_sweeplib import DECK, TINY, soil_deck
from ljbreak_testlib import error_lines as errors, tmpfs

ERR = "ERROR: soil_layer.in: "


def _deck_line(keyword):
    """The words of soil_layer.in's ``ljbreak/deck soil_layer.in KEYWORD ...`` line."""
    text = DECK.read_text()
    call = text[text.index(f"ljbreak/deck soil_layer.in {keyword} "):].split("\n")
    words = []
    for line in call:
        words += line.rstrip("&").split()
        if not line.rstrip().endswith("&"):
            break
    return words[3:]


#: the deck's numeric variables, after "within LO HI"
WITHIN = _deck_line("number")[1:3]
NUMERIC = _deck_line("number")[3:]
#: at the window's edges, through every formula of the deck: all of them for every variable
EDGES = ["1e-30", "1e30", "-1e-30", "-1e30"]
#: beyond a double (1e+-400), subnormal (1e-310), outside the window: the plugin's number
#: check, one code path for every name, so each variable gets 1e+-400 and one of the others
#: in turn (every magnitude on 7-8 variables; a process is ~0.6 s on 2021)
BEYOND = ["1e-400", "1e400"]
OUTSIDE = ["1e-310", "1e-300", "1e300", "1e308"]

#: what a crash looks like: an uncaught exception, MPI_Abort, a Python traceback
CRASH = re.compile(r"terminate called|what\(\)|MPI_ABORT|MPI_Abort|Traceback|Segmentation|"
                   r"std::|invalid_argument|out_of_range", re.I)


def run_deck(folder, env=None, args=("-echo", "none"), **variables):
    """The deck at the small size in an empty cwd under ``folder``: (status, output)."""
    cwd = folder / "cwd"
    cwd.mkdir(parents=True, exist_ok=True)
    values = {"size": "small", "outdir": folder / "out", "cache": folder / "cache", **variables}
    p = soil_deck(values, cwd=cwd, env=env, args=args)
    return p.returncode, p.stdout + p.stderr


def names(name, value):
    """A pattern for ``NAME = VALUE`` as a whole (not ``dump_dt = 1e30`` for dt)."""
    return re.compile(rf"(?<![\w.]){re.escape(name)} = {re.escape(value)}(?![\w.+-])")


def nothing_written(folder):
    return (not (folder / "out").exists() and not (folder / "cache").exists()
            and list((folder / "cwd").iterdir()) == [])


# ------------------------------------------------------------------ 1: numbers at a double's edge

CASES = [(n, v) for i, n in enumerate(NUMERIC) for v in EDGES + BEYOND + [OUTSIDE[i % len(OUTSIDE)]]]


@pytest.fixture(scope="module")
def magnitude_runs(request, tmp_path_factory):
    """The selected cases of test_every_magnitude, two processes at a time."""
    wanted = [tuple(item.callspec.params["case"]) for item in request.session.items
              if getattr(item, "originalname", None) == "test_every_magnitude"]
    root = tmp_path_factory.mktemp("magnitudes")

    def run(case):
        folder = root / f"{case[0]}_{case[1]}"
        return case, folder, *run_deck(folder, stage="check", **{case[0]: case[1]})

    with ThreadPoolExecutor(max_workers=2) as pool:
        return {case: rest for case, *rest in pool.map(run, wanted)}


def out_of_window(value):
    x = float(value)
    return x != 0 and not float(WITHIN[0]) <= abs(x) <= float(WITHIN[1])


@pytest.mark.parametrize("case", CASES, ids=[f"{n}={v}" for n, v in CASES])
def test_every_magnitude(magnitude_runs, case):
    """Every numeric variable at every magnitude: passes the checks, or is refused with a
    message that names it and its value; a value beyond the window by the number check."""
    name, value = case
    folder, rc, output = magnitude_runs[case]
    assert not CRASH.search(output), output[-3000:]
    assert nothing_written(folder)
    if rc == 0:
        assert not out_of_window(value)
        assert "stage = check: the parameters pass the checks" in output
        return
    assert rc == 1, output[-3000:]
    found = errors(output)
    assert len(found) == 1, output[-3000:]
    if out_of_window(value):
        assert found[0] == (f"{ERR}{name} = {value}: out of range: the deck reads numbers of "
                            f"magnitude {float(WITHIN[0]):g} to {float(WITHIN[1]):g} (or 0); "
                            "beyond them its formulas underflow or overflow a double"), found
    else:
        assert names(name, value).search(found[0]), found


@pytest.mark.parametrize("variables", [
    {"damping": "1e-30", "removal_drag": "1e-30", "t_remove": "1e-30"},
    {"ke_rest": "1e-30", "stack_tmax": "2"},            # cannot come to rest: the deck says so
    {"max_particles": "2147483647", "pit": "1e4", "thermo_dt": "1"},
], ids=["tiny-dampings", "tiny-ke_rest", "large-box"])
def test_extreme_accepted_values_run(tmp_path, variables):
    """Values at the window's edge that pass the checks run: to t_end, or to the deck's own
    named stop (a stage not at rest by stack_tmax), never a LAMMPS crash."""
    rc, output = run_deck(tmp_path, **{**TINY, "t_end": "4", "dump_dt": "2", **variables})
    assert not CRASH.search(output), output[-3000:]
    found = errors(output)
    if rc != 0:
        assert rc == 1 and len(found) == 1 and found[0].startswith(ERR + "stack_tmax = "), \
            output[-3000:]
    else:
        assert (tmp_path / "out" / "COMPLETED").is_file()


@pytest.mark.parametrize("variables,message", [
    ({"pit": "1e8"}, "pit = 1e8: the stage-2 box"),
    ({"g": "1e30"}, "dt = 0.005: beyond the stage-1 bound"),    # a fall that hard: by name
    # (a long t_end no longer makes the pit too deep: its default stops at 10 (gap + 2 H) + 2 a)
    ({"t_end": "1e7", "pit": "1e9"}, "pit = 1e9: the stage-2 box"),
    ({"t_end": "auto", "t_max": "1e8"}, "t_max = 1e8: that is 2e+10 steps of dt = 0.005"),
    ({"t_end": "1e8"}, "t_end = 1e8: that is 2e+10 steps of dt = 0.005, more than a LAMMPS run "
     "takes (2147483647)"),
    ({"dt": "1e-12"}, "t_end = 70: that is 7e+13 steps of dt = 1e-12"),
    ({"thermo_dt": "1e8"}, "thermo_dt = 1e8: that is 2e+10 steps of dt = 0.005"),
    ({"skin": "100"}, "skin = 100: the neighbor cutoff"),
    ({"drag": "1e30"}, "drag = 1e30: fix viscous is explicit"),
    ({"removal_drag": "200"}, "removal_drag = 200: fix viscous is explicit"),
    ({"damping": "40"}, "damping = 40: the pair damping is explicit"),
    # its fall once read as 0 (0.5 (x + y - |x - y|) of 1e56 and 1e29)
    ({"stack_factor": "1e30"}, "dt = 0.005: beyond the stage-1 bound"),
])
def test_derived_quantities_are_named(tmp_path, variables, message):
    """A value that passes its own check but makes a derived quantity that LAMMPS cannot
    take (a step count past 2^31, a box of too many neighbor bins, a cutoff past the
    periodic images, an explicit drag that flips velocities) is refused by name in the
    checks, not by LAMMPS (or NaN) after stage 1."""
    rc, output = run_deck(tmp_path, stage="check", **variables)
    assert rc == 1, output[-3000:]
    found = errors(output)
    assert len(found) == 1 and found[0].startswith(ERR + message), found
    for name, value in variables.items():
        assert names(name, value).search(found[0]), found
    assert nothing_written(tmp_path)


# ------------------------------------------------------------------ 2: unknown variables

@pytest.mark.parametrize("name,value,hint", [
    ("gapp", "40", " (did you mean gap?)"),
    ("dimensions", "3", " (did you mean dimension?)"),   # dimension is the deck's since issue 28
    ("Seed", "5", " (did you mean seed?)"),
    ("deck", "/tmp", ""),
])
@pytest.mark.parametrize("stage", ["check", "all"])
def test_an_unknown_variable_is_refused(tmp_path, name, value, hint, stage):
    rc, output = run_deck(tmp_path, stage=stage, **{name: value})
    assert rc == 1, output[-3000:]
    assert errors(output) == [
        f'{ERR}{name} = {value}: not a variable of this deck{hint}; declare a variable of your '
        f'own with -var extra_vars "{name} ..." (ljbreak variables lists the deck\'s)'], output
    assert nothing_written(tmp_path)


def test_extra_vars_declares_a_users_own(tmp_path):
    rc, output = run_deck(tmp_path, stage="check", extra_vars="gapp mine", gapp="40", mine="x")
    assert rc == 0, output[-3000:]
    rc, output = run_deck(tmp_path / "b", stage="check", extra_vars="mine", gapp="40", mine="x")
    assert rc == 1 and errors(output)[0].startswith(f"{ERR}gapp = 40: not a variable"), output


@pytest.mark.python_only
def test_the_known_list_is_the_decks_variables():
    """soil_layer.in's known list is what ``ljbreak variables`` reads from the deck (the
    index variables), so every -var a sweep or runner passes is accepted."""
    from ljbreak.deckvars import deck_variables
    known = _deck_line("known")
    assert known[0] == "extra_vars"
    assert set(known) == set(deck_variables(DECK)), set(known) ^ set(deck_variables(DECK))


# ------------------------------------------------------------------ 3: integers

@pytest.mark.parametrize("name,value,ok", [
    ("seed", "1e3", False), ("seed", "2147483648", False), ("seed", "0", False),
    ("seed", "-5", False), ("seed", "1000.0", False), ("seed", "2147483647", True),
    ("obstacle_rows", "2.5", False), ("obstacle_rows", "3", True),
    ("max_particles", "1e7", False), ("max_particles", "99999999999", False),
    ("max_particles", "2147483647", True),
])
def test_integers_as_lammps_reads_them(tmp_path, name, value, ok):
    """seed, obstacle_rows and max_particles: digits, 1 to 2^31 - 1 (displace_atoms random
    reads the seed with inumeric: "1e3" was an error, 2^31 wrapped on 2021 after the
    outdir existed); the same text gives the same answer on both builds."""
    rc, output = run_deck(tmp_path, stage="check", **{name: value})
    if ok:
        assert rc == 0, output[-3000:]
        return
    assert rc == 1, output[-3000:]
    tail = ", written with digits only" if not re.fullmatch(r"-?\d+", value) else ""
    assert errors(output) == [f"{ERR}{name} = {value}: must be an integer from 1 to "
                              f"2147483647{tail}"], output
    assert nothing_written(tmp_path)


def test_the_largest_seed_stacks(tmp_path):
    """2^31 - 1 passes displace_atoms random on both builds (stage 1 of a tiny layer)."""
    rc, output = run_deck(tmp_path, **{**TINY, "seed": "2147483647", "stage": "1",
                                       "stack_tmax": "4"})
    assert not CRASH.search(output), output[-3000:]
    # stage 1 starts (the jitter is applied), whatever the short time limit then says
    assert "stage 1: computing" in output and "displace_atoms" not in "".join(
        errors(output)), output[-3000:]


# ------------------------------------------------------------------ 4, 5: folders

@pytest.fixture
def read_only(tmp_path):
    """A read-only tmpfs (root only; skipped where mounting is not allowed)."""
    with tmpfs(tmp_path / "ro", "ro,size=1m") as mnt:
        yield mnt


@pytest.mark.parametrize("name", ["outdir", "cache"])
@pytest.mark.parametrize("where", ["itself", "below"])
@pytest.mark.parametrize("stage", ["check", "all"])
def test_a_read_only_folder_is_refused_first(tmp_path, read_only, name, where, stage):
    """A folder on a read-only file system (the folder itself, or one to create in it) is
    named before anything is written (was: the cache failed after stage 1 was computed)."""
    folder = read_only if where == "itself" else read_only / "sub" / "dir"
    rc, output = run_deck(tmp_path, stage=stage, **{name: folder})
    assert rc == 1, output[-3000:]
    assert errors(output) == [f"{ERR}{name} = {folder}: cannot write in {read_only}: "
                              "Read-only file system"], output
    other = tmp_path / ("cache" if name == "outdir" else "out")
    assert not other.exists() and list((tmp_path / "cwd").iterdir()) == []


def test_a_read_only_cache_that_holds_the_packing_serves(tmp_path):
    """A cache is written only when it lacks the packing: read-only, it still serves."""
    cache = tmp_path / "ro"
    cache.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(cache)],
                      capture_output=True).returncode != 0:
        pytest.skip("cannot mount a tmpfs here")
    try:
        rc, output = run_deck(tmp_path / "s1", **{**TINY, "stage": "1", "cache": cache})
        assert rc == 0, output[-3000:]
        assert subprocess.run(["mount", "-o", "remount,ro", str(cache)]).returncode == 0
        for stage in ("check", "2"):
            rc, output = run_deck(tmp_path / stage, **{**TINY, "stage": stage, "cache": cache,
                                                       "t_end": "3", "dump_dt": "1"})
            assert rc == 0, output[-3000:]
    finally:
        subprocess.run(["umount", "-l", str(cache)], capture_output=True)


@pytest.mark.parametrize("name", ["outdir", "cache"])
@pytest.mark.parametrize("stage", ["check", "all"])
def test_a_dangling_link_is_named(tmp_path, name, stage):
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "gone")
    for folder in (link, link / "sub"):
        rc, output = run_deck(tmp_path, stage=stage, **{name: folder})
        assert rc == 1, output[-3000:]
        assert errors(output) == [f"{ERR}{name} = {folder}: {link} is a dangling symbolic link "
                                  f"(to {tmp_path}/gone: No such file or directory); remove the "
                                  "link or point it at a folder"], output
        assert not (tmp_path / "gone").exists() and not (tmp_path / "out").exists()


def test_a_file_in_the_way_is_named(tmp_path):
    (tmp_path / "file").write_text("x")
    rc, output = run_deck(tmp_path, stage="all", cache=tmp_path / "file" / "c")
    assert errors(output) == [f"{ERR}cache = {tmp_path}/file/c: {tmp_path}/file exists and is "
                              "not a folder"], output
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("stage", ["check", "all"])
def test_a_path_too_long_is_refused_before_any_folder(tmp_path, stage):
    """A cache path whose stage-1 file would pass PATH_MAX (it made outdir, then failed):
    refused by name, no folder made; so is a part longer than NAME_MAX."""
    deep = "/".join(["d" * 200] * 20)          # 4020 characters: the folder fits, its file not
    cache = tmp_path / deep
    rc, output = run_deck(tmp_path, stage=stage, cache=cache)
    assert rc == 1, output[-3000:]
    line = errors(output)[0]
    assert line.startswith(f"{ERR}cache = {cache}: the run writes {cache}/stage1-"), line
    assert "characters, more than a path may have (PATH_MAX - 1 = 4095)" in line, line
    assert nothing_written(tmp_path) and not (tmp_path / ("d" * 200)).exists()
    rc, output = run_deck(tmp_path, stage=stage, outdir=tmp_path / ("o" * 256) / "x")
    assert errors(output) == [f"{ERR}outdir = {tmp_path}/{'o' * 256}/x: its part {'o' * 256} is "
                              "256 characters long, more than a file name may have (NAME_MAX "
                              "= 255)"], output
    assert nothing_written(tmp_path)


# ------------------------------------------------------------------ 5: resume's choice is said

def test_resume_says_which_restart_and_why_not_a_later_one(tmp_path):
    """-var resume DIR continues from the latest whole restart; a later one cut short (a
    kill while writing) is skipped, and the log and screen say so and which one it used."""
    first = tmp_path / "first"
    rc, output = run_deck(first, **{**TINY, "t_end": "8", "dump_dt": "1", "restart_dt": "2"})
    assert rc == 0, output[-3000:]
    out = first / "out"
    (out / "COMPLETED").unlink()                           # as if killed after the last one
    steps = sorted(int(p.suffix[1:]) for p in out.glob("restart.*"))
    assert len(steps) >= 3, steps
    last = out / f"restart.{steps[-1]}"
    last.write_bytes(last.read_bytes()[:-100])             # cut short
    rc, output = run_deck(tmp_path / "second", **{**TINY, "t_end": "8", "dump_dt": "1",
                                                  "restart_dt": "2", "resume": out})
    assert rc == 0, output[-3000:]
    said = (f"WARNING: soil_layer.in: resume = {out}: resuming from restart.{steps[-2]}; "
            f"skipped: restart.{steps[-1]} (cut short: no end-of-file mark)")
    assert said in output
    assert said in log_text(tmp_path / "second" / "out" / "log.lammps")


# ------------------------------------------------------------------ 6: stage check leaves nothing

@pytest.mark.parametrize("extra", [{}, {"D": "-1"}], ids=["passes", "refused"])
def test_stage_check_leaves_no_log_in_the_cwd(tmp_path, extra):
    """Without -log, LAMMPS opens ./log.lammps at start-up: stage check removes it (the
    screen shows its output), a run keeps it, and a -log FILE of the user's stays."""
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    base = ["lmp", "-in", str(DECK), "-nocite", "-var", "size", "small", "-var", "outdir",
            str(tmp_path / "out"), "-var", "cache", str(tmp_path / "cache")]
    extra_args = [w for k, v in extra.items() for w in ("-var", k, v)]
    from ljbreak_testlib import child_env
    run = lambda *more: subprocess.run([*base, *extra_args, *more], cwd=cwd, capture_output=True,
                                       text=True, env=child_env(), stdin=subprocess.DEVNULL,
                                       timeout=300)
    said = "ERROR: soil_layer.in: D = -1" if extra else "the parameters pass the checks"
    p = run("-var", "stage", "check")
    assert p.returncode == (1 if extra else 0) and said in p.stdout, p.stdout[-3000:]
    assert list(cwd.iterdir()) == []
    p = run("-var", "stage", "check", "-log", "mine.log")
    assert said in log_text(cwd / "mine.log")
    (cwd / "mine.log").unlink()
    # -screen none: the log is all there is, so it stays
    p = run("-var", "stage", "check", "-screen", "none")
    assert said in log_text(cwd / "log.lammps")
    (cwd / "log.lammps").unlink()
    # a misspelt variable: refused, and the log goes too
    p = run("-var", "stage", "check", "-var", "gapp", "1")
    assert p.returncode == 1 and "gapp = 1: not a variable" in p.stdout
    assert list(cwd.iterdir()) == []
    assert not (tmp_path / "out").exists() and not (tmp_path / "cache").exists()


def test_droplog_spares_another_file_named_log_lammps(tmp_path):
    """Only the file this process opened goes: a log.lammps put in its place stays."""
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    deck = cwd / "in.check"
    deck.write_text(f'shell mv log.lammps old.log\nprint "x" file {cwd}/log.lammps\n'
                    f"include {DECK}\n")
    from ljbreak_testlib import child_env
    p = subprocess.run(["lmp", "-in", deck.name, "-nocite", "-var", "stage", "check",
                        "-var", "size", "small", "-var", "outdir", str(tmp_path / "o"),
                        "-var", "cache", str(tmp_path / "c")], cwd=cwd, capture_output=True,
                       text=True, env=child_env(), stdin=subprocess.DEVNULL, timeout=300)
    assert log_text(cwd / "log.lammps") == "x\n", p.stdout[-3000:]
    assert os.path.exists(cwd / "old.log")
