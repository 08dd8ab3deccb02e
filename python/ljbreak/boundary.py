"""The regime boundary as a measured probability: fits, scores and baselines for run tables.

A regime study is a table of runs (one row per run: the packing's seed, D, gap/H, and a
binary outcome such as "cracked"). This module turns such a table into the numbers a
referee asks for, with numpy alone:

* :func:`fit_logistic`: P(outcome | D) = 1 / (1 + exp(-(ln D - ln D50) / s)) by maximum
  likelihood, per gap; D50 is the bond energy at which half the packings crack.
* :func:`cluster_bootstrap`: intervals that resample *packings* (the runs of one packing
  share its flaws, so they are not independent), not runs.
* :func:`scores`: accuracy, balanced accuracy and the Matthews correlation of a rule's
  predictions, and :func:`baselines`: the rules a prediction must beat (always the
  majority; the best single threshold on D; the best single threshold on gap/H), with
  :func:`mcnemar` for two rules on the same runs.
* :func:`crossing_d50`: D50 only where the measured fraction crosses 1/2 within the grid;
  :func:`baseline_prediction`, a baseline's predictions by its name; :func:`fmt_interval`.

A study's own choices (its gaps, its outcomes, its tables' columns) live with the study
(studies/regime_table.py).

Everything is tested on synthetic tables with a known answer (tests/test_boundary.py).
"""

import math

import numpy as np


def fit_logistic(D, y, iterations=100):
    """Maximum-likelihood logistic fit of binary outcomes ``y`` against ln ``D``.

    Returns a dict with ``D50`` (P = 1/2), ``width`` (s: from P = 0.27 to 0.73 the bond
    energy changes by a factor e^(2 s)), ``sign`` (+1 if the outcome becomes more likely
    with D, -1 if less) and ``separated``: True when a threshold separates the outcomes
    perfectly, where the likelihood has no maximum; D50 is then the geometric mean of the
    two D values at the gap and ``width`` is 0 (if both outcomes occur at one D only, and
    none beyond it, D50 is that D).
    """
    x = np.log(np.asarray(D, dtype=float))
    y = np.asarray(y, dtype=float)
    if x.size == 0 or np.all(y == y[0]):
        raise ValueError("fit_logistic: the outcomes are all the same; no boundary to fit")
    for sign in (1, -1):
        lo, hi = (x[y == 0].max(), x[y == 1].min()) if sign == 1 else (x[y == 1].max(), x[y == 0].min())
        if lo < hi:
            return dict(D50=math.exp((lo + hi) / 2), width=0.0, sign=sign, separated=True)
        if lo == hi:  # overlapping at one D only: the likelihood's limit is a step there
            return dict(D50=math.exp(lo), width=0.0, sign=sign, separated=True)
    # Newton's method on (intercept, slope), each step halved until the likelihood rises: the
    # likelihood is concave, so this converges wherever the outcomes overlap, also where they
    # overlap at a single D (where plain Newton overshoots to an infinite slope)
    X = np.column_stack([np.ones_like(x), x - x.mean()])

    def loglik(b):
        z = X @ b
        return float(np.sum(y * z - np.logaddexp(0, z)))

    beta = np.zeros(2)
    ll = loglik(beta)
    for _ in range(iterations):
        p = 1 / (1 + np.exp(-X @ beta))
        hessian = X.T @ ((p * (1 - p))[:, None] * X)
        try:
            step = np.linalg.solve(hessian, X.T @ (y - p))
        except np.linalg.LinAlgError:
            raise ValueError("fit_logistic: singular information matrix") from None
        for _ in range(60):
            trial = beta + step
            ll_trial = loglik(trial)
            if ll_trial >= ll - 1e-12:
                break
            step = step / 2
        beta, ll = trial, ll_trial
        if np.max(np.abs(step)) < 1e-10:
            break
    else:
        raise ValueError(f"fit_logistic: no convergence in {iterations} iterations")
    beta = np.array([beta[0] - beta[1] * x.mean(), beta[1]])
    b0, b1 = beta
    return dict(D50=math.exp(-b0 / b1), width=1 / abs(b1), sign=int(np.sign(b1)), separated=False)


