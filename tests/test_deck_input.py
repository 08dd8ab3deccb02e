"""The soil-layer deck's checks of its -var values (docs/soil_layer.md, "Validation").

Each case is one ``lmp -in inputs/soil_layer.in`` process at the small size that
must stop with exit status 1 and the deck's own ``ERROR: soil_layer.in: ...``
line, having written nothing: no outdir, no cache, nothing in its cwd. A control stops at a later
error instead (stage 2 without a cached packing), which shows that the value in
question passed. Expected numbers come from the problem's definition, not from
the deck's prints.
"""

import math
import shutil

import pytest

from ljbreak_sweeplib import DECK, soil_deck
from ljbreak_testlib import error_lines

ERR = "ERROR: soil_layer.in: "

#: Every numeric variable of the deck (its header, "PARAMETERS").
NUMERIC = ["D", "a", "m", "scale", "W", "H", "gap", "pit", "obstacle_rows", "t_remove",
           "t_end", "g", "stack_factor", "D_stack", "drag", "damping", "dt", "ke_rest",
           "rest_window", "stack_tmax", "loose", "jitter", "seed", "skin", "thermo_dt",
           "dump_dt", "restart_dt", "max_particles", "removal_drag", "bond_form"]

#: Text that is not a decimal number both LAMMPS builds read the same way.
NOT_NUMBERS = ["abc", "", "nan", "inf", "1,5", "1e", "0x10", "--1", "1 5", " 1", "+1",
               "1.5.2", "1e-", "it's", "$x", "1#2", "(1"]

#: The small problem (scale 0.5), as the deck defines it.
W_SMALL, H_SMALL, OBSTACLE_ROWS = 100.0, 10.0, 2


def particles(W, H, a=1.0):
    """Soil and obstacle particles of a request: whole rows of h = a sqrt(3)/2."""
    return (round(H / (a * math.sqrt(3) / 2)) + OBSTACLE_ROWS) * round(W / a)


def run_deck(tmp_path, env=None, **variables):
    """Run the deck in an empty cwd; return (exit status, screen output)."""
    cwd = tmp_path / "cwd"
    cwd.mkdir(parents=True)
    args = {"size": "small", "outdir": tmp_path / "out", "cache": tmp_path / "cache",
            **variables}
    p = soil_deck(args, cwd=cwd, env=env, args=["-echo", "none"])
    return p.returncode, p.stdout + p.stderr


def assert_refused(tmp_path, message, **variables):
    """The run stops with exactly this deck error and leaves nothing behind."""
    rc, output = run_deck(tmp_path, **variables)
    assert rc == 1, output[-2000:]
    assert error_lines(output) == [ERR + message], output[-2000:]
    assert not (tmp_path / "out").exists() and not (tmp_path / "cache").exists()
    assert list((tmp_path / "cwd").iterdir()) == []


def assert_passes(tmp_path, **variables):
    """The values pass every check: the run stops only for the missing stage-1 packing."""
    rc, output = run_deck(tmp_path, stage=2, **variables)
    assert rc == 1, output[-2000:]
    errors = error_lines(output)
    assert len(errors) == 1 and errors[0].startswith(ERR + "stage = 2: no stage-1 restart"), \
        output[-2000:]


# ------------------------------------------------------------------ item 6: numbers

@pytest.mark.parametrize("value", NOT_NUMBERS, ids=repr)
def test_not_a_number(tmp_path, value):
    assert_refused(tmp_path, f"D = {value}: not a number", D=value)


@pytest.mark.parametrize("name", NUMERIC)
def test_every_numeric_variable_is_checked(tmp_path, name):
    """Each variable, also those whose defaults are formulas of others (W of scale)."""
    value = NOT_NUMBERS[NUMERIC.index(name) % len(NOT_NUMBERS)]
    assert_refused(tmp_path, f"{name} = {value}: not a number", **{name: value})


def test_numbers_in_every_accepted_form_pass(tmp_path):
    assert_passes(tmp_path, D="1.", D_stack=".5e1", a="1", m="1.0E0", gap="3e+1",
                  damping="-0")


