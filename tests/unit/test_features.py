"""Metamodels on a problem's features (pipeline.problem.Features, pipeline.surrogates.featured).

The ISU's model sees n and Dz only as the total orifice area n Dz^2 (MODEL.md
Eq. 31; the invariant itself is tested on the full model in test_ride.py), so
its metamodels are fitted on (L1, L3, Dz sqrt(n / 2), Dd). The references:
designs of equal area map to one feature point; a function of the area is
learnt far better on the features than on the variables; the wrapper is the
inner model on the mapped designs, to rounding, through refits, regime
probabilities and a joblib round trip; the fit stage wraps its candidates
only when asked.
"""
import io

import joblib
import numpy as np
import pytest

from pipeline.config import FitSection
from pipeline.problem import Features, problem_features
from pipeline.surrogates import make_surrogate
from pipeline.surrogates.featured import OnFeatures
from pipeline.surrogates.fitting import _new

from test_surrogates import CTX, HI, LO, designs  # random designs in the paper's bounds, n integer

FEATURES = CTX.features


def of_area(X):
    """A smooth function of L1, L3, the total orifice area n Dz^2 and Dd, O(1) values."""
    area = X[:, 4] * X[:, 2] ** 2 / (HI[4] * HI[2] ** 2)
    u = (X - LO) / (HI - LO)
    return 1.0 + np.sin(2.0 * u[:, 0]) + u[:, 1] ** 2 + np.exp(-4.0 * area) * (1.0 + u[:, 3])


def test_designs_of_equal_total_orifice_area_are_one_feature_point():
    X = designs(50, 1)
    Y = X.copy()
    Y[:, 4] = np.where(X[:, 4] == 2, 4, 2)  # another level of n ...
    Y[:, 2] = X[:, 2] * np.sqrt(X[:, 4] / Y[:, 4])  # ... with Dz of the same total area
    np.testing.assert_allclose(FEATURES(Y), FEATURES(X), rtol=1e-13)
    assert not np.allclose(FEATURES(X[:, [0, 1, 2, 3, 4]] * [1, 1, 1.01, 1, 1]), FEATURES(X))


def test_the_feature_bounds_hold_every_design_and_are_reached():
    Z = FEATURES(designs(2000, 2))
    lo, hi = np.array(FEATURES.lower), np.array(FEATURES.upper)
    assert np.all(Z >= lo - 1e-15) and np.all(Z <= hi + 1e-15)
    corners = np.array([LO, HI])  # the smallest and the largest area: n and Dz at their bounds together
    np.testing.assert_allclose(FEATURES(corners), [lo, hi], rtol=1e-13)
    assert FEATURES.names == ("L1", "L3", "Dz_eq", "Dd")
    assert problem_features(CTX) is FEATURES


def test_features_refuse_inconsistent_bounds_and_shapes():
    with pytest.raises(ValueError, match="one lower and one upper"):
        Features(("a", "b"), (0.0,), (1.0, 2.0), function=lambda X: X)
    with pytest.raises(ValueError, match="feature b: lower bound 3"):
        Features(("a", "b"), (0.0, 3.0), (1.0, 2.0), function=lambda X: X)
    bad = Features(("a",), (0.0,), (1.0,), function=lambda X: X)
    with pytest.raises(ValueError, match=r"got shape \(4, 5\)"):
        bad(designs(4, 3))


def test_a_function_of_the_area_is_learnt_better_on_the_features():
    X, Xq = designs(120, 4), designs(400, 5)
    y, yq = of_area(X), of_area(Xq)
    on_design = make_surrogate("gp", LO, HI, seed=0).fit(X, y)
    on_features = OnFeatures(make_surrogate("gp", FEATURES.lower, FEATURES.upper, seed=0), FEATURES).fit(X, y)
    rmse = {k: float(np.sqrt(np.mean((m.predict(Xq) - yq) ** 2))) for k, m in
            (("design", on_design), ("features", on_features))}
    assert rmse["features"] < 0.5 * rmse["design"], rmse


def test_the_wrapper_is_its_model_on_the_features():
    X, Xq = designs(80, 6), designs(50, 7)
    y = of_area(X)
    inner = make_surrogate("gp", FEATURES.lower, FEATURES.upper, seed=0).fit(FEATURES(X), y)
    m = OnFeatures(make_surrogate("gp", FEATURES.lower, FEATURES.upper, seed=0), FEATURES).fit(X, y)
    np.testing.assert_allclose(m.predict(Xq), inner.predict(FEATURES(Xq)), rtol=1e-12)
    assert m.name == "gp" and m.n_train == 80 and m.info == inner.info
    # a refit is wrapped too and equals the inner model's refit
    r = m.refit(X[:60], y[:60], hyperparameters="fixed")
    assert isinstance(r, OnFeatures)
    np.testing.assert_allclose(r.predict(Xq), inner.refit(FEATURES(X[:60]), y[:60], hyperparameters="fixed")
                               .predict(FEATURES(Xq)), rtol=1e-12)
    # stored and read back (the metamodels artifact) it predicts the same
    buf = io.BytesIO()
    joblib.dump(m, buf)
    buf.seek(0)
    np.testing.assert_array_equal(joblib.load(buf).predict(Xq), m.predict(Xq))


def test_regime_probabilities_are_read_on_the_features():
    X, Xq = designs(150, 8), designs(60, 9)
    y = of_area(X)
    stop = X[:, 4] * X[:, 2] ** 2 < 0.4 * HI[4] * HI[2] ** 2  # a regime of the area
    m = OnFeatures(make_surrogate("gp_regimes", FEATURES.lower, FEATURES.upper, seed=0), FEATURES).fit(
        X, y, regime=stop)
    p = m.predict_proba_regime(Xq)
    inner = m.model
    np.testing.assert_allclose(p, inner.predict_proba_regime(FEATURES(Xq)), rtol=1e-12)
    truth = Xq[:, 4] * Xq[:, 2] ** 2 < 0.4 * HI[4] * HI[2] ** 2
    assert np.mean((p > 0.5) == truth) > 0.9
    assert not hasattr(m, "no_such_attribute")


@pytest.mark.parametrize("inputs, wrapped", [("features", True), ("design", False)])
def test_the_fit_stage_wraps_its_candidates_only_when_asked(inputs, wrapped):
    model = _new("gp", "f2", FitSection(inputs=inputs), CTX)
    assert isinstance(model, OnFeatures) is wrapped
    bounds = model.model if wrapped else model
    np.testing.assert_array_equal(bounds.lower, FEATURES.lower if wrapped else LO)