def cluster_bootstrap(rows, statistic, cluster="seed", n=2000, rng=None, level=0.95):
    """Percentile interval of ``statistic(rows)`` over resamples of whole clusters.

    ``rows`` is a list of dicts; ``cluster`` names the key whose value groups the runs that
    are not independent (the packing's seed). Each resample draws as many clusters as there
    are, with replacement, and keeps all runs of each. Resamples on which the statistic
    raises ``ValueError`` (no boundary to fit) are counted and left out. Returns
    ``(estimate, low, high, n_used)``.
    """
    rng = np.random.default_rng(rng)
    groups = {}
    for r in rows:
        groups.setdefault(r[cluster], []).append(r)
    keys = list(groups)
    values = []
    for _ in range(n):
        pick = rng.integers(len(keys), size=len(keys))
        try:
            values.append(statistic([r for k in pick for r in groups[keys[k]]]))
        except ValueError:
            continue
    if not values:
        raise ValueError("cluster_bootstrap: the statistic failed on every resample")
    tail = (1 - level) / 2 * 100
    low, high = np.percentile(values, [tail, 100 - tail])
    return statistic(rows), float(low), float(high), len(values)


def scores(predicted, observed):
    """Accuracy, balanced accuracy and Matthews correlation of binary predictions.

    Balanced accuracy is the mean of the true-positive and true-negative rates: 0.5 for a
    rule that ignores its inputs, however unbalanced the outcomes. MCC is 0 for such a rule
    (taken as 0 where it is undefined: a rule or an outcome that never varies), 1 for a
    perfect one.
    """
    p = np.asarray(predicted, dtype=bool)
    o = np.asarray(observed, dtype=bool)
    tp, tn = int(np.sum(p & o)), int(np.sum(~p & ~o))
    fp, fn = int(np.sum(p & ~o)), int(np.sum(~p & o))
    rates = [tp / (tp + fn) if tp + fn else None, tn / (tn + fp) if tn + fp else None]
    rates = [r for r in rates if r is not None]
    denom = math.sqrt((tp + fp) * (tp + fn) * (tn + fp) * (tn + fn))
    return dict(accuracy=(tp + tn) / p.size, balanced_accuracy=sum(rates) / len(rates),
                mcc=(tp * tn - fp * fn) / denom if denom else 0.0, tp=tp, tn=tn, fp=fp, fn=fn)


def best_threshold(x, observed):
    """The rule "outcome iff x > t" or "iff x < t" with the highest balanced accuracy on
    these runs (fitted in-sample: an upper bound of what a threshold on x can do).
    Returns ``(t, direction, scores)``, direction ``">"`` or ``"<"``."""
    x = np.asarray(x, dtype=float)
    o = np.asarray(observed, dtype=bool)
    values = np.unique(x)
    cuts = np.concatenate([[values[0] - 1], (values[:-1] + values[1:]) / 2, [values[-1] + 1]])
    best = None
    for t in cuts:
        for direction, pred in ((">", x > t), ("<", x < t)):
            s = scores(pred, o)
            if best is None or s["balanced_accuracy"] > best[2]["balanced_accuracy"]:
                best = (float(t), direction, s)
    return best


def baselines(rows, outcome, keys=("D", "gap_over_H")):
    """The rules a prediction must beat, scored on ``rows``: always the majority outcome,
    and the best single threshold on each of ``keys`` (in-sample)."""
    o = np.array([bool(r[outcome]) for r in rows])
    majority = o.mean() >= 0.5
    out = {"always the majority": scores(np.full(o.size, majority), o)}
    for key in keys:
        t, direction, s = best_threshold([float(r[key]) for r in rows], o)
        out[f"threshold on {key} ({direction} {t:.4g})"] = s
    return out


def fit_logistic_features(X, y, ridge=1e-6, iterations=100):
    """Logistic regression of ``y`` on the columns of ``X`` with an intercept (Newton's
    method, a tiny ridge on the slopes so that separable data stay finite). Returns the
    coefficients, intercept first."""
    X = np.column_stack([np.ones(len(X)), np.asarray(X, dtype=float)])
    y = np.asarray(y, dtype=float)
    w = np.zeros(X.shape[1])
    penalty = np.full(X.shape[1], ridge)
    penalty[0] = 0.0
    for _ in range(iterations):
        p = 1 / (1 + np.exp(-np.clip(X @ w, -30, 30)))
        grad = X.T @ (p - y) + penalty * w
        hess = (X * (p * (1 - p))[:, None]).T @ X + np.diag(penalty + 1e-12)
        step = np.linalg.solve(hess, grad)
        w -= step
        if np.max(np.abs(step)) < 1e-10:
            break
    return w


