"""studies/regime_table.py on seeded synthetic ensembles whose boundary is known.

Each synthetic packing k cracks exactly below its own bond energy D_k = D50 exp(0.2 z_k)
(z_k standard normal, seeded), so the true D50 of the ensemble is the median of the D_k, an
oracle rule that knows each D_k is right on every run, and a rule that ignores D can do no
better than chance.
"""

import numpy as np
import pytest

from ljbreak_benchlib import study_module

regime_table = study_module("regime_table")
analyse, flag, markdown = regime_table.analyse, regime_table.flag, regime_table.markdown

python_only = pytest.mark.python_only
D_GRID = np.geomspace(0.1, 2.0, 12)
H = 10.0


@pytest.fixture(autouse=True)
def fewer_resamples(monkeypatch):
    """200 bootstrap resamples, not 1000: intervals a little noisier, the test 5x faster."""
    monkeypatch.setattr(regime_table, "RESAMPLES", 200)


def ensemble(d50=(0.4, 0.9), packings=20, seed=3):
    """(runs, predictions) for two gaps whose true D50 are ``d50``; the crack is 3 H/8 long
    where the packing cracks (so it counts at the declared H/4, not at H/2) and one bond
    where it does not; every packing breaks through below D_k / 2."""
    rng = np.random.default_rng(seed)
    runs, preds = [], []
    for k in range(packings):
        z = rng.standard_normal()
        for gap, centre in zip((12, 24), d50):
            dk = centre * np.exp(0.2 * z)
            preds.append(dict(seed=str(k), gap=gap, gap_over_H=str(gap / H), D_static=str(dk),
                              D_dynamic=str(1e-3), D_static_self=str(dk), D_dynamic_self=str(1e-3),
                              D_tearoff=str(dk / 2)))
            for D in D_GRID:
                cracked, through = D < dk, D < dk / 2
                runs.append(dict(seed=str(k), gap=gap, D=str(D), layer_thickness=str(H), status="ok",
                                 crack_outcome="broke-through" if through else
                                 ("cracked" if cracked else "intact"),
                                 broken_soil="5" if cracked else "1",
                                 longest_crack=str(0.375 * H if cracked else 1.0),
                                 longest_crack_formed=str(0.375 * H if cracked else 0.0),
                                 # the weaker packings crack sooner: by t = 40 only below dk / 2
                                 first_crack_time=(str(30 if D < dk / 2 else 60) if cracked else ""),
                                 work_gravity="1", elastic_change="1", kinetic_end="1",
                                 released_after_removal="1", fracture_work="1"))
    return runs, preds


@python_only
def test_d50_recovered_within_its_interval():
    runs, preds = ensemble()
    res = analyse(runs, preds)
    truth = {12: np.median([float(p["D_static"]) for p in preds if p["gap"] == 12]),
             24: np.median([float(p["D_static"]) for p in preds if p["gap"] == 24])}
    for gap, g in res["gaps"].items():
        v = g["D50 cracked"]
        assert v["low"] <= truth[gap] <= v["high"], (gap, v, truth[gap])
        # the grid's spacing (factor 1.31) bounds how well 20 packings can place it
        assert v["estimate"] == pytest.approx(truth[gap], rel=0.15)
        assert g["predicted D50 static bending"] == pytest.approx(truth[gap])
    assert res["runs"] == len(runs) and res["packings"] == 20


@python_only
def test_oracle_rule_perfect_and_blind_rule_at_chance():
    runs, preds = ensemble()
    res = analyse(runs, preds)
    oracle = res["rules"]["static bending → cracked"]
    assert oracle["balanced_accuracy"]["estimate"] == 1.0 and oracle["mcc"]["estimate"] == 1.0
    blind = res["rules"]["dynamic bending → cracked"]             # D < 1e-3: never cracked
    assert blind["balanced_accuracy"]["estimate"] == 0.5 and blind["mcc"]["estimate"] == 0.0
    assert res["rules"]["tear-off → broke-through"]["mcc"]["estimate"] == 1.0
    majority = res["baselines"]["cracked"]["always the majority"]
    assert majority["balanced_accuracy"]["estimate"] == 0.5
    # the oracle gets right every run that the best baseline gets wrong, never the reverse
    (only_rule, only_base, p), = [v for k, v in res["mcnemar"].items()
                                  if k.startswith("static bending vs") and "cross-validated" not in k]
    assert only_base == 0 and only_rule > 0 and p < 0.05


