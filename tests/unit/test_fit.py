"""The fit stage with the regime-aware metamodels: composed responses, their CV, refits, settings.

The reference is a synthetic study of two conditions whose per-condition
values are known functions, smooth but for a jump where a design "rides a
stop": by 8 in condition 1 (a straight boundary in Dz and L1), by 4 in
condition 2 (another boundary, in Dd and L3), so that the design-level label
(either stop) does not tell the regime of each condition. f1, f2 and
max_rms are composed from them by hand (for two values the population
deviation is half their distance), not by the code under test.
"""
import json

import numpy as np
import pandas as pd
import pytest

from pipeline.problems.isu import StudyFormula
from pipeline.problems import problem_of
from pipeline.config import ConfigError, FitSection, parse_config
from pipeline.model.parameters import DESIGN_VARIABLES
from pipeline.stages import StageError
from pipeline.surrogates.fitting import fit_metamodels, refit, split_designs, usable_designs
from pipeline.surrogates import ConditionData, Composition, make_surrogate

CTX = problem_of(parse_config({"study": {"temperatures_C": [20.0], "frequencies_Hz": [1.0, 2.0]}}))
LO, HI = CTX.lower, CTX.upper
LAMBDA = CTX.study.robustness_weight


def designs(n, seed):
    rng = np.random.default_rng(seed)
    X = LO + rng.random((n, 5)) * (HI - LO)
    X[:, 4] = rng.integers(int(LO[4]), int(HI[4]) + 1, n)
    return X


def unit(X):
    return (X - LO) / (HI - LO)


def conditions(X):
    """Per-condition values (n, 2) and stop flags (n, 2)."""
    u = unit(X)
    on = np.column_stack([u[:, 2] > 0.45 + 0.3 * u[:, 0], u[:, 3] > 0.6 + 0.2 * u[:, 1]])
    c1 = 1.0 + 0.5 * np.sin(2 * u[:, 0]) + 0.4 * u[:, 3] + 8.0 * on[:, 0]
    c2 = 2.0 + u[:, 1] ** 2 + 0.5 * np.exp(u[:, 2]) * u[:, 3] + 4.0 * on[:, 1]
    return np.column_stack([c1, c2]), on


def f1_by_hand(V):
    a, b = V[:, 0], V[:, 1]
    return (a + b) / 2 + LAMBDA * np.abs(a - b) / 2  # mean + lambda sigma of two values


def responses(n=320, seed=3):
    X = designs(n, seed)
    V, on = conditions(X)
    df = pd.DataFrame(X, columns=list(DESIGN_VARIABLES))
    df["n"] = df["n"].astype(np.int64)
    df.insert(0, "sample_id", np.arange(n, dtype=np.int64))
    df["status"] = "ok"
    df["f1"] = f1_by_hand(V)
    df["max_rms"] = V.max(axis=1)
    df["f2"] = 1000.0 * V.max(axis=1)  # side forces: 1000 x the values
    for j, label in enumerate(("T20_f1", "T20_f2")):
        df[f"rms_{label}"] = V[:, j]
        df[f"side_{label}"] = 1000.0 * V[:, j]
        df[f"stop_{label}"] = on[:, j]
    df["stop_contact"] = on.any(axis=1)
    return df


def section(**kw):
    # the synthetic conditions are functions of the five variables, not of the ISU's features (n Dz^2)
    base = dict(candidates=["gp_composed", "gp"], responses=["f1", "max_rms"], test_fraction=0.25, cv_folds=4, seed=3,
                inputs="design")
    return FitSection(**{**base, **kw})


def r2(y, p):
    return 1.0 - np.sum((y - p) ** 2) / np.sum((y - np.mean(y)) ** 2)


@pytest.fixture(scope="module")
def study():
    df = responses()
    return df, fit_metamodels(df, section(candidates=["gp_composed", "gp_regimes", "gp"],
                                          responses=["f1", "max_rms", "f2"]), CTX)


def composed(response="f1", seed=0, reading=None):
    quantity = "side" if response == "f2" else "rms"
    return make_surrogate("gp_composed", LO, HI, seed=seed, composition=Composition(response, quantity, StudyFormula(response, quantity, CTX.study)),
                          regime_reading=reading)


