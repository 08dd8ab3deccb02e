"""The regime ensemble's run tables turned into the numbers a referee asks for (the
analysis of studies/ensemble.py; docs/regime.md).

A run table has one row per run (the columns of ``studies/ensemble.py``'s RUN_COLUMNS: the
packing's ``seed``, ``D``, ``gap``, ``layer_thickness``, ``crack_outcome``, ``broken_soil``,
``longest_crack``, ...), read with :func:`ljbreak.table.read_typed_rows`; a prediction table
one row per packing and gap with the bond energy below which each declared rule predicts
the outcome (the columns of RULES and TEAROFF) and ``gap_over_H``. :func:`analyse` fits
P(outcome | D) per gap, with intervals from a bootstrap over packings, and scores each rule
against the baselines (the generic statistics of :mod:`ljbreak.boundary`); :func:`markdown`
writes it as tables.
"""

import math
import statistics

import numpy as np

from ljbreak import boundary
from ljbreak.boundary import baseline_prediction, fmt_interval

#: crack thresholds shown (in H; 0: any broken soil-soil bond); the declared one is
#: ljbreak.postprocess.CRACK_MIN
THRESHOLDS = (0.0, 0.125, 0.25, 0.5, 1.0)
#: times at which the "cracked" label is read as if the runs had ended there (t_end = 70)
LABEL_TIMES = (30, 40, 50, 60, 70)
#: times at which the "cracked" label of runs continued past t_end = 70 is read (up to their t_end)
LONG_TIMES = (50, 70, 90, 110, 150, 200)
#: the declared rules for "cracked", and the prediction-table column of each
RULES = {"static bending": "D_static", "dynamic bending": "D_dynamic",
         "static bending, self-stress apart": "D_static_self",
         "dynamic bending, self-stress apart": "D_dynamic_self"}
#: the declared rule for "broke-through"
TEAROFF = {"tear-off": "D_tearoff"}
GAPS = (12, 18, 24, 36)


def predictions(packings):
    """The declared rules (docs/data/regime_predictions.md) on each packing's measurements
    (docs/data/packings.csv): one row per packing and gap, the D below which each predicts.

    As first declared, D = sigma / s_1 with the support stress sigma at D = 1; amended
    before the ensemble ran, once the support study showed sigma = sigma_load + D sigma_self
    (the packing's self-stress grows with D), D = sigma_load / (s_1 - sigma_self), infinite
    where the self-stress alone reaches the strength.
    """
    out = []
    for p in packings:
        s1, tau = float(p["s1_rate3e-3"]), float(p["tau_1"])
        H, w = float(p["H"]), float(p["w"])
        for gap in GAPS:
            row = dict(seed=p["seed"], gap=gap, gap_over_H=gap / H,
                       D_tearoff=w * gap / (2 * H * tau))
            for kind, column in (("static", "sigma_static"), ("dynamic", "sigma_dynamic_deck")):
                load, self_stress = float(p[f"{column}_load_{gap}"]), float(p[f"{column}_self_{gap}"])
                row[f"D_{kind}"] = float(p[f"{column}_{gap}"]) / s1
                row[f"D_{kind}_self"] = load / (s1 - self_stress) if s1 > self_stress else math.inf
            out.append(row)
    return out


def flag(row, outcome, threshold=None, formed=False, by=None, grains=None):
    """The run's outcome as a bool: ``cracked`` (any crack of at least ``threshold`` H, or
    with ``grains`` of at least that many a, or broke through; with ``by``: a crack of the
    declared length by that time, as if the run had ended there) or ``broke-through``."""
    if grains is not None and outcome == "cracked":
        return (row["crack_outcome"] == "broke-through"
                or float(row["longest_crack"]) >= grains * float(row.get("a") or 1))
    if by is not None:
        return row["first_crack_time"] not in ("", None) and float(row["first_crack_time"]) <= by
    if outcome == "broke-through":
        return row["crack_outcome"] == "broke-through"
    if threshold is None:
        return row["crack_outcome"] != "intact"
    if row["crack_outcome"] == "broke-through":
        return True
    if threshold == 0:
        return int(row["broken_soil"]) > 0
    key = "longest_crack_formed" if formed else "longest_crack"
    return float(row[key]) >= threshold * float(row["layer_thickness"])