@python_only
def test_threshold_and_formed_network_move_d50():
    runs, preds = ensemble()
    res = analyse(runs, preds)
    g = res["gaps"][12]
    # any broken bond: every run is "cracked" (no boundary); H/4 the declared one; at H/2 the
    # 3H/8 cracks no longer count, only the runs that broke through (below D_k / 2)
    assert g["D50 threshold 0"] is None
    assert g["D50 threshold 0.25"] == pytest.approx(g["D50 cracked"]["estimate"])
    assert g["D50 threshold 0.5"] == pytest.approx(g["D50 broke-through"]["estimate"])
    assert g["D50 threshold 0.125 formed"] == pytest.approx(g["D50 threshold 0.125"])
    assert g["D50 by t 70"] == pytest.approx(g["D50 cracked"]["estimate"])
    assert g["D50 by t 40"] < 0.7 * g["D50 by t 70"]
    assert "| 12 |" in markdown(res)


@python_only
def test_flag_reads_the_columns():
    row = dict(crack_outcome="cracked", broken_soil="2", longest_crack="2.0", longest_crack_formed="1.0",
               layer_thickness="10")
    assert flag(row, "cracked") and not flag(row, "broke-through")
    assert flag(row, "cracked", threshold=0.2) and not flag(row, "cracked", threshold=0.25)
    assert not flag(row, "cracked", threshold=0.125, formed=True)
    assert flag(row, "cracked", threshold=0)


@python_only
def test_paired_ratio_and_scaled_d50_recover_known_factors():
    runs, _ = ensemble(d50=(0.4, 0.9))
    sudden = [r for r in runs if r["gap"] == 12]
    # the same packings with every threshold 0.6 times as high: a D50 ratio of 1/0.6... built
    # by scaling the D of each run instead (cracked iff D / 0.6 < D_k)
    quasi = [{**r, "D": str(float(r["D"]) * 0.6)} for r in sudden]
    ratio = regime_table.paired_ratio(quasi, sudden)
    assert ratio["estimate"] == pytest.approx(0.6, rel=1e-9)
    assert ratio["low"] <= 0.6 <= ratio["high"]
    # a coarser grain with D ~ a^2: the same D50 in units of a^2
    coarse = [{**r, "D": str(float(r["D"]) * 4), "a": "2"} for r in sudden]
    fine = [{**r, "a": "1"} for r in sudden]
    size = regime_table.scaled_d50(coarse + fine)
    assert size[2.0]["estimate"] == pytest.approx(size[1.0]["estimate"], rel=1e-9)
    assert size[2.0]["H_over_a"] == pytest.approx(H / 2)


