"""Metamodels (pipeline.surrogates) and the fit stage (pipeline.stages.fit).

The references are functions with known values: a smooth function of the five
design variables (the surrogates must predict it on points they did not see),
an exact quadratic (the response surface must reproduce it to rounding), a
smooth function plus a jump across a known boundary (the regime classifier
and the Kriging per regime), and a synthetic responses table whose failed rows
carry NaN and must be left out. The composed metamodels and the fit stage's
regime-aware parts are tested in test_fit.py.
"""
import io

import joblib
import numpy as np
import pandas as pd
import pytest

from pipeline.problems import problem_of
from pipeline.config import FitSection, parse_config
from pipeline.model.parameters import DESIGN_VARIABLES
from pipeline.stages import StageError
from pipeline.surrogates.fitting import fit_metamodels
from pipeline.surrogates import COMPOSED, METAMODELS, make_surrogate, smt
from pipeline.surrogates.classifier import RegimeClassifier

CTX = problem_of(parse_config({}))
LO, HI = CTX.lower, CTX.upper


def designs(n, seed):
    """Random designs in the bounds, n integer (as the sample stage makes them)."""
    rng = np.random.default_rng(seed)
    X = LO + rng.random((n, 5)) * (HI - LO)
    X[:, 4] = rng.integers(int(LO[4]), int(HI[4]) + 1, n)
    return X


def unit(X):
    return (X - LO) / (HI - LO)


def smooth(X):
    """A smooth, non-polynomial function of all five inputs, O(1) values."""
    u = unit(X)
    return 2.0 + np.sin(2 * u[:, 0]) + u[:, 1] ** 2 + np.exp(u[:, 2]) * u[:, 3] + 0.3 * u[:, 4] \
        + 0.5 * np.cos(3 * u[:, 1] * u[:, 4])


def r2(y, p):
    return 1.0 - np.sum((y - p) ** 2) / np.sum((y - np.mean(y)) ** 2)


X_TRAIN, X_TEST = designs(150, 1), designs(400, 2)


@pytest.fixture(scope="module")
def smooth_fits():
    return {name: make_surrogate(name, LO, HI, seed=0).fit(X_TRAIN, smooth(X_TRAIN))
            for name in ("gp", "gp_regimes", "kriging", "rbf", "rbf_regularized")}


@pytest.mark.parametrize("name", ["gp", "gp_regimes", "kriging", "rbf", "rbf_regularized"])
def test_recovers_a_smooth_function_on_unseen_points(smooth_fits, name):
    m = smooth_fits[name]
    p = m.predict(X_TEST)
    assert p.shape == (len(X_TEST),)
    assert r2(smooth(X_TEST), p) > 0.99
    assert m.name == name and m.fit_time_s > 0 and isinstance(m.info, dict)


def test_kriging_reports_its_hyperparameters_and_conditioning(smooth_fits):
    info = smooth_fits["kriging"].info
    assert len(info["theta"]) == 5 and all(t > 0 for t in info["theta"])
    assert np.isfinite(info["condition_number"]) and info["condition_number"] >= 1
    assert info["fallback"] is None and info["attempts"][0]["outcome"] == "ok"


def test_quadratic_is_exact_on_a_quadratic():
    rng = np.random.default_rng(3)
    Q = rng.standard_normal((5, 5))
    b = rng.standard_normal(5)

    def quad(X):  # in natural units: the surrogate's own scaling must not matter
        return 7.0 + X @ b + np.einsum("ij,jk,ik->i", X, Q, X)

    m = make_surrogate("quadratic", LO, HI).fit(X_TRAIN[:40], quad(X_TRAIN[:40]))
    np.testing.assert_allclose(m.predict(X_TEST), quad(X_TEST), rtol=1e-9, atol=1e-9)


def test_log_response_predicts_in_natural_units():
    y = np.exp(3.0 * unit(X_TRAIN)[:, 2] + unit(X_TRAIN)[:, 0])  # exactly linear in log
    m = make_surrogate("quadratic", LO, HI, log_response=True).fit(X_TRAIN, y)
    u = unit(X_TEST)
    np.testing.assert_allclose(m.predict(X_TEST), np.exp(3.0 * u[:, 2] + u[:, 0]), rtol=1e-9)
    with pytest.raises(ValueError, match="y > 0"):
        make_surrogate("rbf", LO, HI, log_response=True).fit(X_TRAIN, y - 2.0)


