"""``ljbreak calibrate`` (ljbreak.calibrate): bad input refused by name, the units' identities,
the sweep file it writes, and the round trip through the virtual tension test."""

import csv
import math
import statistics

import pytest

from ljbreak import calibrate as cal
from ljbreak.cli import main
from ljbreak.errors import LJBreakInputError
from ljbreak.plan import build_runs, load_spec_file
from ljbreak_benchlib import REPO

LAB = REPO / "docs" / "data" / "lab_summary.csv"
RUNS = REPO / "docs" / "data" / "lab_runs.csv"
LAB_3D = REPO / "docs" / "data" / "lab3d_summary.csv"
RUNS_3D = REPO / "docs" / "data" / "lab3d_runs.csv"
SCENE = ["--density", "1800 kg/m3", "--a", "0.5 m", "--H", "5 m", "--gap", "8 m"]


def lab(dimension=2):
    return cal.Lab.read(LAB_3D if dimension == 3 else LAB)


def scene(**kw):
    args = dict(density=1800.0, a=0.5, targets={"sigma_t": 3e4}, gravity=9.81, H=5.0, gap=8.0, lab=lab())
    args.update(kw)
    return cal.calibrate(**args)


@pytest.mark.python_only
@pytest.mark.parametrize("text, kind, message", [
    ("30", "stress", "units missing"),
    ("30 psi", "stress", "unknown unit 'psi'"),
    ("-1800 kg/m3", "density", "must be > 0"),
    ("0 kPa", "stress", "must be > 0"),
    ("abc", "length", "not a number with a unit"),
])
def test_bad_quantities_are_named(text, kind, message):
    with pytest.raises(LJBreakInputError, match=message) as err:
        cal.quantity(text, kind, "--x")
    assert f"--x = {text!r}" in str(err.value)


@pytest.mark.python_only
def test_cli_refuses_by_name(tmp_path, capsys):
    out = tmp_path / "c.toml"
    assert main(["calibrate", str(out), *SCENE, "--sigma-t", "0 kPa", "--lab", str(LAB)]) == 2
    assert "--sigma-t = '0 kPa': must be > 0" in capsys.readouterr().err
    assert main(["calibrate", str(out), *SCENE[:2], "--a", "0.5", *SCENE[4:], "--sigma-t", "30 kPa",
                 "--lab", str(LAB)]) == 2
    assert "--a = '0.5': units missing" in capsys.readouterr().err
    assert main(["calibrate", str(out), "--density", "-1800 kg/m3", *SCENE[2:], "--sigma-t", "30 kPa",
                 "--lab", str(LAB)]) == 2
    assert "--density = '-1800 kg/m3': must be > 0" in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.python_only
def test_unreachable_ratio_refused_unless_one_is_matched():
    L = lab()
    ratio = L.values["E"][0] / L.values["sigma_t"][0]
    # E/sigma_t 30 times the model's: no D and a reach it
    with pytest.raises(LJBreakInputError, match=r"E/sigma_t = .* unreachable.*--match sigma_t"):
        scene(targets={"sigma_t": 3e4, "E": 30 * ratio * 3e4})
    c = scene(targets={"sigma_t": 3e4, "E": 30 * ratio * 3e4}, match="sigma_t")
    (name, asked, model, text), = c.mismatches
    # asked in plane strain, E/(1 - nu^2); the model's E at the matched sigma_t is its ratio's
    assert name == "E" and model / asked == pytest.approx((1 - c_nu(L) ** 2) / 30, rel=1e-9)
    assert f"x{model / asked:.3g}" in text
    # a ratio within the lab's interval: both matched, no error
    assert scene(targets={"sigma_t": 3e4, "ucs": 3e4 * L.values["ucs"][0] / L.values["sigma_t"][0]}).matched == "sigma_t"


def c_nu(L):
    """The soil's Poisson's ratio calibrate assumes when none is given."""
    nu = L.values["nu"][0]
    return nu / (1 + nu)