@python_only
def test_t_end_dependence_counts_the_labels_a_longer_run_changes():
    """Continued to t_end = 110, the gap-24 packings crack up to 1.5 D_k instead of D_k: the
    changed labels are exactly those runs, D50 at 110 moves by 1.5, gap 12 moves not at all,
    and a first break that moved before t = 70 is counted as a diverged trajectory."""
    short, preds = ensemble()
    dk = {(p["seed"], p["gap"]): float(p["D_static"]) for p in preds}
    for r in short:
        r.update(t_last="70", first_break_time="25" if r["crack_outcome"] != "intact" else "")
    long = []
    for r in short[:]:
        lg = {**r, "t_last": "110"}
        k, gap, D = r["seed"], r["gap"], float(r["D"])
        if gap == 24 and dk[k, gap] <= D < 1.5 * dk[k, gap]:
            lg.update(crack_outcome="cracked", longest_crack=str(0.375 * H), first_crack_time="90",
                      first_break_time="80")
        long.append(lg)
    long[0]["first_break_time"] = "26"          # gap 12, the weakest run of packing 0: it broke at 25
    dep = regime_table.t_end_dependence(short, long)
    late = sum(r["gap"] == 24 and dk[r["seed"], 24] <= float(r["D"]) < 1.5 * dk[r["seed"], 24] for r in short)
    assert late > 0
    assert dep[24]["cracked: labels changed"] == late
    assert dep[12]["cracked: labels changed"] == 0
    assert dep[24]["broke-through: labels changed"] == 0
    assert (dep[12]["diverged"], dep[24]["diverged"]) == (1, 0)
    for gap, factor in ((12, 1.0), (24, 1.5)):
        truth = factor * np.median([dk[p["seed"], gap] for p in preds if p["gap"] == gap])
        v = dep[gap]["D50 cracked at t_end 110"]
        assert v["low"] <= truth <= v["high"] and v["high"] / v["low"] < 1.6, (gap, v, truth)
    assert dep[24]["D50 cracked at t_end 70"]["high"] < dep[24]["D50 cracked at t_end 110"]["estimate"]
    # read by t = 70 the long runs' cracks are the short runs' (the late ones come at 90)
    assert dep[24]["D50 by t 70"] < dep[24]["D50 by t 110"]
    table = regime_table.t_end_markdown(dep)
    assert "| 24 | 240 | 110 |" in table
    # read only up to the runs' own t_end: no column for t = 150 or 200 in a table that ends at 110
    assert "cracked by t = 110 |" in table and "t = 150" not in table and "D50 by t 150" not in dep[24]


@python_only
def test_auto_dependence_lists_each_label_the_automatic_end_changes():
    """The reference (t_end 300) cracks gap-24 packings up to 1.2 D_k; the automatic end reads
    the same, except two runs that ended at rest early and stayed intact: exactly those are
    listed, with their ends; the t_end-70 runs (cracked only below D_k) differ wherever the
    reference cracked late; D50 of each outcome is the reference's within its interval."""
    fixed, preds = ensemble()
    dk = {(p["seed"], p["gap"]): float(p["D_static"]) for p in preds}
    reference, auto = [], []
    for r in fixed:
        r.update(t_last="70", ended_by="t_end", wall_time="2", broken_bonds="3")
        late = r["gap"] == 24 and dk[r["seed"], 24] <= float(r["D"]) < 1.2 * dk[r["seed"], 24]
        ref = {**r, "t_last": "300", "wall_time": "10"}
        if late:
            ref.update(crack_outcome="cracked")
        reference.append(ref)
        fallen = ref["crack_outcome"] == "broke-through"
        auto.append({**ref, "ended_by": "fallen" if fallen else "rest", "t_last": "90" if fallen else "150",
                     "wall_time": "4"})
    missed = [a for a, r in zip(auto, fixed) if r["gap"] == 24 and a["crack_outcome"] != r["crack_outcome"]][:2]
    for a in missed:
        a.update(crack_outcome="intact", t_last="120", broken_bonds="1")
    dep = regime_table.auto_dependence(auto, reference, fixed)
    assert len(missed) == 2
    assert [(d["seed"], d["D"]) for d in dep[24]["differences"]] == [(a["seed"], float(a["D"])) for a in missed]
    assert all(d["auto"] == "intact" and d["reference"] == "cracked" and d["t_auto"] == 120
               for d in dep[24]["differences"])
    assert dep[12]["differences"] == []
    late = sum(r["gap"] == 24 and dk[r["seed"], 24] <= float(r["D"]) < 1.2 * dk[r["seed"], 24] for r in fixed)
    assert dep[24]["fixed"]["differences"] == late > 2 and dep[12]["fixed"]["differences"] == 0
    n = len(D_GRID) * 20
    assert dep[24]["runs"] == n and dep[24]["wall_auto"] == 4 * n and dep[24]["wall_reference"] == 10 * n
    ends = dep[12]["ended_by"]
    assert sum(e["runs"] for e in ends.values()) == n and ends["rest"]["t_max"] == 150
    assert dep[24]["later_than_reference"] == 0 and dep[24]["t_reference"] == 300
    truth = 1.2 * np.median([dk[p["seed"], 24] for p in preds if p["gap"] == 24])
    v = dep[24]["D50 cracked, reference"]
    assert v["low"] <= truth <= v["high"], (v, truth)
    table = regime_table.auto_markdown(dep)
    assert f"| 24 | {n} | " in table and "| 24 | " + missed[0]["seed"] + " | " in table


