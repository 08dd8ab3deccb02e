"""ljbreak.boundary on synthetic run tables whose answer is known by construction."""

import math

import numpy as np
import pytest

from ljbreak.boundary import (baseline_prediction, baselines, best_threshold, cluster_bootstrap, crossing_d50,
                              fit_logistic, fit_logistic_features, fit_power_threshold, fmt_interval,
                              leave_one_group_out, mcnemar, predict_logistic, scores)

pytestmark = pytest.mark.python_only


def synthetic(rng, D50, width, Ds, packings, spread=0.0):
    """Runs of ``packings`` packings at each D: cracked with P = 1/(1 + (D/D50_k)^(1/width)),
    where packing k's own D50_k is D50 e^(spread z_k) (its flaws: z_k standard normal)."""
    rows = []
    for seed in range(packings):
        own = D50 * math.exp(spread * rng.standard_normal())
        for D in Ds:
            p = 1 / (1 + (D / own) ** (1 / width))
            rows.append(dict(seed=seed, D=D, cracked=bool(rng.random() < p)))
    return rows


def test_logistic_fit_recovers_d50_and_width():
    rng = np.random.default_rng(1)
    rows = synthetic(rng, D50=0.5, width=0.3, Ds=np.geomspace(0.1, 2.5, 12), packings=2000)
    fit = fit_logistic([r["D"] for r in rows], [r["cracked"] for r in rows])
    assert not fit["separated"] and fit["sign"] == -1      # stronger bonds crack less
    assert fit["D50"] == pytest.approx(0.5, rel=0.03)
    assert fit["width"] == pytest.approx(0.3, rel=0.05)


def test_separated_outcomes_give_the_gap_not_a_divergent_fit():
    fit = fit_logistic([0.1, 0.2, 0.4, 0.8], [1, 1, 0, 0])
    assert fit == dict(D50=pytest.approx(math.sqrt(0.2 * 0.4)), width=0.0, sign=-1, separated=True)
    with pytest.raises(ValueError, match="all the same"):
        fit_logistic([0.1, 0.2], [1, 1])


def test_outcomes_overlapping_at_one_d_give_that_d():
    """Cracked below 0.5, intact above, both at 0.5: the likelihood's supremum is a step at
    0.5 (plain Newton diverges there); a few overlapping runs at the grid's edge do not
    cross 1/2 and give no D50 within the runs (crossing_d50 refuses it)."""
    D = [0.3, 0.3, 0.5, 0.5, 0.7, 0.7]
    fit = fit_logistic(D, [1, 1, 1, 0, 0, 0])
    assert fit["separated"] and fit["D50"] == pytest.approx(0.5) and fit["width"] == 0.0
    skewed = fit_logistic([0.2] * 10 + [0.3] * 10, [1] + [0] * 19)
    assert skewed["D50"] == pytest.approx(0.2)          # the step, not a P = 1/2 point
    with pytest.raises(ValueError, match="the fraction cracked never crosses 1/2"):
        crossing_d50([0.2] * 10 + [0.3] * 10, [1] + [0] * 19, what="cracked")


def test_nearly_separated_outcomes_converge():
    """Overlap at two D only, with one odd run each: a finite maximum that damped Newton
    reaches (its D50 between the two)."""
    D = [0.2] * 5 + [0.3] * 5 + [0.45] * 5 + [0.7] * 5
    y = [1] * 5 + [1, 1, 1, 1, 0] + [1, 0, 0, 0, 0] + [0] * 5
    fit = fit_logistic(D, y)
    assert not fit["separated"] and 0.3 < fit["D50"] < 0.45 and fit["sign"] == -1


def test_cluster_bootstrap_covers_the_true_d50():
    """95 % intervals over packings cover the true D50 in about 95 % of studies of 20
    packings x 8 D whose packings differ (spread 0.2 in ln D50); at least 85 % of 60."""
    rng = np.random.default_rng(7)

    def d50(rows):
        return fit_logistic([r["D"] for r in rows], [r["cracked"] for r in rows])["D50"]

    covered = 0
    for study in range(60):
        rows = synthetic(rng, D50=0.5, width=0.25, Ds=np.geomspace(0.15, 1.6, 8), packings=20, spread=0.2)
        _, low, high, used = cluster_bootstrap(rows, d50, n=300, rng=study)
        assert used >= 290
        covered += low <= 0.5 <= high
    assert covered >= 51


def test_scores_against_hand_counts():
    # tp 6, tn 3, fp 1, fn 2
    predicted = [1] * 6 + [0] * 3 + [1] + [0] * 2
    observed = [1] * 6 + [0] * 3 + [0] + [1] * 2
    s = scores(predicted, observed)
    assert (s["tp"], s["tn"], s["fp"], s["fn"]) == (6, 3, 1, 2)
    assert s["accuracy"] == pytest.approx(9 / 12)
    assert s["balanced_accuracy"] == pytest.approx((6 / 8 + 3 / 4) / 2)
    assert s["mcc"] == pytest.approx((6 * 3 - 1 * 2) / math.sqrt(7 * 8 * 4 * 5))
    perfect = scores(observed, observed)
    assert perfect["balanced_accuracy"] == 1 and perfect["mcc"] == pytest.approx(1)