@pytest.mark.python_only
def test_scene_limits_named():
    with pytest.raises(LJBreakInputError, match="H = 1 m is 2 rows"):
        scene(H=1.0)
    with pytest.raises(LJBreakInputError, match="more than max_particles"):
        scene(a=0.005)
    with pytest.raises(LJBreakInputError, match="gap = 8 m: must be narrower"):
        scene(W=8.5)
    with pytest.raises(LJBreakInputError, match="poisson = 0.6"):
        scene(poisson=0.6)


@pytest.mark.python_only
@pytest.mark.parametrize("dimension", [2, 3])
@pytest.mark.parametrize("D, a_lj, m", [(1.0, 1.0, 1.0), (2.0, 0.5, 3.0)])
def test_units_keep_the_dimensionless_groups(D, a_lj, m, dimension):
    """Whatever LJ system: the matched stress, the density, the weight over the strength
    (rho g H / sigma_t, H as stacked) and the rows are the soil's, by dimensional analysis
    alone; the packing's density and row height are the lab's measured ones."""
    L = lab(dimension)
    c = scene(D=D, a_lj=a_lj, m=m, lab=L)
    d, u = c.deck, c.units
    assert d.get("dimension", 2) == dimension
    strength = L.values["sigma_t"][0] * d["D"] / d["a"] ** dimension
    assert strength * u["stress"] == pytest.approx(3e4, rel=1e-12)
    per_row = 1.0 if dimension == 2 else 2 / math.sqrt(3)          # the deck's count per a^(d-1)
    row = L.values["height"][0] / 12 * d["a"]                        # the lab's 12 rows, as stacked
    rho_lj = d["m"] * per_row / d["a"] ** (dimension - 1) / row
    assert rho_lj * u["mass"] / u["length"] ** dimension == pytest.approx(1800, rel=1e-12)
    stacked = c.rows * row
    assert abs(stacked * u["length"] - 5.0) <= 0.5 * row * u["length"]
    assert rho_lj * d["g"] * stacked / strength == pytest.approx(1800 * 9.81 * stacked * u["length"] / 3e4,
                                                                 rel=1e-12)
    h = d["a"] * (math.sqrt(3) / 2 if dimension == 2 else math.sqrt(2 / 3))
    assert round(d["H"] / h) == c.rows                               # the deck makes those rows
    assert u["energy"] == pytest.approx(u["mass"] * u["length"] ** 2 / u["time"] ** 2, rel=1e-12)
    # t_end auto, at the latest ten free falls of 2.5 H (in metres) after the removal
    assert d["t_end"] == "auto"
    fall = (d["t_max"] - d["t_remove"]) / 10
    assert 0.5 * d["g"] * fall ** 2 * u["length"] == pytest.approx(2.5 * 5.0, rel=1e-9)
    assert d["dump_dt"] / d["thermo_dt"] == round(d["dump_dt"] / d["thermo_dt"]) >= 1
    fixed = scene(D=D, a_lj=a_lj, m=m, lab=L, duration=3.0).deck
    assert (fixed["t_end"] - fixed["t_remove"]) * u["time"] == pytest.approx(3.0, rel=1e-12)
    assert "t_max" not in fixed


@pytest.mark.python_only
def test_the_sweep_file_is_one(tmp_path, capsys):
    out = tmp_path / "c.toml"
    assert main(["calibrate", str(out), *SCENE, "--sigma-t", "30 kPa", "--E", "30 MPa", "--match",
                 "sigma_t", "--poisson", "0.3", "--lab", str(LAB)]) == 0
    printed = capsys.readouterr().out
    assert "cannot match: Young's modulus" in printed and "cannot match: Poisson's ratio" in printed
    (run,) = build_runs(fixed=load_spec_file(out)["set"])
    assert run.vars["extra_vars"] == "unit_length unit_time unit_mass unit_energy unit_stress"
    assert float(run.vars["unit_length"]) == 0.5
    from ljbreak.units import run_units
    assert run_units(run.vars)["length"] == 0.5