@python_only
def test_cross_validated_fits_score_high_on_a_boundary_in_d_and_gap_and_chance_without_one():
    """The synthetic packings crack below D_k, centred 0.4 at gap 12 and 0.9 at gap 24: the
    fits that know D and gap, each scored on packings it never saw, get nearly all runs
    right; on labels shuffled across the runs they score about 1/2."""
    runs, preds = ensemble()
    res = analyse(runs, preds)
    for name in ("logistic in ln D, ln gap", "threshold on D/gap^k"):
        s = res["cross_validated"]["cracked"][name]
        assert s["balanced_accuracy"]["estimate"] > 0.85, (name, s)
    # the boundary moves with the gap (0.9/0.4 = 2^k, k = 1.17; on a D grid a range of k
    # separates as well, and the fit takes the smallest)
    assert res["cross_validated"]["cracked"]["threshold on D/gap^k"]["fit"]["k"] > 0.5
    assert "vs cross-validated logistic (cracked)" in " ".join(res["mcnemar"])
    rng = np.random.default_rng(7)
    outcomes = [r["crack_outcome"] for r in runs]
    rng.shuffle(outcomes)
    shuffled = [{**r, "crack_outcome": o} for r, o in zip(runs, outcomes)]
    fits = regime_table.cross_validated(shuffled, "cracked")
    scored = regime_table.cross_validated_scores(shuffled, "cracked", fits)
    for name, s in scored.items():
        assert 0.4 < s["balanced_accuracy"]["estimate"] < 0.6, (name, s)


@python_only
def test_size_exponent_recovers_a_known_power():
    """Grains a = 0.5, 1, 2 with D50/a^2 = c (H/a)^p built in: p recovered within its
    interval for p = 1/2 (an energy criterion) and p = 0 (a strength one), and the two told
    apart."""
    base = [r for r in ensemble(d50=(0.4, 0.9))[0] if r["gap"] == 12]
    for p in (0.5, 0.0):
        rows = []
        for a in (0.5, 1.0, 2.0):
            # cracked iff D / a^2 < D_k (H/a)^p / H^p: scale each run's D instead
            factor = a ** 2 * (1 / a) ** p
            rows += [{**r, "D": str(float(r["D"]) * factor), "a": str(a), "seed": f"{a}-{r['seed']}"}
                     for r in base]
        v = regime_table.size_exponent(rows)
        assert v["estimate"] == pytest.approx(p, abs=1e-9)
        assert v["low"] <= p <= v["high"] and v["high"] - v["low"] < 0.4, v