def d50(rows, outcome, **kw):
    """D50 of a logistic fit of the outcome against ln D (ValueError: no boundary, or one
    outside the D of the runs, which the grid does not resolve)."""
    return boundary.crossing_d50([float(r["D"]) for r in rows], [flag(r, outcome, **kw) for r in rows],
                                 what=outcome)


#: bootstrap resamples of the intervals
RESAMPLES = 1000


def interval(rows, statistic, n=None, seed=18):
    """Estimate and 95 % interval of ``statistic`` over resamples of whole packings."""
    est, lo, hi, used = boundary.cluster_bootstrap(rows, statistic, cluster="seed",
                                                   n=n or RESAMPLES, rng=seed)
    return dict(estimate=est, low=lo, high=hi, resamples=used)


def rule_scores(rows, rule_key, outcome):
    """A rule "outcome iff D < D_rule(packing, gap)" scored, with bootstrap intervals."""
    def s(rs, what):
        return boundary.scores([float(r["D"]) < float(r[rule_key]) for r in rs],
                               [flag(r, outcome) for r in rs])[what]
    return {what: interval(rows, lambda rs, w=what: s(rs, w)) for what in ("balanced_accuracy", "mcc")}


def baseline_scores(rows, outcome):
    """The baselines, with bootstrap intervals of their (in-sample refitted) scores."""
    table = [dict(D=float(r["D"]), gap_over_H=float(r["gap_over_H"]), y=flag(r, outcome), seed=r["seed"])
             for r in rows]
    names = list(boundary.baselines(table, "y"))
    out = {}
    for i, name in enumerate(names):
        def s(rs, what, i=i):
            return list(boundary.baselines(rs, "y").values())[i][what]
        out[name] = {what: interval(table, lambda rs, w=what: s(rs, w)) for what in ("balanced_accuracy", "mcc")}
    return out


def _fit_inputs(rows, outcome):
    """What the empirical fits see of a run table: D, gap, the outcome, and the features
    (ln D, ln gap) of the logistic."""
    D = np.array([float(r["D"]) for r in rows])
    gap = np.array([float(r["gap"]) for r in rows])
    y = np.array([flag(r, outcome) for r in rows])
    return D, gap, y, np.column_stack([np.log(D), np.log(gap)])


def cross_validated(rows, outcome):
    """The empirical fits that know D and the gap, each refitted with one whole packing
    left out and scored on it: a logistic in ln D and ln gap, and a threshold on D/gap^k.
    Returns name -> (predictions in the order of ``rows``, the in-sample fit for the
    record); {} with fewer than 2 packings."""
    seeds = [r["seed"] for r in rows]
    if len(set(seeds)) < 2:
        return {}
    D, gap, y, X = _fit_inputs(rows, outcome)

    def logistic(train):
        return boundary.fit_logistic_features(X[train], y[train])

    def power(train):
        return boundary.fit_power_threshold(D[train], gap[train], y[train])

    w, (k, cut) = logistic(np.ones(len(rows), bool)), power(np.ones(len(rows), bool))
    return {
        "logistic in ln D, ln gap": (boundary.leave_one_group_out(
            seeds, logistic, lambda m, test: boundary.predict_logistic(m, X[test])),
            dict(intercept=w[0], ln_D=w[1], ln_gap=w[2])),
        "threshold on D/gap^k": (boundary.leave_one_group_out(
            seeds, power, lambda m, test: np.log(D[test]) - m[0] * np.log(gap[test]) < m[1]),
            dict(k=k, threshold=float(np.exp(cut)))),
    }


def cross_validated_scores(rows, outcome, fits):
    """:func:`cross_validated`'s predictions scored, with intervals over packings (the
    predictions held fixed: each was made without its packing)."""
    out = {}
    for name, (pred, fit) in fits.items():
        table = [dict(seed=r["seed"], p=bool(q), y=flag(r, outcome)) for r, q in zip(rows, pred)]

        def s(rs, what):
            return boundary.scores([r["p"] for r in rs], [r["y"] for r in rs])[what]
        out[name] = {what: interval(table, lambda rs, w=what: s(rs, w)) for what in ("balanced_accuracy", "mcc")}
        out[name]["fit"] = fit
    return out