# -- the composite ----------------------------------------------------------------------

def test_the_composite_predicts_its_parts_composed():
    """By hand on a tiny problem: two smooth conditions, no regimes; the parts are plain Kriging fits."""
    X = designs(40, 11)
    V, _ = conditions(X)
    V -= np.array([8.0, 4.0]) * conditions(X)[1]  # without their jumps: one regime each
    m = composed("f1").fit(X, f1_by_hand(V), conditions=ConditionData(V, None, ("a", "b")))
    Xq = designs(25, 12)
    a = make_surrogate("gp", LO, HI, seed=0).fit(X, V[:, 0]).predict(Xq)
    b = make_surrogate("gp", LO, HI, seed=0).fit(X, V[:, 1]).predict(Xq)
    means, proba = m.predict_conditions(Xq)
    np.testing.assert_allclose(means, np.column_stack([a, b]), rtol=1e-6)
    np.testing.assert_allclose(m.predict(Xq), (a + b) / 2 + LAMBDA * np.abs(a - b) / 2, rtol=1e-6)
    assert np.all(proba == 0) and np.all(m.predict_proba_regime(Xq) == 0)
    worst = composed("max_rms").fit(X, V.max(axis=1), conditions=ConditionData(V, None, ("a", "b")))
    np.testing.assert_allclose(worst.predict(Xq), np.maximum(a, b), rtol=1e-6)


def test_the_composite_is_the_expected_response_over_the_regimes():
    """Condition 1 stops with the classifier's probability p, condition 2 has one regime:
    f1 = p f1(stop_1, c_2) + (1 - p) f1(calm_1, c_2)."""
    X = designs(160, 13)
    V, on = conditions(X)
    V[:, 1] -= 4.0 * on[:, 1]
    on[:, 1] = False  # condition 2 in one regime
    m = composed("f1", reading="expected").fit(X, f1_by_hand(V), conditions=ConditionData(V, on, ("a", "b")))
    part = m.parts_[0]
    assert m.info["conditions"]["a"]["regimes"] == 2 and m.info["conditions"]["b"]["regimes"] == 1
    Xq = designs(50, 14)
    p = part.classifier.predict_proba(Xq)
    calm, stop = (g.predict(Xq) for g in part.models)
    b = m.parts_[1].models[0].predict(Xq)
    expected = p * f1_by_hand(np.column_stack([stop, b])) + (1 - p) * f1_by_hand(np.column_stack([calm, b]))
    np.testing.assert_allclose(m.predict(Xq), expected, rtol=1e-9)
    means, proba = m.predict_conditions(Xq)
    np.testing.assert_allclose(means[:, 0], p * stop + (1 - p) * calm, rtol=1e-9)
    np.testing.assert_allclose(proba[:, 0], p)
    np.testing.assert_allclose(m.predict_proba_regime(Xq), p)
    std = m.predict_std(Xq)
    assert std.shape == (50,) and np.all(std >= 0) and np.all(np.isfinite(std))
    # the default reading: the likelier regime of each condition, composed
    m.set_params(regime_reading="likeliest")  # a reading of the same fit
    likeliest = f1_by_hand(np.column_stack([np.where(p > 0.5, stop, calm), b]))
    np.testing.assert_allclose(m.predict(Xq), likeliest, rtol=1e-9)
    np.testing.assert_allclose(m.predict_conditions(Xq)[0][:, 0], np.where(p > 0.5, stop, calm), rtol=1e-9)