@python_only
def test_local_size_slopes_and_a_threshold_in_grains():
    """A bent curve, p = 1/2 from a = 2 to 1 and 0 from 1 to 0.5 (H/a rising): the local
    slopes are those, the overall one between; a crack 3 a long counts at 2.6 grains whatever
    H, at H/4 only where 3 a >= H/4."""
    base = [r for r in ensemble(d50=(0.4, 0.9))[0] if r["gap"] == 12]
    rows = []
    for a, lift in ((2.0, 1.0), (1.0, 2 ** 0.5), (0.5, 2 ** 0.5)):
        rows += [{**r, "D": str(float(r["D"]) * a ** 2 * lift), "a": str(a), "seed": f"{a}-{r['seed']}",
                  "layer_thickness": str(H)} for r in base]
    slopes = regime_table.size_exponent(rows, local=True)        # H/a = 5, 10, 20
    assert [v["estimate"] for v in slopes] == pytest.approx([0.5, 0.0], abs=1e-9)
    assert 0.0 < regime_table.size_exponent(rows)["estimate"] < 0.5
    row = dict(crack_outcome="intact", longest_crack="3", a="1", layer_thickness="20")
    assert flag(row, "cracked", grains=2.6) and not flag(row, "cracked", threshold=0.25)
    assert not flag({**row, "a": "2"}, "cracked", grains=2.6)
    assert flag({**row, "crack_outcome": "broke-through", "longest_crack": "0"}, "cracked", grains=2.6)


@python_only
def test_in_sample_reference_between_the_baselines_and_the_oracle():
    """D < the gap's own measured D50 beats a threshold on D that ignores the gap, and stays
    below the oracle that knows each packing's D_k (the packings' spread is what it lacks)."""
    runs, preds = ensemble(d50=(0.4, 0.9))
    res = analyse(runs, preds)
    reference = res["in_sample_reference"]["cracked"]["balanced_accuracy"]["estimate"]
    on_d = [v for k, v in res["baselines"]["cracked"].items() if k.startswith("threshold on D")][0]
    assert on_d["balanced_accuracy"]["estimate"] < reference < 1.0
    assert res["rules"]["static bending → cracked"]["balanced_accuracy"]["estimate"] == 1.0
    assert "reference, in sample (cracked)" in markdown(res)


@python_only
def test_typed_rows_read_numbers_as_numbers(tmp_path):
    """ljbreak.table.read_typed_rows: integers as int, decimals as float, empty as None,
    text as text, so a study compares gap == 18 instead of int(float(r["gap"]))."""
    from ljbreak.table import read_typed_rows
    path = tmp_path / "t.csv"
    path.write_text("seed,gap,D,first_crack_time,status,plugin_version\n1001,18,0.15,,ok,0.1.0 (git 1)\n")
    row, = read_typed_rows(path)
    assert row["seed"] == 1001 and isinstance(row["seed"], int) and row["gap"] == 18
    assert row["D"] == 0.15 and row["first_crack_time"] is None
    assert row["status"] == "ok" and row["plugin_version"] == "0.1.0 (git 1)"
    plain, = read_typed_rows(path, upgrade=False)
    assert plain == row


@python_only
def test_ramp_amplification_limits_and_the_ramp_d50_fixed_point():
    daf = regime_table.ramp_amplification
    assert daf(0) == 2.0 and daf(1e-9) == pytest.approx(2.0)
    # a ramp of whole periods leaves the oscillator at rest: no overshoot
    assert daf(1.0) == pytest.approx(1.0, abs=1e-12) and daf(3.0) == pytest.approx(1.0, abs=1e-12)
    assert 1.0 < daf(0.5) < 2.0 and daf(100.5) == pytest.approx(1.0, abs=0.01)

    def period(D):
        return regime_table.bending_period(D, 18, 10.39)
    for T in (1.0, 20.0, 60.0, 200.0):
        D = regime_table.ramp_d50(lambda d, T=T: T * 0.176 / d / 2, 0.182, period)
        assert D == pytest.approx(0.182 * daf(T * 0.176 / D / 2 / period(D)), rel=1e-6)
    # the deck's T1 (inputs/checks.in) at D = 1, gap 18, 12 rows
    assert period(1.0) == pytest.approx(5.44 * 18 ** 2 / 10.39 / np.sqrt(72))