def in_sample_reference_scores(rows, outcome):
    """Scores of "outcome iff D < the gap's measured D50", fitted on the same runs (the gap's
    majority where its fraction never crosses 1/2): what a rule knowing only D and the gap
    gets in sample, for reference (not a ceiling: a rule knowing each packing's critical D
    would score 1); with bootstrap intervals (refitted)."""
    def predict(rs):
        out = []
        for gap in sorted({r["gap"] for r in rs}):
            sub = [r for r in rs if r["gap"] == gap]
            try:
                line = d50(sub, outcome)
                out += [(float(r["D"]) < line, flag(r, outcome)) for r in sub]
            except ValueError:
                majority = np.mean([flag(r, outcome) for r in sub]) >= 0.5
                out += [(majority, flag(r, outcome)) for r in sub]
        return out

    def s(rs, what):
        pairs = predict(rs)
        return boundary.scores([p for p, _ in pairs], [o for _, o in pairs])[what]
    return {what: interval(rows, lambda rs, w=what: s(rs, w)) for what in ("balanced_accuracy", "mcc")}


def d50_or_none(rows, outcome, **kw):
    """:func:`d50`, None where the runs give no boundary."""
    try:
        return d50(rows, outcome, **kw)
    except ValueError:
        return None


def gap_summary(rs):
    """One gap's runs (joined with their predictions): D50 of each outcome with its interval,
    each rule's predicted D50, D50 at each crack threshold and label time, the mean energies."""
    g = dict(runs=len(rs), gap_over_H=statistics.mean(float(r["gap_over_H"]) for r in rs))
    for outcome in ("cracked", "broke-through"):
        try:
            g[f"D50 {outcome}"] = interval(rs, lambda x, o=outcome: d50(x, o))
        except ValueError as err:
            g[f"D50 {outcome}"] = dict(error=str(err))
    for name, col in {**RULES, **TEAROFF}.items():
        g[f"predicted D50 {name}"] = statistics.median(float(r[col]) for r in rs)
    for t in THRESHOLDS:
        for formed in (False, True):
            g[f"D50 threshold {t:g}{' formed' if formed else ''}"] = d50_or_none(rs, "cracked", threshold=t,
                                                                                formed=formed)
    for t in LABEL_TIMES:
        g[f"D50 by t {t:g}"] = d50_or_none(rs, "cracked", by=t)
    for k in ("work_gravity", "elastic_change", "kinetic_end", "released_after_removal", "fracture_work"):
        vals = [float(r[k]) for r in rs if r.get(k) not in (None, "")]
        g[f"mean {k}"] = statistics.mean(vals) if vals else None
    return g


def analyse(runs, preds):
    """Everything analyse reports, from the two tables."""
    key = {(p["seed"], p["gap"]): p for p in preds}
    rows = []
    for r in runs:
        if r["status"] != "ok":
            continue
        p = key[(r["seed"], r["gap"])]
        rows.append({**r, **{k: v for k, v in p.items() if k not in ("seed", "gap")}})
    res = dict(runs=len(rows), failed=len(runs) - len(rows), packings=len({r["seed"] for r in rows}),
               gaps={}, rules={}, baselines={}, cross_validated={}, in_sample_reference={}, mcnemar={})
    for gap in sorted({r["gap"] for r in rows}):
        res["gaps"][gap] = gap_summary([r for r in rows if r["gap"] == gap])
    for outcome, rules in (("cracked", RULES), ("broke-through", TEAROFF)):
        for name, col in rules.items():
            res["rules"][f"{name} → {outcome}"] = rule_scores(rows, col, outcome)
        res["baselines"][outcome] = baseline_scores(rows, outcome)
        res["in_sample_reference"][outcome] = in_sample_reference_scores(rows, outcome)
        fits = cross_validated(rows, outcome)
        res["cross_validated"][outcome] = cross_validated_scores(rows, outcome, fits)
        best = max(res["baselines"][outcome].items(), key=lambda kv: kv[1]["balanced_accuracy"]["estimate"])
        table = [dict(D=float(r["D"]), gap_over_H=float(r["gap_over_H"]), y=flag(r, outcome)) for r in rows]
        observed = np.array([t["y"] for t in table])
        against = {best[0]: baseline_prediction(table, best[0])}
        if fits:
            against["cross-validated logistic"] = fits["logistic in ln D, ln gap"][0]
        for name, col in rules.items():
            rule_pred = np.array([float(r["D"]) < float(r[col]) for r in rows])
            for other, pred in against.items():
                res["mcnemar"][f"{name} vs {other} ({outcome})"] = boundary.mcnemar(
                    rule_pred == observed, pred == observed)
    return res