@pytest.mark.parametrize("name", [m for m in METAMODELS if m not in COMPOSED])
def test_joblib_round_trip_predicts_identically(smooth_fits, name):
    m = smooth_fits.get(name) or make_surrogate(name, LO, HI).fit(X_TRAIN, smooth(X_TRAIN))
    buf = io.BytesIO()
    joblib.dump(m, buf)
    buf.seek(0)
    back = joblib.load(buf)
    np.testing.assert_array_equal(back.predict(X_TEST), m.predict(X_TEST))
    assert back.info == m.info and back.name == name


def test_unknown_name_lists_the_allowed_ones():
    with pytest.raises(ValueError, match="unknown metamodel 'krigin'") as e:
        make_surrogate("krigin", LO, HI)
    for name in METAMODELS:
        assert name in str(e.value)


def test_kriging_falls_back_and_says_so(monkeypatch):
    """Duplicate designs with different responses: no interpolator exists, the fallback must take over."""
    monkeypatch.setattr(smt, "_kriging_attempts",
                        lambda: [("interpolating", {}), ("eval_noise", {"eval_noise": True})])
    X = np.vstack([X_TRAIN[:30], X_TRAIN[:30]])
    y = np.r_[smooth(X_TRAIN[:30]), smooth(X_TRAIN[:30]) + 0.1]
    m = make_surrogate("kriging", LO, HI).fit(X, y)
    assert m.info["fallback"] == "eval_noise"
    assert m.info["attempts"][0]["outcome"] != "ok"
    assert any("same value" in w for w in m.info["warnings"])  # SMT's duplicate-row warning, reported
    assert np.all(np.isfinite(m.predict(X_TEST)))


# ---------------------------------------------------------------------------
# the fit stage
# ---------------------------------------------------------------------------
def synthetic_responses(n=80, n_failed=12, seed=5):
    """A responses table of known functions; some designs failed (NaN responses)."""
    X = designs(n, seed)
    u = unit(X)
    df = pd.DataFrame(X, columns=list(DESIGN_VARIABLES))
    df["n"] = df["n"].astype(np.int64)
    df.insert(0, "sample_id", np.arange(100, 100 + n, dtype=np.int64))
    df["L2"] = 0.15
    df["status"] = "ok"
    df["message"] = ""
    df["f1"] = 3.0 + u[:, 0] + 2.0 * u[:, 2] ** 2 - u[:, 1] * u[:, 4]  # a quadratic
    df["f2"] = 5000.0 + 1000.0 * smooth(X)
    df["max_rms"] = 2.0 + u[:, 3]
    df["feasible"] = True
    df["n_failed"] = 0
    failed = np.random.default_rng(seed).choice(n, n_failed, replace=False)
    df.loc[failed, "status"] = "failed"
    df.loc[failed, ["f1", "f2", "max_rms"]] = np.nan
    df.loc[failed, "n_failed"] = 9
    return df, set(df["sample_id"].to_numpy()[failed])


def section(**kw):
    # the synthetic responses are functions of the five variables, not of the ISU's features (n Dz^2)
    base = dict(candidates=["quadratic", "rbf"], responses=["f1", "f2"], test_fraction=0.25, cv_folds=4, seed=3,
                inputs="design")
    return FitSection(**{**base, **kw})


@pytest.fixture(scope="module")
def fitted():
    df, failed = synthetic_responses()
    return df, failed, fit_metamodels(df, section(), CTX)


def test_fit_excludes_failed_designs_and_validates_on_held_out_ones(fitted):
    df, failed, out = fitted
    usable = len(df) - len(failed)
    n_test = int(np.ceil(0.25 * usable))
    test = out.validation[out.validation["split"] == "test"]
    assert (test["n_eval"] == n_test).all() and (test["n_train"] == usable - n_test).all()
    cv = out.validation[out.validation["split"] == "cv"]
    assert (cv["n_eval"] == usable - n_test).all()  # pooled out-of-fold predictions of the training split
    assert (cv["n_train"] < usable - n_test).all()
    p = out.predictions
    assert not set(p["sample_id"]) & failed
    for (resp, model), g in p.groupby(["response", "model"]):
        test_ids = set(g.loc[g["split"] == "test", "sample_id"])
        train_ids = set(g.loc[g["split"] == "train", "sample_id"])
        assert len(test_ids) == n_test
        assert not test_ids & train_ids
    # the test scores are those of the test-split predictions, recomputed here
    for (resp, model), g in p[p["split"] == "test"].groupby(["response", "model"]):
        row = test[(test["response"] == resp) & (test["model"] == model)].iloc[0]
        assert row["r2"] == pytest.approx(r2(g["actual"].to_numpy(), g["predicted"].to_numpy()), rel=1e-9)
        assert row["rmse"] == pytest.approx(np.sqrt(np.mean((g["actual"] - g["predicted"]) ** 2)), rel=1e-9)