@pytest.mark.parametrize("value", ["1", "1.0", "0.5", "1e-3"])
def test_bond_form_in_its_range_passes(tmp_path, value):
    assert_passes(tmp_path, bond_form=value)


@pytest.mark.parametrize("value", ["0", "-0.5", "1.0000001", "2"])
def test_bond_form_out_of_range_is_refused(tmp_path, value):
    assert_refused(tmp_path, f"bond_form = {value}: must be in (0, 1] (the t = 0 network "
                   "bonds the pairs closer than bond_form*b; 1: all within b)", bond_form=value)


# ------------------------------------------------------------------ item 7: dt, intervals, size

def test_restart_interval_shorter_than_dt(tmp_path):
    assert_refused(tmp_path, "restart_dt = 0.0001: must be 0 (no periodic restarts) or at "
                   "least dt = 0.005", restart_dt=0.0001)


def test_restart_interval_zero_passes(tmp_path):
    assert_passes(tmp_path, restart_dt=0)


def test_stability_bound_comes_before_the_intervals(tmp_path):
    """dt = 5 is far beyond 2/omega_max = 2/sqrt(6*72) = 0.0962 (and beyond thermo_dt)."""
    rc, output = run_deck(tmp_path, dt=5)
    assert rc == 1
    errors = error_lines(output)
    assert len(errors) == 1 and errors[0].startswith(
        ERR + "dt = 5: beyond the velocity-Verlet stability bound 2/omega_max = 0.09623"), errors


@pytest.mark.parametrize("dt", [0.09, 0.07, 0.0531])
def test_stage1_bound(tmp_path, dt):
    """Below 2/omega_max, but beyond what stacking survives (measured: lost atoms from 0.068)."""
    rc, output = run_deck(tmp_path, dt=dt)
    assert rc == 1
    errors = error_lines(output)
    assert len(errors) == 1 and errors[0].startswith(ERR + f"dt = {dt}: beyond the stage-1 "
                                                     "bound"), errors
    assert not (tmp_path / "out").exists() and not (tmp_path / "cache").exists()


def test_stage1_bound_admits_a_surviving_dt(tmp_path):
    assert_passes(tmp_path, dt=0.05)


def test_size_limit_names_the_particle_count(tmp_path):
    n = particles(W_SMALL, 1e9)
    assert_refused(tmp_path, f"W = 100, H = 1e9: that is {n} particles (soil and obstacle: "
                   "(round(H/h) + obstacle_rows) round(W/a) with a = 1.0, obstacle_rows = 2, "
                   "scale = 0.5), more than max_particles = 1000000; raise -var max_particles if "
                   "you mean it", H="1e9")


def test_size_limit_is_a_variable(tmp_path):
    n = particles(W_SMALL, H_SMALL)
    assert_refused(tmp_path, f"W = 100, H = 10: that is {n} particles (soil and obstacle: "
                   "(round(H/h) + obstacle_rows) round(W/a) with a = 1.0, obstacle_rows = 2, "
                   f"scale = 0.5), more than max_particles = {n - 1}; raise -var max_particles if "
                   "you mean it", max_particles=n - 1)
    assert_passes(tmp_path / "raised", max_particles=n)


def test_output_root_with_dash_and_dot(tmp_path):
    """$LJBREAK_OUTPUT is a path: "-" and "." in it once stopped an "if" of the deck."""
    root = tmp_path / "my-runs.d"
    rc, output = run_deck(tmp_path, env={"LJBREAK_OUTPUT": str(root)}, outdir=None, cache=None,
                          stage=2)
    assert rc == 1
    assert error_lines(output)[0].startswith(
        f"{ERR}stage = 2: no stage-1 restart for these parameters: {root}/stage1-cache/"), output
    assert not root.exists()


@pytest.mark.python_only
def test_the_checks_need_no_scratch_files():
    """The number and path checks are a command of the plugin (ljbreak/deck): no file of
    the deck names a scratch folder or /proc, and none runs a shell before its folders."""
    text = "\n".join(f.read_text() for f in DECK.parent.glob("*.in"))
    assert "/tmp" not in text and "/proc" not in text
    head = DECK.read_text().split("include      ${deck}/files.in")[0]
    assert not [line for line in head.splitlines() if line.split("#")[0].split()[:1] == ["shell"]]


