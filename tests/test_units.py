"""A run's calibration (ljbreak.units): carried as deck variables, it gives summary.json,
results.csv and the report SI values beside the LJ ones; a run without one is unchanged."""

from pathlib import Path

import pytest

from ljbreak.errors import LJBreakInputError
from ljbreak.plan import Run
from ljbreak.report import Runs, sections, to_markdown
from ljbreak.table import rows
from ljbreak.units import EXTRA_VARS, SI_COLUMNS, UNIT_VARS, run_units

UNITS = dict(unit_length="0.5", unit_time="0.1", unit_mass="300", unit_energy="7500", unit_stress="30000")
SUMMARY = dict(status="ok", final_sag=2.0, peak_sag=3.0, first_break_time=25.0, t_last=70.0,
               work_gravity=4.0, broken_bonds=3, lammps_version="x", plugin_version="y")


def si_of(summary, units):
    """What the SI cells must hold: each LJ value times its unit (by the column's own suffix)."""
    scale = {"m": float(units["unit_length"]), "s": float(units["unit_time"]),
             "J_per_m": float(units["unit_energy"])}
    return {c: summary[name] * scale[c[len(name) + 1:]] for c, (name, _) in SI_COLUMNS.items()
            if summary.get(name) is not None}


@pytest.mark.python_only
def test_run_units_all_or_none_and_positive():
    assert run_units({"D": "1"}) is None
    assert run_units(UNITS)["time"] == 0.1
    with pytest.raises(LJBreakInputError, match="incomplete: .* but not unit_stress"):
        run_units({k: v for k, v in UNITS.items() if k != "unit_stress"})
    with pytest.raises(LJBreakInputError, match="unit_mass = '-3'"):
        run_units(dict(UNITS, unit_mass="-3"))


@pytest.mark.python_only
def test_table_and_report_show_si_beside_lj():
    from ljbreak.units import si_values
    runs = [Run(dict(D=D, extra_vars=EXTRA_VARS, **UNITS), name) for D, name in (("1", "a"), ("2", "b"))]
    summary = dict(SUMMARY, si=si_values(SUMMARY, run_units(UNITS)))
    table = rows(runs, [summary, None])
    expected = si_of(SUMMARY, UNITS)
    for column, value in expected.items():
        assert float(table[0][column]) == pytest.approx(value, rel=1e-5)
    assert float(table[0]["final_sag_m"]) == pytest.approx(1.0, rel=1e-6)      # 2 a of 0.5 m
    assert all(table[1][c] == "" for c in SI_COLUMNS)                          # pending
    md = to_markdown(sections("/tmp", {"sweep": [], "runs": {}, "notes": []}, "t",
                              Runs(folder=Path("/tmp"), entries=[], rows=table)))
    header = next(line for line in md.splitlines() if line.startswith("| name"))
    assert "final_sag_m" in header and "first_break_time_s" in header and "unit_length" not in header
    assert "one LJ unit is length 0.5 m, time 0.1 s" in md


@pytest.mark.python_only
def test_3d_rows_have_3d_units():
    """A 3D run: energies in J (not per metre), the bowl's lengths in m, the units described
    as kg and J."""
    from ljbreak.units import SI_COLUMNS_3D, si_values
    summary = dict(SUMMARY, dimension=3, bowl_depth=1.5, bowl_width=8.0, crater_diameter=10.0, crater_aspect=0.15)
    summary["si"] = si_values(summary, run_units(UNITS), 3)
    runs = [Run(dict(D="1", dimension="3", extra_vars=EXTRA_VARS, **UNITS), "a")]
    (row,) = rows(runs, [summary])
    assert float(row["work_gravity_J"]) == pytest.approx(4.0 * 7500) and "work_gravity_J_per_m" not in row
    assert float(row["bowl_depth_m"]) == pytest.approx(0.75) and float(row["final_sag_m"]) == pytest.approx(1.0)
    assert set(SI_COLUMNS_3D) <= set(row)
    md = to_markdown(sections("/tmp", {"sweep": [], "runs": {}, "notes": []}, "t",
                              Runs(folder=Path("/tmp"), entries=[], rows=[row])))
    assert "mass 300 kg, energy 7500 J," in md
    header = next(line for line in md.splitlines() if line.startswith("| name"))
    assert "bowl_depth_m" in header


@pytest.mark.python_only
def test_no_calibration_no_si_columns():
    table = rows([Run(dict(D="1"), "a")], [SUMMARY])
    assert not set(SI_COLUMNS) & set(table[0])


def test_summary_of_a_calibrated_run(tmp_path):
    """A real (tiny) run through the deck with the calibration's variables: the deck lets them
    pass (extra_vars), summary.json has them in SI."""
    import json

    from ljbreak_sweeplib import tiny_run
    run_dir = tiny_run(tmp_path / "cal", extra_vars=EXTRA_VARS, **UNITS)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["units"] == {k.removeprefix("unit_"): float(v) for k, v in UNITS.items()}
    for column, value in si_of(summary, UNITS).items():
        assert summary["si"][column] == pytest.approx(value, rel=1e-12)
    assert set(UNIT_VARS) <= set(summary["params"])


@pytest.mark.python_only
def test_a_sweep_passes_only_the_variables_its_runs_declare():
    from ljbreak.deckvars import check_names
    from ljbreak.scenario import DECK
    with pytest.raises(LJBreakInputError, match="unknown deck variable 'unit_length'"):
        check_names(["D", "unit_length"], DECK)
    check_names(["D", "unit_length", "extra_vars"], DECK, declared=["unit_length"])
    with pytest.raises(LJBreakInputError, match="unknown deck variable 'unit_time'"):
        check_names(["unit_length", "unit_time"], DECK, declared=["unit_length"])