def test_fit_selects_the_model_that_fits(fitted):
    df, failed, out = fitted
    assert out.selection["f1"]["model"] == "quadratic"  # f1 is exactly quadratic
    assert out.selection["f1"]["r2_test"] > 0.999999
    # f2 is not a quadratic: whatever wins, it beats the other on the CV of the training split (fit.select_by)
    cv = out.validation[out.validation["split"] == "cv"].set_index(["response", "model"])
    other = {"quadratic": "rbf", "rbf": "quadratic"}[out.selection["f2"]["model"]]
    assert cv.loc[("f2", out.selection["f2"]["model"]), "r2"] >= cv.loc[("f2", other), "r2"]
    sel = out.validation[out.validation["selected"]]
    assert sorted(set(zip(sel["response"], sel["model"]))) == sorted((r, s["model"]) for r, s in out.selection.items())
    for s in out.selection.values():
        assert all(isinstance(s[k], float) for k in ("r2_test", "rmse_test", "r2_cv", "rmse_cv"))


def test_fit_refits_the_selected_model_on_all_usable_designs(fitted):
    df, failed, out = fitted
    ok = df[df["status"] == "ok"]
    m = out.models["f1"]
    assert m.name == "quadratic" and m.n_train == len(ok)
    X = ok[list(DESIGN_VARIABLES)].to_numpy(float)
    np.testing.assert_allclose(m.predict(X), ok["f1"], rtol=1e-9)


def test_fit_by_rmse_and_reproducible():
    df, _ = synthetic_responses(seed=8)
    a = fit_metamodels(df, section(criterion="rmse", responses=["max_rms"], select_by="test"), CTX)
    b = fit_metamodels(df, section(criterion="rmse", responses=["max_rms"], select_by="test"), CTX)
    pd.testing.assert_frame_equal(a.validation.drop(columns=["fit_time_s", "info"]),
                                  b.validation.drop(columns=["fit_time_s", "info"]))
    test = a.validation[a.validation["split"] == "test"]
    assert a.selection["max_rms"]["model"] == test.loc[test["rmse"].idxmin(), "model"]


def test_fit_refuses_too_few_usable_designs():
    df, _ = synthetic_responses(n=14, n_failed=6)
    with pytest.raises(StageError, match="only 8 usable designs"):
        fit_metamodels(df, section(), CTX)


# -- a Kriging per stop-contact regime ---------------------------------------

def two_regimes(X):
    """A smooth response plus a jump of 8 where a quadratic boundary in (Dz, n) is crossed."""
    u = unit(X)
    on = (u[:, 2] - 0.5) ** 2 + 0.6 * u[:, 4] < 0.45
    return smooth(X) + 8.0 * on, on


def test_regime_kriging_follows_a_jump_that_one_kriging_smears():
    y, on = two_regimes(X_TRAIN_BIG)
    yt, on_t = two_regimes(X_TEST)
    one = make_surrogate("kriging", LO, HI, seed=0).fit(X_TRAIN_BIG, y)
    two = make_surrogate("kriging_regimes", LO, HI, seed=0).fit(X_TRAIN_BIG, y, regime=on)
    assert two.info["regimes"] == 2 and two.info["designs_per_regime"] == [int((~on).sum()), int(on.sum())]
    assert r2(yt, two.predict(X_TEST)) > 0.97
    # away from the boundary the classifier is right and each Kriging sees a smooth function,
    # while one Kriging carries the jump's ripples into both sides
    u = unit(X_TEST)
    far = np.abs((u[:, 2] - 0.5) ** 2 + 0.6 * u[:, 4] - 0.45) > 0.1
    rmse = lambda m: np.sqrt(np.mean((m.predict(X_TEST[far]) - yt[far]) ** 2))
    assert rmse(two) < 0.5 * rmse(one)
    assert np.all(np.abs(two.predict(X_TEST[far]) - yt[far]) < 1.0)
    buf = io.BytesIO()
    joblib.dump(two, buf)
    buf.seek(0)
    np.testing.assert_array_equal(joblib.load(buf).predict(X_TEST), two.predict(X_TEST))


