"""Bad input stops LAMMPS with an ``ERROR`` that names the command and the value.

Every case runs as its own ``lmp -in`` process (Debian's LAMMPS has no C++
exceptions: an error would end the pytest process). Each is the control deck
with one substitution; the control deck itself runs cleanly, so every error
comes from the substituted value. ``must`` lists the strings that the
``ERROR`` line itself has to contain (not LAMMPS's "Last command" echo).
"""

import re
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from ljbreak_testlib import run_deck
from ljbreak.dumpio import read_frames

# 2D triangular lattice, nearest-neighbour distance 1, periodic box 4 x 5.196;
# in 2D the z extent (1) is shorter than 2 b and must not matter.
DECK_2D = """units lj
dimension 2
{pre}
atom_style atomic
boundary p p p
lattice hex 1.1547005383792515
region box block 0 {nx} 0 {ny} -0.5 0.5
create_box {ntypes} box
create_atoms 1 box
mass * 1.0
pair_style {style}
pair_coeff {coeff}
{post}
compute pr all pair lj/break
thermo_style custom step pe c_pr[1] c_pr[2] c_pr[3] c_pr[4]
thermo_modify norm no format float %.17g
run 0
"""

# fcc with nearest-neighbour distance 1 (cube edge sqrt 2), 2x2x{nz} cells
DECK_3D = DECK_2D.replace("dimension 2", "dimension 3").replace(
    "lattice hex 1.1547005383792515", "lattice fcc 1.4142135623730951").replace(
    "-0.5 0.5", "0 {nz}")

CONTROL = dict(pre="", nx=4, ny=3, nz=2, ntypes=1, style="lj/break", coeff="1 1 1.0 1.0",
               post="")