# ------------------------------------------------------------------ item 3: paths

ODD = [(" ", "a space"), ('"', "'\"'"), ("'", "'''"), ("$", "'$'"), (";", "';'"), ("#", "'#'"),
       ("(", "'('"), (",", "','"), ("*", "'*'"), ("\u00e9", "the byte 0xc3")]


@pytest.mark.parametrize("name", ["outdir", "cache"])
@pytest.mark.parametrize("char,said", ODD, ids=repr)
def test_odd_paths_are_refused_by_name_and_character(tmp_path, name, char, said):
    """A path LAMMPS or a shell would split or read: refused, naming the variable and the
    character, before anything is written, by a run and by -var stage check alike."""
    for stage in ("all", "check"):
        bad = f"{tmp_path}/{stage}/my{char}runs"
        rc, output = run_deck(tmp_path / stage, stage=stage, **{name: bad})
        assert rc == 1, output[-2000:]
        errors = error_lines(output)
        assert len(errors) == 1 and errors[0].startswith(f"{ERR}{name} = {bad}: holds {said};"), \
            errors
        assert sorted(p.name for p in (tmp_path / stage).iterdir()) == ["cwd"]
        assert list((tmp_path / stage / "cwd").iterdir()) == []


def test_plain_path_characters_pass(tmp_path):
    assert_passes(tmp_path, outdir=tmp_path / "r-1_a.b+c@d%e=f:g~h" / "out")


def test_a_deck_folder_with_a_space_is_refused(tmp_path):
    """The deck finds its include files through its own folder: a folder that LAMMPS
    cannot pass to include is named, with what to do, before anything is written."""
    folder = tmp_path / "my deck"
    shutil.copytree(DECK.parent, folder, ignore=shutil.ignore_patterns("bench", "sweeps"))
    p = soil_deck({"size": "small", "stage": "check"}, deck=folder / DECK.name, cwd=tmp_path)
    assert p.returncode == 1
    assert error_lines(p.stdout) == [f"{ERR}the deck's folder {folder} holds a space, which "
                                     "LAMMPS cannot pass to include; copy the deck's files to "
                                     "another folder"], p.stdout[-2000:]


def test_a_copy_of_the_deck_reads_its_own_includes(tmp_path):
    """Run by path from another folder, the deck reads the include files beside it: a copy
    whose params.in has another default for D (2: bound 2/sqrt(6*72*2)) checks dt with it."""
    folder = tmp_path / "copy"
    shutil.copytree(DECK.parent, folder, ignore=shutil.ignore_patterns("bench", "sweeps"))
    params = folder / "params.in"
    text = params.read_text()
    assert "variable D             index 1.0 " in text
    params.write_text(text.replace("variable D             index 1.0 ",
                                   "variable D             index 2.0 "))
    p = soil_deck({"size": "small", "D": "abc"}, deck=folder / DECK.name, cwd=tmp_path)
    assert error_lines(p.stdout) == [f"{ERR}D = abc: not a number"]
    p = soil_deck({"size": "small", "dt": 5}, deck=folder / DECK.name, cwd=tmp_path)
    assert error_lines(p.stdout)[0].startswith(f"{ERR}dt = 5: beyond the velocity-Verlet "
                                               "stability bound 2/omega_max = 0.06804"), p.stdout


# ------------------------------------------------------------------ one list of variables

def _deck_lists():
    from ljbreak.deckvars import deck_variables
    text = DECK.read_text()
    call = text[text.index("ljbreak/deck soil_layer.in number"):].split("\n#")[0]
    numeric = call.replace("&\n", " ").split()[3:]
    if numeric[0] == "within":          # within LO HI: the magnitude window
        numeric = numeric[3:]
    return deck_variables(DECK), numeric