def markdown(res):
    md = [f"{res['runs']} runs ({res['failed']} failed), {res['packings']} packings; 95 % intervals "
          "from 1000 bootstrap resamples of whole packings.", "",
          "| gap | gap/H | runs | D50 cracked | predicted D50: " + " | ".join(RULES) +
          " | D50 broke through | predicted: tear-off |", "|---|---|---|---|" + "---|" * (len(RULES) + 2)]
    for gap, g in res["gaps"].items():
        md.append(f"| {gap} | {g['gap_over_H']:.2f} | {g['runs']} | {fmt_interval(g['D50 cracked'])} | " +
                  " | ".join(f"{g[f'predicted D50 {name}']:.3g}" for name in RULES) +
                  f" | {fmt_interval(g['D50 broke-through'])} | {g['predicted D50 tear-off']:.3g} |")
    md += ["", "| rule | balanced accuracy | MCC |", "|---|---|---|"]
    for name, s in res["rules"].items():
        md.append(f"| {name} | {fmt_interval(s['balanced_accuracy'])} | {fmt_interval(s['mcc'])} |")
    for outcome, bases in res["baselines"].items():
        for name, s in bases.items():
            md.append(f"| baseline ({outcome}): {name} | {fmt_interval(s['balanced_accuracy'])} | "
                      f"{fmt_interval(s['mcc'])} |")
    for outcome, fits in res["cross_validated"].items():
        for name, s in fits.items():
            fit = ", ".join(f"{k} = {v:.3g}" for k, v in s["fit"].items())
            md.append(f"| cross-validated ({outcome}): {name}, one packing left out ({fit} on all) | "
                      f"{fmt_interval(s['balanced_accuracy'])} | {fmt_interval(s['mcc'])} |")
    for outcome, s in res["in_sample_reference"].items():
        md.append(f"| reference, in sample ({outcome}): D < the gap's measured D50 | "
                  f"{fmt_interval(s['balanced_accuracy'])} | {fmt_interval(s['mcc'])} |")
    md += ["", "| McNemar: rule vs best baseline, and vs the cross-validated logistic | runs only the rule gets "
           "right | only the other | p |",
           "|---|---|---|---|"]
    md += [f"| {k} | {b} | {c} | {p:.3g} |" for k, (b, c, p) in res["mcnemar"].items()]
    md += ["", "D50 of 'cracked' against the crack threshold (in H; 0 = any broken soil-soil bond), "
           "with all bonds / without those born within 2 % of b (at 0 H all bonds only: the table "
           "keeps no count of the other):", "",
           "| gap | " + " | ".join(f"{t:g} H" for t in THRESHOLDS) + " |", "|---|" + "---|" * len(THRESHOLDS)]
    for gap, g in res["gaps"].items():
        cells = []
        for t in THRESHOLDS:
            a, b = g[f"D50 threshold {t:g}"], g[f"D50 threshold {t:g} formed"]
            cells.append(" / ".join("—" if v is None else f"{v:.3g}" for v in (a, b)) if t > 0 else
                         "—" if a is None else f"{a:.3g}")
        md.append(f"| {gap} | " + " | ".join(cells) + " |")
    md += ["", "D50 of 'cracked' (a crack of H/4) read at earlier times, as if the runs had ended "
           "there (a crack, once there, stays):", "",
           "| gap | " + " | ".join(f"t = {t:g}" for t in LABEL_TIMES) + " |", "|---|" + "---|" * len(LABEL_TIMES)]
    for gap, g in res["gaps"].items():
        md.append(f"| {gap} | " + " | ".join("—" if g[f"D50 by t {t:g}"] is None else f"{g[f'D50 by t {t:g}']:.3g}"
                                            for t in LABEL_TIMES) + " |")
    md += ["", "Energies from the removal to t_end, mean over the gap's runs (units D_0 = 1):", "",
           "| gap | work of gravity | pair-energy change | kinetic at t_end | released by breaking | "
           "broken × 0.213 D |", "|---|---|---|---|---|---|"]
    for gap, g in res["gaps"].items():
        md.append(f"| {gap} | " + " | ".join("—" if g[f"mean {k}"] is None else f"{g[f'mean {k}']:.3g}" for k in (
            "work_gravity", "elastic_change", "kinetic_end", "released_after_removal", "fracture_work")) + " |")
    return "\n".join(md) + "\n"