def test_regime_kriging_without_labels_or_with_one_regime_is_one_kriging():
    y = smooth(X_TRAIN)
    for regime in (None, np.zeros(len(y), bool), np.arange(len(y)) < 5):
        m = make_surrogate("kriging_regimes", LO, HI, seed=0).fit(X_TRAIN, y, regime=regime)
        assert m.info["regimes"] == 1
        ref = make_surrogate("kriging", LO, HI, seed=0).fit(X_TRAIN, y)
        assert r2(smooth(X_TEST), m.predict(X_TEST)) == pytest.approx(r2(smooth(X_TEST), ref.predict(X_TEST)),
                                                                        abs=0.01)


def test_regime_labels_must_match_the_designs():
    with pytest.raises(ValueError, match="regime"):
        make_surrogate("kriging_regimes", LO, HI).fit(X_TRAIN, smooth(X_TRAIN), regime=np.zeros(3, bool))


X_TRAIN_BIG = designs(300, 5)


# -- the scikit-learn Kriging: fast, refits from its hyperparameters ----------------------

def test_the_fast_kriging_is_as_accurate_as_smts_on_a_smooth_function(smooth_fits):
    """Tolerance: R^2 on 400 unseen designs within 0.002 of SMT KRG's (both ~0.999)."""
    y = smooth(X_TEST)
    fast, slow = smooth_fits["gp"], smooth_fits["kriging"]
    assert r2(y, fast.predict(X_TEST)) >= r2(y, slow.predict(X_TEST)) - 0.002
    info = fast.info
    assert len(info["length_scale"]) == 5 and info["fallback"] is None and info["attempts"][0]["outcome"] == "ok"
    assert np.isfinite(info["condition_number"]) and info["condition_number"] >= 1
    std = fast.predict_std(X_TEST)
    assert np.all(std > 0) and np.mean(np.abs(fast.predict(X_TEST) - y)) < 3 * np.mean(std)


def test_cv_with_the_fits_hyperparameters_matches_cv_that_reoptimises_them():
    """The fit stage's fast CV (fixed hyperparameters) against a full search per fold: R^2 within 0.005."""
    from sklearn.model_selection import KFold

    y = smooth(X_TRAIN)
    first = make_surrogate("gp", LO, HI, seed=0).fit(X_TRAIN, y)
    oof = {mode: np.empty(len(y)) for mode in ("fixed", "search")}
    for tr, te in KFold(5, shuffle=True, random_state=0).split(X_TRAIN):
        for mode in oof:
            oof[mode][te] = first.refit(X_TRAIN[tr], y[tr], hyperparameters=mode).predict(X_TRAIN[te])
    assert r2(y, oof["fixed"]) > 0.99
    assert abs(r2(y, oof["fixed"]) - r2(y, oof["search"])) < 0.005


def test_refit_modes():
    y = smooth(X_TRAIN)
    m = make_surrogate("gp", LO, HI, seed=0).fit(X_TRAIN, y)
    same = m.refit(X_TRAIN, y, hyperparameters="fixed")
    np.testing.assert_allclose(same.predict(X_TEST), m.predict(X_TEST), rtol=1e-10)
    np.testing.assert_array_equal(same.hyperparameters(), m.hyperparameters())
    warm = m.refit(X_TRAIN, y, hyperparameters="warm")
    assert warm.info["refit"] == "warm" and np.allclose(warm.hyperparameters(), m.hyperparameters(), atol=0.05)
    q = make_surrogate("quadratic", LO, HI).fit(X_TRAIN, y).refit(X_TRAIN[:50], y[:50])
    assert q.n_train == 50 and q.info["refit"].startswith("search")
    with pytest.raises(ValueError, match="hyperparameters='hot'"):
        m.refit(X_TRAIN, y, hyperparameters="hot")