CASES = [
    # pair_style: argument counts and keywords
    dict(id="style-cutoff-without-value", style="lj/break cutoff",
         must=["Pair style lj/break: ", "cutoff"]),
    dict(id="style-maxbond-without-value", style="lj/break cutoff 2.0 maxbond",
         must=["Pair style lj/break: ", "maxbond"]),
    dict(id="style-positional-cutoff", style="lj/break 2.5",
         must=["Pair style lj/break: ", "2.5"]),
    dict(id="style-unknown-keyword", style="lj/break maxbonds 8",
         must=["Pair style lj/break: ", "maxbonds", "expected cutoff, maxbond or form"]),
    dict(id="style-form-without-value", style="lj/break maxbond 8 form",
         must=["Pair style lj/break: ", "form needs a value"]),
    dict(id="style-cutoff-negative", style="lj/break cutoff -1.5",
         must=["Pair style lj/break: ", "-1.5"]),
    dict(id="style-maxbond-zero", style="lj/break maxbond 0",
         must=["Pair style lj/break: ", "maxbond 0"]),
    dict(id="style-form-zero", style="lj/break form 0",
         must=["Pair style lj/break: ", "form 0 must be a number in (0, 1]"]),
    dict(id="style-form-above-one", style="lj/break form 1.5",
         must=["Pair style lj/break: ", "form 1.5 must be a number in (0, 1]"]),
    dict(id="style-form-not-a-number", style="lj/break cutoff 2.0 form abc",
         must=["Pair style lj/break: ", "form abc must be a number in (0, 1]"]),
    # pair_coeff: argument counts and keywords
    dict(id="coeff-too-few", coeff="1 1 1.0", must=["pair_coeff", "3 arguments"]),
    dict(id="coeff-too-many", coeff="1 1 1.0 1.0 1.2 gamma 0.1 7",
         must=["pair_coeff", "8 arguments"]),
    dict(id="coeff-gamma-without-value", coeff="1 1 1.0 1.0 1.2 gamma",
         must=["pair_coeff", "gamma"]),
    dict(id="coeff-trailing-argument", coeff="1 1 1.0 1.0 gamma 0.1 0.2",
         must=["pair_coeff", "0.2"]),
    dict(id="coeff-unknown-keyword", coeff="1 1 1.0 1.0 1.2 damp 0.1",
         must=["pair_coeff", "damp"]),
    # the same mistake without b: the keyword sits where b may stand
    dict(id="coeff-unknown-keyword-in-place-of-b", coeff="1 1 1.0 1.0 damp 0.1",
         must=["pair_coeff", "damp"]),
    # pair_coeff: values
    dict(id="D-zero", coeff="1 1 0 1.0", must=["pair_coeff", "D = 0"]),
    dict(id="D-negative", coeff="1 1 -2.5 1.0", must=["pair_coeff", "D = -2.5"]),
    dict(id="a-zero", coeff="1 1 1.0 0.0", must=["pair_coeff", "a = 0.0"]),
    dict(id="a-negative", coeff="1 1 1.0 -1", must=["pair_coeff", "a = -1"]),
    dict(id="b-equal-a", coeff="1 1 1.0 1.0 1.0", must=["pair_coeff", "b = 1.0"]),
    dict(id="b-below-a", coeff="1 1 1.0 1.0 0.9 gamma 0.1", must=["pair_coeff", "b = 0.9"]),
    dict(id="gamma-negative", coeff="1 1 1.0 1.0 gamma -0.1",
         must=["pair_coeff", "gamma = -0.1"]),
    # found at the run
    dict(id="coeffs-missing", ntypes=2, must=["All pair coeffs are not set"]),
    dict(id="cutoff-shorter-than-b", style="lj/break cutoff 1.05",
         must=["cutoff 1.05", "b = 1.10868"]),
    # b of the 1-2 pair mixed (geometric) from b = 1.10868 and b = 1.4
    dict(id="cutoff-shorter-than-mixed-b", ntypes=2, style="lj/break cutoff 1.2",
         coeff="1 1 1.0 1.0\npair_coeff 2 2 1.0 1.0 1.4",
         must=["cutoff 1.2", "b = 1.24585", "types 1 2"]),
    dict(id="no-atom-ids", pre="atom_modify id no", must=["lj/break", "atom_modify id yes"]),
    dict(id="gamma-without-ghost-velocities", coeff="1 1 1.0 1.0 gamma 0.5",
         must=["gamma", "comm_modify vel yes"]),
    dict(id="periodic-x-shorter-than-2b", nx=2, must=["periodic box length 2", "in x",
                                                       "2 b = 2.21736"]),
    dict(id="periodic-y-shorter-than-2b", ny=1, must=["periodic box length 1.73205", "in y"]),
    dict(id="periodic-z-shorter-than-2b", deck="3d", nz=1,
         must=["periodic box length 1.41421", "in z", "2 b = 2.21736"]),
    dict(id="periodic-short-mixed-b", ntypes=2, nx=3,
         coeff="1 1 1.0 1.0\npair_coeff 2 2 1.0 1.0 1.6",
         must=["periodic box length 3", "in x", "2 b = 3.2"]),
    # longer than 2 b, but a partner's image (>= L - b away) would be within b + skin
    dict(id="periodic-image-in-neighbor-list", nx=3, post="neighbor 1.0 bin",
         must=["periodic box length 3", "in x", "b + neighbor cutoff = 3.21736", "skin"]),
]


def deck(**changes):
    """The control deck with ``changes`` substituted."""
    values = {**CONTROL, **changes}
    template = DECK_3D if values.pop("deck", "2d") == "3d" else DECK_2D
    return template.format(**values)


def error_lines(run):
    """The ``ERROR`` lines of a run's output."""
    return [line for line in run.output.splitlines() if line.startswith("ERROR")]


def assert_error(run, must):
    """Non-zero exit and an ``ERROR`` line that contains each of ``must``."""
    errors = error_lines(run)
    assert run.returncode != 0, f"exit 0; output:\n{run.output[-2000:]}"
    assert errors, f"no ERROR line; output:\n{run.output[-2000:]}"
    missing = [text for text in must if text not in errors[0]]
    assert not missing, f"{missing} not in {errors[0]!r}"
    return errors[0]


@pytest.mark.parametrize("dimension", ["2d", "3d"])
def test_control_deck_runs(tmp_path, dimension):
    """The unmodified decks run: the errors below come from the substitutions."""
    run = run_deck(tmp_path, deck(deck=dimension))
    assert run.returncode == 0, run.output[-2000:]
    assert not error_lines(run)
    row = run.thermo()[-1]
    # every atom bonded to its 6 (2D) or 12 (3D) neighbours
    natoms = 24 if dimension == "2d" else 96
    assert row["c_pr[1]"] == natoms * (6 if dimension == "2d" else 12) / 2