def t_end_dependence(short, long):
    """Runs ended at t_end = 70 (``short``) against the same runs continued further (``long``:
    the same packing, gap and D), per gap: the labels that change, D50 of each outcome at
    either end (on the long runs' packings), D50 of "cracked" read at LONG_TIMES, and how
    many pairs broke their first bond at different times before 70 (0: the same trajectory)."""
    index = {(r["seed"], r["gap"], float(r["D"])): r for r in short if r["status"] == "ok"}
    out = {}
    for gap in sorted({r["gap"] for r in long}):
        pairs = [(index[k], r) for r in long
                 if r["status"] == "ok" and (k := (r["seed"], r["gap"], float(r["D"]))) in index
                 and k[1] == gap]
        ends = {70: [s for s, _ in pairs], float(pairs[0][1]["t_last"]): [lg for _, lg in pairs]}
        g = dict(runs=len(pairs), t_end=max(ends),
                 diverged=sum(_first_break_before(s, 70) != _first_break_before(lg, 70) for s, lg in pairs))
        for outcome in ("cracked", "broke-through"):
            g[f"{outcome}: labels changed"] = sum(flag(s, outcome) != flag(lg, outcome) for s, lg in pairs)
            for t, rs in ends.items():
                g[f"D50 {outcome} at t_end {t:g}"] = d50_interval(rs, outcome)
        for t in (t for t in LONG_TIMES if t <= g["t_end"]):
            g[f"D50 by t {t:g}"] = d50_or_none(ends[g["t_end"]], "cracked", by=t)
        out[gap] = g
    return out


def _first_break_before(row, t):
    """The run's first-break time if it is before ``t``, else None (rounded: two runs of one
    trajectory write it alike)."""
    v = row.get("first_break_time")
    return round(float(v), 6) if v not in (None, "") and float(v) <= t else None


def t_end_markdown(dep):
    """:func:`t_end_dependence` as a table."""
    times = [t for t in LONG_TIMES if any(t <= g["t_end"] for g in dep.values())]
    md = ["| gap | runs | t_end | labels changed: cracked | broke through | D50 cracked at t_end 70 | at t_end "
          "| D50 broke through at 70 | at t_end | " + " | ".join(f"cracked by t = {t:g}" for t in times)
          + " |", "|---|" + "---|" * (8 + len(times))]
    for gap, g in dep.items():
        T = g["t_end"]
        md.append(f"| {gap} | {g['runs']} | {T:g} | {g['cracked: labels changed']} | "
                  f"{g['broke-through: labels changed']} | " + " | ".join(
                      fmt_interval(g[f"D50 {o} at t_end {t:g}"]) for o in ("cracked", "broke-through")
                      for t in (70, T)) + " | " +
                  " | ".join("—" if g.get(f"D50 by t {t:g}") is None else f"{g[f'D50 by t {t:g}']:.3g}"
                             for t in times) + " |")
    return "\n".join(md) + "\n"