def test_regimes_of_the_conditions_are_drawn_together():
    """Two conditions that stop with p1 <= p2: the stop at 1 comes with the stop at 2 (one latent draw)."""
    comp = Composition("f1", "rms", StudyFormula("f1", "rms", CTX.study))
    m = composed("f1")
    calm, stop = np.array([[1.0, 2.0]]), np.array([[9.0, 7.0]])
    P = np.array([[0.3, 0.6]])
    mean, var = m._expected(calm, stop, P)
    cases = {"both": comp(np.array([[9.0, 7.0]])), "second": comp(np.array([[1.0, 7.0]])),
             "none": comp(np.array([[1.0, 2.0]]))}
    by_hand = 0.3 * cases["both"] + 0.3 * cases["second"] + 0.4 * cases["none"]
    np.testing.assert_allclose(mean, by_hand, rtol=1e-12)
    np.testing.assert_allclose(var, 0.3 * cases["both"] ** 2 + 0.3 * cases["second"] ** 2
                               + 0.4 * cases["none"] ** 2 - by_hand ** 2, rtol=1e-9)
    # likeliest: the draw u = 0.5 (condition 2 stops, condition 1 does not); the spread of the draws about it
    mean, var = m._expected(calm, stop, P, "likeliest")
    np.testing.assert_allclose(mean, cases["second"], rtol=1e-12)
    np.testing.assert_allclose(var, 0.3 * (cases["both"] - cases["second"]) ** 2
                               + 0.4 * (cases["none"] - cases["second"]) ** 2, rtol=1e-9)


def test_the_composite_refuses_a_response_its_values_do_not_compose():
    X = designs(30, 15)
    V, _ = conditions(X)
    from pipeline.surrogates import SurrogateFitError

    with pytest.raises(SurrogateFitError, match="differs from the responses table"):
        composed("f1").fit(X, V.mean(axis=1), conditions=ConditionData(V, None, ("a", "b")))
    with pytest.raises(SurrogateFitError, match="needs the per-condition"):
        composed("f1").fit(X, f1_by_hand(V))


# -- the fit stage ----------------------------------------------------------------------

def test_cv_of_the_composite_is_scored_on_f1(study):
    """The cv row is the pooled out-of-fold R^2 of f1 itself, recomputed here from the folds."""
    df, out = study
    data = usable_designs(df, ["f1", "max_rms"], False)
    train, test, folds = split_designs(len(data), section())
    X, y = data[list(DESIGN_VARIABLES)].to_numpy(float), data["f1"].to_numpy(float)
    V = data[["rms_T20_f1", "rms_T20_f2"]].to_numpy(float)
    R = data[["stop_T20_f1", "stop_T20_f2"]].to_numpy(bool)
    first = composed("f1", seed=section().seed).fit(X[train], y[train], conditions=ConditionData(V[train], R[train], ("T20_f1", "T20_f2")))
    oof = np.empty(len(y))
    for tr, te in folds:
        oof[te] = first.refit(X[tr], y[tr], conditions=ConditionData(V[tr], R[tr], ("T20_f1", "T20_f2")),
                              hyperparameters="fixed").predict(X[te])
    val = out.validation.set_index(["response", "model", "split"])
    assert val.loc[("f1", "gp_composed", "cv"), "r2"] == pytest.approx(r2(y[train], oof[train]), rel=1e-9)
    pred = out.predictions[(out.predictions["model"] == "gp_composed") & (out.predictions["response"] == "f1")]
    np.testing.assert_allclose(pred.loc[pred["split"] == "test", "actual"], y[test])  # scored against f1
    # the jumps are in the classifiers, not smeared by one Kriging, nor mixed up by one design-level label
    for resp in ("f1", "max_rms", "f2"):
        for other in ("gp", "gp_regimes"):
            assert val.loc[(resp, "gp_composed", "cv"), "r2"] > val.loc[(resp, other, "cv"), "r2"] + 0.03
        assert val.loc[(resp, "gp_composed", "cv"), "r2"] > 0.93
        assert out.selection[resp]["model"] == "gp_composed"


def test_f1_and_max_rms_share_their_per_condition_fits(study):
    df, out = study
    info = json.loads(out.validation.query("response == 'max_rms' and model == 'gp_composed' and split == 'test'")
                      ["info"].iloc[0])
    assert info["shared_fit"] is True and info["conditions_from"] == "per-condition stop labels"
    assert out.models["f1"].parts_[0] is out.models["max_rms"].parts_[0]


def test_the_final_model_is_refit_on_every_design_and_reproducible():
    df = responses(n=120)
    one, two = (fit_metamodels(df, section(candidates=["gp_composed"], responses=["f1"]), CTX) for _ in range(2))
    cols = ["response", "model", "split", "r2", "rmse", "selected"]
    pd.testing.assert_frame_equal(one.validation[cols], two.validation[cols])
    X = df[list(DESIGN_VARIABLES)].to_numpy(float)
    assert one.models["f1"].n_train == len(df)
    np.testing.assert_array_equal(one.models["f1"].predict(X), two.models["f1"].predict(X))