def test_the_fast_kriging_falls_back_and_says_so():
    """Pure noise: the first start's optimum explains nothing; further starts are tried and recorded."""
    y = np.random.default_rng(0).standard_normal(len(X_TRAIN))
    m = make_surrogate("gp", LO, HI, seed=0).fit(X_TRAIN, y)
    outcomes = [a["outcome"] for a in m.info["attempts"]]
    assert len(outcomes) > 1 and outcomes[0].startswith("degenerate optimum")
    assert m.info["fallback"] == m.info["attempts"][-1]["start"] or all(o != "ok" for o in outcomes)
    assert np.all(np.isfinite(m.predict(X_TEST)))


# -- the regime classifier and a Kriging per regime ------------------------------------

def test_the_regime_classifier_learns_a_two_regime_boundary():
    _, on = two_regimes(X_TRAIN_BIG)
    _, on_t = two_regimes(X_TEST)
    clf = RegimeClassifier(LO, HI, seed=0).fit(X_TRAIN_BIG, on)
    p = clf.predict_proba(X_TEST)
    u = unit(X_TEST)
    margin = (u[:, 2] - 0.5) ** 2 + 0.6 * u[:, 4] - 0.45
    far = np.abs(margin) > 0.1
    assert np.all((p[far] > 0.5) == on_t[far])  # away from the boundary: never wrong
    assert np.mean((p > 0.5) == on_t) > 0.95
    assert clf.C_ in (1.0, 10.0, 100.0, 1000.0)


@pytest.mark.parametrize("choice", [("log", 1, 1000.0), ("unit", 2, 10.0), None])
def test_the_regime_classifiers_probability_is_scikit_learns_pipeline(choice):
    """predict_proba writes the fitted pipeline out; scikit-learn's own predict_proba is the reference."""
    _, on = two_regimes(X_TRAIN_BIG)
    clf = RegimeClassifier(LO, HI, seed=0).fit(X_TRAIN_BIG, on, choice)
    reference = clf.model_.predict_proba(clf._features(X_TEST, clf.space_))[:, 1]
    assert np.abs(clf.predict_proba(X_TEST) - reference).max() < 1e-12
    assert np.abs(clf.predict_proba(X_TEST[:1]) - reference[:1]).max() < 1e-12  # one design


def test_gp_regimes_follows_a_jump_and_says_how_sure_it_is():
    y, on = two_regimes(X_TRAIN_BIG)
    yt, on_t = two_regimes(X_TEST)
    one = make_surrogate("gp", LO, HI, seed=0).fit(X_TRAIN_BIG, y)
    two = make_surrogate("gp_regimes", LO, HI, seed=0, regime_reading="expected").fit(X_TRAIN_BIG, y, regime=on)
    assert two.info["regimes"] == 2 and two.info["designs_per_regime"] == [int((~on).sum()), int(on.sum())]
    assert r2(yt, two.predict(X_TEST)) > 0.93
    # the likelier regime's value: the full jump where the classifier errs, so a lower R^2 overall
    likeliest = make_surrogate("gp_regimes", LO, HI, seed=0).fit(X_TRAIN_BIG, y, regime=on)
    assert 0.9 < r2(yt, likeliest.predict(X_TEST)) < r2(yt, two.predict(X_TEST))
    # away from the boundary each side is smooth and modelled as such; one Kriging carries the jump's ripples
    u = unit(X_TEST)
    far = np.abs((u[:, 2] - 0.5) ** 2 + 0.6 * u[:, 4] - 0.45) > 0.1
    rmse = lambda m: np.sqrt(np.mean((m.predict(X_TEST[far]) - yt[far]) ** 2))
    assert rmse(two) < 0.2 * rmse(one) and np.all(np.abs(two.predict(X_TEST[far]) - yt[far]) < 0.5)
    p = two.predict_proba_regime(X_TEST)
    assert np.mean((p > 0.5) == on_t) > 0.95
    assert np.all(np.isfinite(two.predict_std(X_TEST)))
    buf = io.BytesIO()
    joblib.dump(two, buf)
    buf.seek(0)
    np.testing.assert_array_equal(joblib.load(buf).predict(X_TEST), two.predict(X_TEST))