def paired_ratio(first, second, outcome="cracked", **kw):
    """D50 of ``first`` over D50 of ``second`` (two run tables on the same packings; ``kw``
    as :func:`flag`'s), with a 95 % interval from resampling packings jointly in both (the
    pairing kept)."""
    rows = [{**r, "_table": 0} for r in first] + [{**r, "_table": 1} for r in second]

    def ratio(rs):
        return (d50([r for r in rs if r["_table"] == 0], outcome, **kw) /
                d50([r for r in rs if r["_table"] == 1], outcome, **kw))
    return interval(rows, ratio)


def _size_points(rs, outcome, **kw):
    """ln(H/a) and ln(D50/a^2) at each grain size of ``rs``."""
    x, y = [], []
    for a in sorted({float(r["a"]) for r in rs}):
        sub = [{**r, "D": float(r["D"]) / a ** 2} for r in rs if float(r["a"]) == a]
        x.append(math.log(float(sub[0]["layer_thickness"]) / a))
        y.append(math.log(d50(sub, outcome, **kw)))
    return x, y


def size_exponent(rows, outcome="cracked", local=False, **kw):
    """The exponent p of D50/a^2 ∝ (H/a)^p over the grain sizes a of ``rows`` (least squares
    in logs), with a 95 % interval from resampling packings (each a's packings its own:
    stacked at another a, a seed makes another packing). 0: a strength criterion; 1/2: an
    energy (fracture-mechanics) one, with a crack length ∝ H. With ``local``: the slope
    between each pair of neighbouring sizes instead, a list from the smallest H/a; ``kw``
    as :func:`flag`'s (``grains``: the crack threshold in a, not in H)."""
    rows = [{**r, "_packing": f"{float(r['a']):g}:{r['seed']}"} for r in rows]

    def slope(rs, i=None):
        x, y = _size_points(rs, outcome, **kw)
        if len(x) < 2:
            raise ValueError("size_exponent: one grain size")
        if i is None:
            return float(np.polyfit(x, y, 1)[0])
        order = np.argsort(x)
        j, k = order[i], order[i + 1]
        return float((y[k] - y[j]) / (x[k] - x[j]))
    if not local:
        est, low, high, used = boundary.cluster_bootstrap(rows, slope, cluster="_packing", n=RESAMPLES, rng=18)
        return dict(estimate=est, low=low, high=high, resamples=used)
    out = []
    for i in range(len({float(r["a"]) for r in rows}) - 1):
        est, low, high, used = boundary.cluster_bootstrap(rows, lambda rs, i=i: slope(rs, i), cluster="_packing",
                                                          n=RESAMPLES, rng=18)
        out.append(dict(estimate=est, low=low, high=high, resamples=used))
    return out


def scaled_d50(rows, outcome="cracked", **kw):
    """Per grain size a: D50 / a^2 with its interval (the runs' D in units of a^2); ``kw`` as
    :func:`flag`'s."""
    out = {}
    for a in sorted({float(r["a"]) for r in rows}):
        rs = [{**r, "D": float(r["D"]) / a ** 2} for r in rows if float(r["a"]) == a]
        try:
            out[a] = dict(interval(rs, lambda x: d50(x, outcome, **kw)), H_over_a=float(rs[0]["layer_thickness"]) / a,
                          runs=len(rs))
        except ValueError as err:
            out[a] = dict(error=str(err), H_over_a=float(rs[0]["layer_thickness"]) / a, runs=len(rs))
    return out


def d50_interval(rows, outcome, **kw):
    """D50 of ``outcome`` with its interval (:func:`interval`), or ``{"error": why}`` where the
    runs place no boundary (``kw`` as :func:`flag`'s)."""
    try:
        return interval(rows, lambda x: d50(x, outcome, **kw))
    except ValueError as err:
        return dict(error=str(err))