@pytest.mark.parametrize("dimension", [2, 3])
def test_round_trip_through_the_tension_test(tmp_path, dimension):
    """Calibrate at a non-unit LJ system (D = 2, a = 0.5, m = 3), stack specimens at the
    printed values (g, stack_factor, D_stack), run the virtual tension test, and convert
    back: E and sigma_t agree with the targets within the packing scatter (three standard
    errors of the lab's packings plus three of these). 2D: E in plane strain; 3D: E itself,
    stresses per area (D/a^3)."""
    from ljbreak.lab.specimen import specimen, tension_test
    L = lab(dimension)
    with open(RUNS_3D if dimension == 3 else RUNS, newline="") as f:
        ref = [r for r in csv.DictReader(f) if r["test"] == "tension" and float(r["D"]) == float(r["a"]) == 1]
    sigma_t = 2.5e5
    plane = 1 - c_nu(L) ** 2 if dimension == 2 else 1.0
    E = sigma_t * L.values["E"][0] / L.values["sigma_t"][0] * plane       # a reachable pair
    c = cal.calibrate(2000.0, 0.5, {"sigma_t": sigma_t, "E": E}, 9.81, 5.0, 8.0, lab=L, D=2.0, a_lj=0.5, m=3.0)
    d, u = c.deck, c.units
    results = []
    for seed in (1001, 1002, 1003):
        restart = specimen(tmp_path, seed, d["D"], d["a"], d["m"], dimension=dimension,
                           stage1=dict(g=d["g"], stack_factor=d["stack_factor"], D_stack=d["D_stack"]))
        results.append(tension_test(restart, tmp_path / f"t{seed}.log", d["D"], d["a"], d["m"]))
    per_lj = d["D"] / d["a"] ** dimension * u["stress"]            # Pa per unit of D/a^d
    for key, target in (("sigma_t", sigma_t), ("E", E / plane)):
        got = [r[key] * per_lj for r in results]
        lab_values = [float(r[key]) * per_lj for r in ref]
        scatter = 3 * math.hypot(statistics.stdev(lab_values) / math.sqrt(len(lab_values)),
                                 statistics.stdev(lab_values) / math.sqrt(len(got)))
        assert abs(statistics.mean(got) - target) < scatter, (key, statistics.mean(got), target, scatter)


@pytest.mark.python_only
def test_a_scene_outside_the_measured_stacking_is_noted():
    """The lab measured its constants at stacking loads m g a/D of 0.02-0.208 over 12 rows."""
    for sigma_t in (3e4, 9e4):
        c = scene(targets={"sigma_t": sigma_t}, a=0.41)
        load = c.deck["m"] * c.deck["g"] * c.deck["a"] / c.deck["D"]
        assert c.rows == 12
        assert bool(c.notes) == (load > cal.CHECKED_LOAD[2]), (load, c.notes)
    # 30 kPa is just beyond (0.21), 90 kPa inside (0.07)
    assert [bool(scene(targets={"sigma_t": s}, a=0.41).notes) for s in (3e4, 9e4)] == [True, False]
    assert scene(H=10.0, a=0.25).notes                         # 39 rows: not measured


@pytest.mark.python_only
def test_3d_uses_its_own_table_and_refuses_the_other(tmp_path, capsys):
    L = lab(3)
    assert L.dimension == 3 and lab().dimension == 2
    c = scene(lab=L, a=0.41, gap=4.0, W=12.0)
    side = round(c.deck["W"] / c.deck["a"])
    assert c.particles == round(side ** 2 * 2 / math.sqrt(3) * c.rows + 2 * side ** 2)
    # no plane strain in 3D: E is the soil's own
    r = L.values["E"][0] / L.values["sigma_t"][0]
    assert scene(lab=L, targets={"sigma_t": 3e4, "E": r * 3e4}).matched == "sigma_t"
    out = tmp_path / "c.toml"
    assert main(["calibrate", str(out), *SCENE, "--sigma-t", "30 kPa", "--dimension", "3", "--lab", str(LAB)]) == 2
    assert "a 2D table" in capsys.readouterr().err and not out.exists()
    assert main(["calibrate", str(out), *SCENE, "--sigma-t", "30 kPa", "--dimension", "3", "--W", "12 m",
                 "--poisson", "0.3"]) == 0
    printed = capsys.readouterr().out
    assert "mass and energy per metre" not in printed and " kg per particle" in printed
    assert "within it" in printed                                  # both of the model's nu
    (run,) = build_runs(fixed=load_spec_file(out)["set"])
    assert run.vars["dimension"] == "3" and run.vars["t_end"] == "auto"