def test_always_the_majority_scores_high_accuracy_and_nothing_else():
    """The issue's table: 107 runs, 11 intact: "never intact" is right 89.7 % of the time,
    yet its balanced accuracy is 0.5 and its MCC 0."""
    rows = [dict(intact=k < 11, D=1.0, gap_over_H=1.0) for k in range(107)]
    s = baselines(rows, "intact")["always the majority"]
    assert s["accuracy"] == pytest.approx(96 / 107)
    assert s["balanced_accuracy"] == 0.5 and s["mcc"] == 0.0


def test_best_threshold_finds_a_separating_cut():
    x = [0.1, 0.2, 0.3, 0.7, 0.8, 0.9]
    t, direction, s = best_threshold(x, [0, 0, 0, 1, 1, 1])
    assert direction == ">" and 0.3 < t < 0.7 and s["mcc"] == pytest.approx(1)
    t, direction, s = best_threshold(x, [1, 1, 1, 0, 0, 0])
    assert direction == "<" and 0.3 < t < 0.7


def test_mcnemar_exact_p_values():
    # the count: the line gains 6 runs and loses 3 against "always not intact"
    gains = [True] * 6 + [False] * 3 + [True] * 90
    loses = [False] * 6 + [True] * 3 + [True] * 90
    b, c, p = mcnemar(gains, loses)
    assert (b, c) == (6, 3)
    assert p == pytest.approx(2 * (1 + 9 + 36 + 84) / 2 ** 9)     # 0.508
    assert mcnemar([True] * 5, [True] * 5) == (0, 0, 1.0)
    assert mcnemar([True] * 10, [False] * 10)[2] == pytest.approx(2 / 2 ** 10)


def test_baseline_prediction_is_the_scored_baseline():
    """Each baseline's predictions, by its name, score what baselines() says they score."""
    rng = np.random.default_rng(5)
    table = [dict(D=float(d), gap_over_H=float(g), y=bool(d < 0.5 + 0.1 * rng.standard_normal()))
             for d, g in zip(rng.uniform(0.1, 1.0, 200), rng.uniform(1.0, 4.0, 200))]
    observed = [t["y"] for t in table]
    for name, s in baselines(table, "y").items():
        assert scores(baseline_prediction(table, name), observed)["balanced_accuracy"] == pytest.approx(
            s["balanced_accuracy"]), name
    with pytest.raises(ValueError):
        baseline_prediction(table, "a rule nobody named")


def test_crossing_d50_and_fmt_interval():
    D = [0.2] * 10 + [0.4] * 10 + [0.8] * 10
    y = [1] * 10 + [1] * 5 + [0] * 5 + [0] * 10
    assert crossing_d50(D, y) == pytest.approx(0.4, rel=0.05)
    assert fmt_interval(dict(estimate=0.41234, low=0.3, high=0.5)) == "0.412 [0.3, 0.5]"
    assert fmt_interval(dict(error="none")) == "no boundary"


def test_two_feature_logistic_recovers_its_coefficients():
    rng = np.random.default_rng(4)
    X = rng.normal(size=(20000, 2))
    w = np.array([0.5, -2.0, 1.0])
    y = rng.random(20000) < 1 / (1 + np.exp(-(w[0] + X @ w[1:])))
    fit = fit_logistic_features(X, y)
    assert np.allclose(fit, w, atol=0.08), fit
    assert np.mean(predict_logistic(fit, X) == (w[0] + X @ w[1:] > 0)) > 0.98
    # separable data stay finite and separate
    sep = fit_logistic_features(X, X[:, 0] > 0.3)
    assert np.all(np.isfinite(sep)) and np.mean(predict_logistic(sep, X) == (X[:, 0] > 0.3)) > 0.998


def test_power_threshold_finds_the_exponent_of_a_known_boundary():
    rng = np.random.default_rng(5)
    gap = rng.choice([12.0, 18.0, 24.0, 36.0], 4000)
    D = np.exp(rng.uniform(np.log(0.05), np.log(3.0), 4000))
    k, cut = fit_power_threshold(D, gap, D / gap ** 1.5 < 0.004)
    assert k == pytest.approx(1.5, abs=0.05) and np.exp(cut) == pytest.approx(0.004, rel=0.05)
    # a boundary in D alone: k = 0
    assert fit_power_threshold(D, gap, D < 0.4)[0] == 0


def test_leave_one_group_out_never_sees_the_group_it_predicts():
    groups = np.repeat(np.arange(5), 10)
    seen = []

    def fit(train):
        seen.append(set(groups[train]))
        return set(groups[train])
    pred = leave_one_group_out(groups, fit, lambda model, test: np.isin(groups[test], list(model)))
    assert not pred.any()                       # no group was in its own training set
    assert seen == [set(range(5)) - {g} for g in range(5)]