@pytest.mark.python_only
def test_the_number_check_names_deck_variables():
    """The deck's number check lists only its own variables, and every variable whose
    default is a number or a formula (outdir, stage and the like excepted) is in it."""
    variables, numeric = _deck_lists()
    assert set(numeric) <= set(variables), set(numeric) - set(variables)
    numbery = {n for n, v in variables.items()
               if v.default.startswith("$(") or v.default.replace(".", "", 1).replace("e-", "").isdigit()}
    assert numbery - {"scale"} <= set(numeric), numbery - set(numeric)
    assert "scale" in numeric
    assert "numpid" not in variables


@pytest.mark.python_only
def test_deck_variables_and_deck_files_follow_the_same_includes(tmp_path):
    """One include rule for both readers: a plain name, ``${deck}/NAME`` beside the including
    file, and an include in an if branch are followed (each file once, in include order); a
    name made of another variable, or a file that does not exist, is not."""
    from ljbreak.deckvars import deck_files, deck_variables
    (tmp_path / "sub").mkdir()
    files = {
        "main.in": "variable a index 1   # the first\ninclude sub/one.in\n"
                   'if "${a} == 1" then "include ${deck}/two.in"\n'
                   "include ${outdir}/none.in\ninclude ${name}.in\ninclude sub/one.in\n",
        "sub/one.in": "variable b index 2\ninclude ${deck}/three.in\n",
        "sub/three.in": "variable c index 3\n",
        "two.in": "variable d index 4\nvariable a index 9\n",
        "x.in": "variable e index 5\n",       # only as ${name}.in: never read
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    variables = deck_variables(tmp_path / "main.in")
    assert {n: v.default for n, v in variables.items()} == {"a": "1", "b": "2", "c": "3", "d": "4"}
    assert variables["a"].description == "the first"
    assert deck_files(tmp_path / "main.in") == [
        (tmp_path / name).resolve() for name in ("main.in", "sub/one.in", "sub/three.in", "two.in")]


@pytest.mark.python_only
def test_the_docs_table_names_the_decks_variables():
    """docs/soil_layer.md's parameter table and the deck's params.in list the same names."""
    import re
    variables, _ = _deck_lists()
    doc = (DECK.parents[1] / "docs" / "soil_layer.md").read_text()
    table = doc.split("## Parameters\n")[1].split("\n## ")[0]
    named = {n for row in table.splitlines() if row.startswith("| `")
             for n in re.findall(r"`(\w+)`", row.split("|")[1])}
    assert named == set(variables), (named ^ set(variables))


@pytest.mark.flavor("current", reason="it loads plugins from LAMMPS_PLUGIN_PATH only")
def test_a_lammps_without_the_plugin_path_is_told(tmp_path):
    """The PyPI wheel loads lj/break only from LAMMPS_PLUGIN_PATH: with it empty or
    pointing elsewhere, the deck says so (not "Unknown command" or "Unrecognized pair style")."""
    for path in ("", str(tmp_path)):
        rc, output = run_deck(tmp_path / f"p{len(path)}", env={"LAMMPS_PLUGIN_PATH": path},
                              stage="check")
        assert rc == 1
        assert error_lines(output) == [
            f"{ERR}lj/break is not loaded: this LAMMPS found no ljbreakplugin.so (pip install "
            "the ljbreak package beside this LAMMPS, or set LAMMPS_PLUGIN_PATH to the folder of "
            "ljbreakplugin.so: README, Installing)"], output[-2000:]


def test_a_home_with_a_space_is_named_where_the_defaults_need_it(tmp_path):
    """outdir and cache default to folders in $LJBREAK_OUTPUT, else $HOME/ljbreak-output:
    a space there is refused by name when a default needs it, and harmless otherwise."""
    home = tmp_path / "my home"
    rc, output = run_deck(tmp_path / "a", env={"HOME": str(home), "LJBREAK_OUTPUT": ""},
                          outdir=None, stage="check")
    assert rc == 1
    assert error_lines(output) == [f"{ERR}outroot = {home}/ljbreak-output: holds a space; a path "
                                   "may hold letters, digits and /._-+@%=:~"], output[-2000:]
    rc, output = run_deck(tmp_path / "b", env={"HOME": str(home), "LJBREAK_OUTPUT": ""},
                          stage="check")
    assert rc == 0, output[-2000:]