def auto_dependence(auto, reference, fixed=None):
    """Runs ended with ``-var t_end auto`` (``auto``) against the same scenes to one fixed,
    long t_end (``reference``), per gap: how each ended (``ended_by``) and when, the labels
    (crack_outcome) that differ and each difference, D50 of each outcome from both, and the
    wall time of each; with ``fixed`` (the same scenes to a shorter fixed t_end, the
    ensemble's 70) the same counts for it against the reference."""
    def key(r):
        return r["seed"], r["gap"], float(r["D"])

    ref = {key(r): r for r in reference if r["status"] == "ok"}
    short = {key(r): r for r in fixed or () if r["status"] == "ok"}
    out = {}
    for gap in sorted({r["gap"] for r in auto}):
        pairs = [(r, ref[key(r)]) for r in auto if r["status"] == "ok" and r["gap"] == gap and key(r) in ref]
        t_ref = max(float(lg["t_last"]) for _, lg in pairs)
        ends = {}
        for a, _ in pairs:
            ends.setdefault(a["ended_by"], []).append(float(a["t_last"]))
        g = dict(runs=len(pairs), t_reference=t_ref,
                 failed=sum(r["status"] != "ok" for r in auto if r["gap"] == gap),
                 ended_by={k: dict(runs=len(v), t_median=statistics.median(v), t_max=max(v))
                           for k, v in sorted(ends.items())},
                 later_than_reference=sum(float(a["t_last"]) > t_ref for a, _ in pairs),
                 differences=[dict(seed=a["seed"], D=float(a["D"]), auto=a["crack_outcome"],
                                   reference=lg["crack_outcome"], ended_by=a["ended_by"],
                                   t_auto=float(a["t_last"]), broken_auto=int(a["broken_bonds"]),
                                   broken_reference=int(lg["broken_bonds"]))
                              for a, lg in pairs if a["crack_outcome"] != lg["crack_outcome"]],
                 wall_auto=sum(float(a["wall_time"]) for a, _ in pairs),
                 wall_reference=sum(float(lg["wall_time"]) for _, lg in pairs))
        for outcome in ("cracked", "broke-through"):
            g[f"D50 {outcome}, auto"] = d50_interval([a for a, _ in pairs], outcome)
            g[f"D50 {outcome}, reference"] = d50_interval([lg for _, lg in pairs], outcome)
        short_pairs = [(short[key(lg)], lg) for _, lg in pairs if key(lg) in short]
        if short_pairs:
            g["fixed"] = dict(runs=len(short_pairs), t_end=float(short_pairs[0][0]["t_last"]),
                              differences=sum(s["crack_outcome"] != lg["crack_outcome"] for s, lg in short_pairs),
                              wall=sum(float(s["wall_time"]) for s, _ in short_pairs))
            for outcome in ("cracked", "broke-through"):
                g[f"D50 {outcome}, fixed"] = d50_interval([s for s, _ in short_pairs], outcome)
        out[gap] = g
    return out


def auto_markdown(dep):
    """:func:`auto_dependence` as tables: the ends, the labels, the D50 and the wall times,
    then each difference."""
    md = ["| gap | runs | ended by: rest (median t, latest) | fallen (median t, latest) | t_max | "
          "labels ≠ reference (auto) | labels ≠ reference (t_end 70) | reference t_end | auto ended after it |",
          "|---|---|---|---|---|---|---|---|---|"]
    for gap, g in dep.items():
        e = g["ended_by"]

        def ended(k):
            return f"{e[k]['runs']} ({e[k]['t_median']:.0f}, {e[k]['t_max']:.0f})" if k in e else "0"
        fixed = g.get("fixed")
        md.append(f"| {gap} | {g['runs']} | {ended('rest')} | {ended('fallen')} | "
                  f"{e.get('t_max', {}).get('runs', 0)} | {len(g['differences'])} | "
                  f"{fixed['differences'] if fixed else '—'} | {g['t_reference']:g} | {g['later_than_reference']} |")
    md += ["", "| gap | D50 cracked: auto | reference | t_end 70 | D50 broke through: auto | reference | "
           "t_end 70 | wall time auto / reference (t_end 70), s |", "|---|---|---|---|---|---|---|---|"]
    for gap, g in dep.items():
        fixed = g.get("fixed")
        md.append(f"| {gap} | " + " | ".join(fmt_interval(g[f"D50 {o}, {w}"]) if f"D50 {o}, {w}" in g else "—"
                                             for o in ("cracked", "broke-through")
                                             for w in ("auto", "reference", "fixed"))
                  + f" | {g['wall_auto']:.0f} / {g['wall_reference']:.0f}"
                  + (f" ({fixed['wall']:.0f})" if fixed else "") + " |")
    diffs = [(gap, d) for gap, g in dep.items() for d in g["differences"]]
    if diffs:
        md += ["", "The runs whose label at the automatic end differs from the reference's:", "",
               "| gap | packing | D | auto | reference | ended by, at t | broken bonds: auto, reference |",
               "|---|---|---|---|---|---|---|"]
        md += [f"| {gap} | {d['seed']} | {d['D']:g} | {d['auto']} | {d['reference']} | {d['ended_by']}, "
               f"{d['t_auto']:g} | {d['broken_auto']}, {d['broken_reference']} |" for gap, d in diffs]
    return "\n".join(md) + "\n"