def test_regime_readings_likeliest_takes_one_regimes_value_expected_mixes_them():
    """likeliest = the likelier regime's Kriging; expected = p stop + (1 - p) calm, the same fits and probability."""
    y, on = two_regimes(X_TRAIN_BIG)
    likeliest = make_surrogate("gp_regimes", LO, HI, seed=0).fit(X_TRAIN_BIG, y, regime=on)
    expected = make_surrogate("gp_regimes", LO, HI, seed=0, regime_reading="expected").fit(X_TRAIN_BIG, y, regime=on)
    assert likeliest.regime_reading == "likeliest" and likeliest.clone().regime_reading == "likeliest"
    assert expected.clone().regime_reading == "expected"
    calm, stop, p, _, _ = likeliest.part_.regime_predictions(X_TEST)
    np.testing.assert_allclose(likeliest.predict(X_TEST), np.where(p > 0.5, stop, calm), rtol=1e-12)
    np.testing.assert_allclose(expected.predict(X_TEST), p * stop + (1 - p) * calm, rtol=1e-12)
    unsure = (p > 0.1) & (p < 0.9)
    assert unsure.any() and np.all(likeliest.predict_std(X_TEST)[unsure] > 0)
    with pytest.raises(ValueError, match="regime_reading 'median'; allowed: likeliest, expected"):
        make_surrogate("gp_regimes", LO, HI, regime_reading="median")


def test_the_fast_krigings_mean_is_scikit_learns(smooth_fits):
    m = smooth_fits["gp"]
    np.testing.assert_allclose(m.predict(X_TEST), m.y_mean_ + m.y_std_ * m.gp_.predict(unit(X_TEST)), rtol=1e-12)


def test_the_fast_krigings_deviation_is_scikit_learns_and_one_pass_gives_both(smooth_fits):
    m = smooth_fits["gp"]
    mean, std = m.gp_.predict(unit(X_TEST), return_std=True)
    y, s = m.predict_mean_std(X_TEST)
    np.testing.assert_allclose(s, m.y_std_ * std, rtol=1e-10)
    np.testing.assert_array_equal(y, m.predict(X_TEST))
    np.testing.assert_array_equal(s, m.predict_std(X_TEST))


@pytest.mark.parametrize("reading", ["likeliest", "expected"])
def test_a_regime_models_one_pass_gives_its_prediction_probability_and_deviation(reading):
    """predict_with_regime, the optimizer's one call, equals predict, predict_proba_regime and predict_std."""
    y, on = two_regimes(X_TRAIN_BIG)
    m = make_surrogate("gp_regimes", LO, HI, seed=0, regime_reading=reading).fit(X_TRAIN_BIG, y, regime=on)
    mean, p, std = m.predict_with_regime(X_TEST, with_std=True)
    np.testing.assert_array_equal(mean, m.predict(X_TEST))
    np.testing.assert_array_equal(p, m.predict_proba_regime(X_TEST))
    np.testing.assert_array_equal(std, m.predict_std(X_TEST))
    fast = m.predict_with_regime(X_TEST)
    np.testing.assert_array_equal(fast[0], mean)
    np.testing.assert_array_equal(fast[1], p)
    assert fast[2] is None


def test_the_predicted_study_reads_one_pass_as_the_separate_calls(smooth_fits):
    """SurrogateStudy: the lower confidence bounds and the regime margin from one pass per metamodel equal
    the predictions, deviations and probabilities asked for one by one."""
    from pipeline.moo.predicted import SurrogateStudy

    y, on = two_regimes(X_TRAIN_BIG)
    f1 = make_surrogate("gp_regimes", LO, HI, seed=0).fit(X_TRAIN_BIG, y, regime=on)
    f2 = smooth_fits["gp"]
    study = SurrogateStudy({"f1": f1, "f2": f2}, CTX, optimism=1.5, max_stop_probability=0.3)
    out = study.evaluate(X_TEST)
    np.testing.assert_array_equal(out["f1"], f1.predict(X_TEST) - 1.5 * f1.predict_std(X_TEST))
    np.testing.assert_array_equal(out["f2"], f2.predict(X_TEST) - 1.5 * f2.predict_std(X_TEST))
    np.testing.assert_array_equal(out["G"][:, -1], f1.predict_proba_regime(X_TEST) - 0.3)
    plain = SurrogateStudy({"f1": f1, "f2": f2}, CTX).evaluate(X_TEST)
    np.testing.assert_array_equal(plain["f1"], f1.predict(X_TEST))