@pytest.fixture(scope="module")
def error_runs(request, tmp_path_factory):
    """Runs of the selected ``CASES``, two processes at a time (each is mostly start-up).

    Returns
    -------
    dict of str to LammpsRun
        By case id; only the cases whose test was selected.
    """
    wanted = {item.callspec.params["case"]["id"] for item in request.session.items
              if getattr(item, "originalname", None) == "test_bad_input_is_an_error"}

    def run(case):
        changes = {k: v for k, v in case.items() if k not in ("id", "must")}
        return run_deck(tmp_path_factory.mktemp(case["id"]), deck(**changes))

    cases = [case for case in CASES if case["id"] in wanted]
    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(zip((case["id"] for case in cases), pool.map(run, cases)))


@pytest.mark.parametrize("case", CASES, ids=lambda c: c["id"])
def test_bad_input_is_an_error(error_runs, case):
    """Non-zero exit; the ERROR line names the command and the value."""
    assert_error(error_runs[case["id"]], case["must"])


@pytest.mark.parametrize("nprocs", [1, 2])
def test_maxbond_exceeded_on_lattice(tmp_path, nprocs):
    """Capacity 2 on a lattice of 6 bonds per atom: stops with an atom ID."""
    run = run_deck(tmp_path, deck(style="lj/break maxbond 2"), nprocs=nprocs)
    line = assert_error(run, ["maxbond"])
    match = re.search(r"atom (\d+) has more than 2 bonds", line)
    assert match, line
    assert 1 <= int(match.group(1)) <= 24


def test_maxbond_names_the_atom(tmp_path):
    """Only atom 3 has three bonds (a T of five atoms): the error names it."""
    body = """units lj
atom_style atomic
boundary f f f
region box block -5 5 -5 5 -5 5
create_box 1 box
mass 1 1.0
create_atoms 1 single -2 0 0
create_atoms 1 single -1 0 0
create_atoms 1 single 0 0 0
create_atoms 1 single 1 0 0
create_atoms 1 single 0 1 0
pair_style lj/break maxbond 2
pair_coeff 1 1 1.0 1.0
run 0
"""
    line = assert_error(run_deck(tmp_path, body), ["maxbond", "atom 3 has more than 2 bonds"])
    assert "atom 3 " in line


# --- an error leaves the files written before it intact ---------------------

FIRST = DECK_2D.format(**CONTROL).replace("run 0\n", """dump snap all custom 1 snap.dump id type x y z
dump_modify snap format float %.17g
run 0
write_restart state.restart
{bad}
""")

SECOND = """read_restart state.restart
compute pr all pair lj/break
thermo_style custom step pe c_pr[1] c_pr[2] c_pr[3] c_pr[4]
thermo_modify norm no format float %.17g
run 0
write_dump all custom again.dump id type x y z modify format float %.17g
"""

FAILURES = {
    # error->all in the input parser
    "bad-pair-coeff": "pair_coeff 1 1 -1.0 1.0",
    # error->one (MPI_Abort) inside the run setup, with the dump still open
    "maxbond-at-run": "pair_style lj/break maxbond 2\npair_coeff 1 1 1.0 1.0\nrun 0",
}


def read_dump(path):
    """Snapshots of a ``dump custom`` text file (checked whole): list of (timestep, rows by id)."""
    snaps = []
    for frame in read_frames(path, item="ATOMS"):
        assert frame.data.shape == (frame.n, 5), f"snapshot at step {frame.step}"
        snaps.append((frame.step, frame.data[np.argsort(frame["id"])]))
    return snaps


@pytest.mark.parametrize("failure", FAILURES, ids=list(FAILURES))
def test_error_keeps_written_files(tmp_path, failure):
    first = run_deck(tmp_path, FIRST.format(bad=FAILURES[failure]), name="in.first")
    assert_error(first, ["pair_coeff" if failure == "bad-pair-coeff" else "maxbond"])
    before = first.thermo()[-1]
    assert before["c_pr[1]"] == 72.0  # 24 atoms x 6 bonds / 2

    snaps = read_dump(tmp_path / "snap.dump")
    assert [step for step, _ in snaps] == [0]
    rows = snaps[0][1]
    assert list(rows[:, 0]) == list(range(1, 25))

    # the restart file reads back: same atoms, same network, same energy
    second = run_deck(tmp_path, SECOND, name="in.second")
    assert second.returncode == 0, second.output[-2000:]
    after = second.thermo()[-1]
    for key in ("PotEng", "c_pr[1]", "c_pr[2]", "c_pr[4]"):
        assert after[key] == before[key], key
    again = read_dump(tmp_path / "again.dump")[0][1]
    assert np.array_equal(again, rows)