def test_without_per_condition_columns_the_composite_says_why_and_another_wins():
    df = responses(n=120).drop(columns=["rms_T20_f1", "rms_T20_f2"])
    out = fit_metamodels(df, section(responses=["f1"]), CTX)
    row = out.validation.query("model == 'gp_composed' and split == 'test'").iloc[0]
    assert np.isnan(row["r2"]) and "no per-condition rms columns" in row["info"]
    assert out.selection["f1"]["model"] == "gp"


def test_without_stop_labels_per_condition_the_design_label_serves_every_condition():
    df = responses(n=120).drop(columns=["stop_T20_f1", "stop_T20_f2"])
    out = fit_metamodels(df, section(responses=["f1"], candidates=["gp_composed"]), CTX)
    info = json.loads(out.validation.query("split == 'test'")["info"].iloc[0])
    assert info["conditions_from"].startswith("stop_contact for every condition")


def test_f2_composes_the_side_forces_and_gp_regimes_needs_no_columns(study):
    df, out = study
    info = json.loads(out.validation.query("response == 'f2' and model == 'gp_composed' and split == 'test'")
                      ["info"].iloc[0])
    assert info["quantity"] == "side" and info["shared_fit"] is False
    df = responses(n=120).drop(columns=["side_T20_f1", "side_T20_f2"])
    out = fit_metamodels(df, section(responses=["f2"], candidates=["gp_composed", "gp_regimes"]), CTX)
    assert out.selection["f2"]["model"] == "gp_regimes" and np.isfinite(out.selection["f2"]["r2_cv"])
    p = out.models["f2"].predict_proba_regime(designs(30, 21))
    assert np.all((p >= 0) & (p <= 1))


def test_refit_keeps_the_kinds_and_reuses_their_hyperparameters(study):
    df, out = study
    more = responses(n=350, seed=3)  # the same designs plus 30 new ones
    warm = refit(out, more, section(), CTX)
    fixed = refit(out.models, more, section(), CTX, hyperparameters="fixed")
    assert set(warm.models) == {"f1", "max_rms", "f2"} and (warm.validation["split"] == "refit").all()
    for resp, m in warm.models.items():
        assert m.name == out.models[resp].name and m.n_train == 350
        assert warm.selection[resp]["n_train"] == 350 and warm.selection[resp]["model"] == m.name
    composite = "f1"
    old, new = out.models[composite].hyperparameters(), fixed.models[composite].hyperparameters()
    np.testing.assert_array_equal(old[1]["gp"][0], new[1]["gp"][0])  # fixed: the kernel is kept
    X = designs(200, 22)
    V, _ = conditions(X)
    assert r2(f1_by_hand(V), warm.models["f1"].predict(X)) > 0.95
    assert fixed.models[composite].info["refit"] == "fixed"


def test_too_few_designs_and_bad_settings_say_what_to_change():
    with pytest.raises(StageError, match="only 8 usable designs"):
        fit_metamodels(responses(n=8), section(), CTX)


@pytest.mark.parametrize("raw, words", [
    ({"fit": {"cv_hyperparameters": "frozen"}}, ["fit.cv_hyperparameters='frozen'", "fixed", "warm", "search"]),
    ({"fit": {"final_hyperparameters": 1}}, ["fit.final_hyperparameters=1", "warm"]),
    ({"fit": {"select_by": "train"}}, ["fit.select_by='train'", "cv", "test"]),
    ({"fit": {"candidates": ["gp", "gp"]}}, ["fit.candidates", "at most once"]),
    ({"fit": {"candidates": ["gp_composite"]}}, ["fit.candidates.0='gp_composite'", "gp_composed"]),
    ({"fit": {"candidates": []}}, ["fit.candidates", "at least 1"]),
])
def test_bad_fit_settings_give_one_line_errors(raw, words):
    with pytest.raises(ConfigError) as e:
        parse_config(raw)
    msg = str(e.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, msg