def bending_period(D, gap, H, a=1.0, m=1.0):
    """The deck's period of the clamped span's first bending mode, T1 = 5.44 gap²/(H a)
    √(m a²/(72 D)) (inputs/checks.in, the clock of t_end auto)."""
    return 5.44 * gap ** 2 / (H * a) * math.sqrt(m * a ** 2 / (72 * D))


def ramp_amplification(x):
    """The peak response of an undamped oscillator to a load ramped on linearly over ``x``
    of its periods, over its static response: 1 + |sin(π x)|/(π x), 2 at x = 0 (the sudden
    load), → 1 as x grows."""
    if x <= 0:
        return 2.0
    return 1.0 + abs(math.sin(math.pi * x)) / (math.pi * x)


def ramp_d50(ramp_time, d50_quasistatic, period, iterations=200):
    """The D50 that a removal ramped over ``ramp_time(D)`` gives when the bonds break at the
    peak bending stress: the fixed point of D = D50_qs · ramp_amplification(ramp_time(D) /
    period(D)) (docs/data/regime_rate_predictions.md), by damped iteration from D50_qs."""
    D = d50_quasistatic
    for _ in range(iterations):
        D = 0.5 * D + 0.5 * d50_quasistatic * ramp_amplification(ramp_time(D) / period(D))
    return D


#: the held-out test's physical model (docs/data/regime_heldout_predictions.md): the
#: quasi-static D50 at gap 18 (the drag study read at t = 200), the layer thickness and g it
#: was measured at, the bonded support's clamp offset in layer thicknesses (docs/beam.md), the
#: sudden load's factor and the LEFM size exponent
BEAM_MODEL = dict(d50_quasistatic=0.182, gap=18.0, H=10.3923, g=0.02, clamp=0.39, sudden=2.0, size=0.5)


def beam_d50(gap, H, g, size=None, model=BEAM_MODEL):
    """The held-out test's physical model: D50 of cracked after the sudden removal for a
    clamped beam of effective span gap + 2 c H under its own weight, whose nominal bending
    strength at the clamps scales as (H/a)^-size (0: a strength criterion; 1/2: LEFM),
    measured once, quasi-statically, at one span:

        D50 = sudden · D50_qs · (g/g0) · ((gap + 2cH)/(gap0 + 2cH0))² · (H0/H)^(1 - size)

    (docs/data/regime_heldout_predictions.md derives it)."""
    m = model
    p = m["size"] if size is None else size
    span = (gap + 2 * m["clamp"] * H) / (m["gap"] + 2 * m["clamp"] * m["H"])
    return m["sudden"] * m["d50_quasistatic"] * (g / m["g"]) * span ** 2 * (m["H"] / H) ** (1 - p)


def empirical_d50(rows, outcome, gaps):
    """The two empirical fits of :func:`cross_validated`, fitted on all of ``rows`` (no
    packing left out), as a D50 at each of ``gaps``: name -> {gap: D50}. Both know D and
    the gap only."""
    D, gap, y, X = _fit_inputs(rows, outcome)
    w = boundary.fit_logistic_features(X, y)
    k, cut = boundary.fit_power_threshold(D, gap, y)
    return {"logistic in ln D, ln gap": {G: float(np.exp(-(w[0] + w[2] * math.log(G)) / w[1])) for G in gaps},
            "threshold on D/gap^k": {G: float(np.exp(cut) * G ** k) for G in gaps}}