@python_only
def test_beam_model_scales_with_g_span_and_thickness():
    m = regime_table.BEAM_MODEL
    at_reference = regime_table.beam_d50(m["gap"], m["H"], m["g"])
    assert at_reference == pytest.approx(m["sudden"] * m["d50_quasistatic"])
    assert regime_table.beam_d50(m["gap"], m["H"], 2 * m["g"]) == pytest.approx(2 * at_reference)
    span = (30 + 2 * m["clamp"] * m["H"]) / (m["gap"] + 2 * m["clamp"] * m["H"])
    assert regime_table.beam_d50(30, m["H"], m["g"]) == pytest.approx(at_reference * span ** 2)
    # the thickness: through the span's clamp offset and as H^-(1 - size)
    H = 2 * m["H"]
    span = (m["gap"] + 2 * m["clamp"] * H) / (m["gap"] + 2 * m["clamp"] * m["H"])
    for p in (0.0, 0.5):
        assert regime_table.beam_d50(m["gap"], H, m["g"], size=p) == pytest.approx(
            at_reference * span ** 2 * 0.5 ** (1 - p))


@python_only
def test_empirical_d50_recovers_a_known_power_law_boundary():
    """Packings crack below D_k(gap) = 0.02 gap^1.5 exp(0.1 z_k): both fits place D50 near
    0.02 gap^1.5 at a gap they were not fitted on."""
    rng = np.random.default_rng(7)
    runs = []
    for k in range(20):
        z = rng.standard_normal()
        for gap in (12, 18, 24, 36):
            dk = 0.02 * gap ** 1.5 * np.exp(0.1 * z)
            runs += [dict(seed=str(k), gap=gap, D=str(D), layer_thickness=str(H), status="ok",
                          crack_outcome="cracked" if D < dk else "intact")
                     for D in np.geomspace(0.2, 8, 16)]
    fits = regime_table.empirical_d50(runs, "cracked", [15, 30])
    for name, at in fits.items():
        for gap, D in at.items():
            assert D == pytest.approx(0.02 * gap ** 1.5, rel=0.12), (name, gap)


def _heldout_runs(truth_column, rng):
    """Synthetic held-out runs on the committed scenes and D grids whose packings crack below
    the D50 of ``truth_column`` of the committed predictions, times exp(0.2 z_k)."""
    ensemble_study = study_module("ensemble")
    preds = {p["scene"]: p for p in ensemble_study.read_typed_rows(
        ensemble_study.DATA / "regime_heldout_predictions.csv", upgrade=False)}
    z = rng.standard_normal(10)
    runs = []
    for scene, p in preds.items():
        for k in range(10):
            dk = float(p[truth_column]) * np.exp(0.2 * z[k])
            runs += [dict(sweep=scene, seed=str(k), D=str(D), gap=p["gap"], status="ok",
                          crack_outcome="cracked" if D < dk else "intact")
                     for D in np.geomspace(0.1, 2.0, 30)]
    return runs


@python_only
@pytest.mark.parametrize("truth, clears", [("D50_model", True), ("D50_logistic_ensemble", False)])
def test_heldout_scoring_finds_the_competitor_that_knows_the_truth(tmp_path, monkeypatch, truth, clears):
    ensemble_study = study_module("ensemble")
    table = tmp_path / "regime_heldout.csv"
    ensemble_study.write_csv(table, _heldout_runs(truth, np.random.default_rng(5)), ensemble_study.RUN_COLUMNS)
    monkeypatch.setitem(ensemble_study.STUDY_FILES, "run-heldout", ([], table))
    monkeypatch.setattr(ensemble_study.regime_table, "RESAMPLES", 40)   # estimates exact, intervals rough
    res = {}
    ensemble_study.heldout_study(res)
    study = res["held-out"]
    assert study["clears the bar"] is clears
    best = max(study["scores"], key=lambda c: study["scores"][c]["balanced_accuracy"]["estimate"])
    assert study["scores"][truth]["balanced_accuracy"]["estimate"] == study["scores"][best]["balanced_accuracy"]["estimate"]
    assert study["places the boundary"] == (4 if clears else sum(
        s["inside"]["D50_model"] for s in study["scenes"].values()))