def predict_logistic(w, X):
    """The class (probability above 1/2) of :func:`fit_logistic_features`'s model."""
    return w[0] + np.asarray(X, dtype=float) @ w[1:] > 0


def fit_power_threshold(D, x, y, exponents=np.arange(0.0, 4.0001, 0.02)):
    """The rule "y iff D / x^k < c" with the highest balanced accuracy over the exponents
    ``k`` and every cut ``c``. Returns ``(k, ln c)``."""
    lnD, lnx = np.log(np.asarray(D, dtype=float)), np.log(np.asarray(x, dtype=float))
    y = np.asarray(y, dtype=bool)
    pos, neg = y.sum(), (~y).sum()
    best = (-1.0, 0.0, 0.0)
    for k in exponents:
        v = lnD - k * lnx
        order = np.argsort(v, kind="stable")
        vs, ys = v[order], y[order]
        # predicted positive: the first i values (cut between i-1 and i), i = 0..n
        tp = np.concatenate([[0], np.cumsum(ys)])
        fp = np.concatenate([[0], np.cumsum(~ys)])
        ba = 0.5 * ((tp / pos if pos else 1.0) + ((neg - fp) / neg if neg else 1.0))
        valid = np.concatenate([[True], vs[1:] > vs[:-1], [True]])
        i = int(np.argmax(np.where(valid, ba, -1.0)))
        cut = vs[0] - 1 if i == 0 else vs[-1] + 1 if i == len(vs) else 0.5 * (vs[i - 1] + vs[i])
        if ba[i] > best[0] + 1e-12:
            best = (float(ba[i]), float(k), float(cut))
    return best[1], best[2]


def leave_one_group_out(groups, fit, predict):
    """Cross-validated predictions: for each group, ``fit(train_mask)`` on the others and
    ``predict(model, test_mask)`` on it. Returns the predictions, in the order of
    ``groups``."""
    groups = np.asarray(groups)
    out = np.zeros(groups.size, dtype=bool)
    for g in np.unique(groups):
        test = groups == g
        out[test] = predict(fit(~test), test)
    return out


def mcnemar(correct_a, correct_b):
    """Exact two-sided McNemar test: do rules A and B differ in how many runs they get
    right? Uses only the runs where exactly one of them is right. Returns ``(b, c, p)``:
    runs only A gets right, runs only B gets right, and the p-value."""
    a, b = np.asarray(correct_a, dtype=bool), np.asarray(correct_b, dtype=bool)
    only_a, only_b = int(np.sum(a & ~b)), int(np.sum(~a & b))
    n, k = only_a + only_b, min(only_a, only_b)
    if n == 0:
        return only_a, only_b, 1.0
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n
    return only_a, only_b, min(1.0, 2 * tail)


def crossing_d50(D, y, what="outcome"):
    """D50 of :func:`fit_logistic` where the fraction of ``y`` at each D crosses 1/2 within
    the D given.

    Raises
    ------
    ValueError
        The fraction never crosses 1/2 within the D (no boundary, or one outside the grid,
        which the grid does not resolve); ``what`` names the outcome in the message.
    """
    D, y = np.asarray(D, dtype=float), np.asarray(y, dtype=float)
    fractions = [y[D == d].mean() for d in np.unique(D)]
    if not min(fractions) <= 0.5 <= max(fractions):
        raise ValueError(f"the fraction {what} never crosses 1/2 within the runs' D "
                         f"({D.min():g} to {D.max():g}: {min(fractions):.2f} to {max(fractions):.2f})")
    return fit_logistic(D, y)["D50"]


def baseline_prediction(table, name, outcome="y"):
    """The predictions of the baseline called ``name`` (one of :func:`baselines`' names) on
    ``table`` (rows with ``D``, ``gap_over_H`` and the outcome)."""
    y = np.array([t[outcome] for t in table])
    if name == "always the majority":
        return np.full(len(table), y.mean() >= 0.5)
    for key in ("D", "gap_over_H"):
        if name.startswith(f"threshold on {key} "):
            t, direction, _ = best_threshold([r[key] for r in table], y)
            x = np.array([r[key] for r in table])
            return x > t if direction == ">" else x < t
    raise ValueError(name)


def fmt_interval(v, digits=3):
    """An interval (``estimate``, ``low``, ``high``; or ``error``) as ``est [low, high]``."""
    if "error" in v:
        return "no boundary"
    return f"{v['estimate']:.{digits}g} [{v['low']:.{digits}g}, {v['high']:.{digits}g}]"
