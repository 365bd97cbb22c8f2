"""Every registered metamodel follows scikit-learn's estimator contract (pipeline.surrogates).

``get_params`` returns the constructor's arguments as given, ``set_params``
changes them, :func:`sklearn.base.clone` makes an unfitted twin with the same
settings, and the twin refitted to the same data predicts exactly what the
original fit does (every fit is deterministic for its seed).
"""
import numpy as np
import pytest
from sklearn.base import clone
from sklearn.exceptions import NotFittedError
from sklearn.utils.validation import check_is_fitted

from pipeline.config import parse_config
from pipeline.problems import problem_of
from pipeline.problems.isu import StudyFormula
from pipeline.surrogates import COMPOSED, METAMODELS, ConditionData, Composition, make_surrogate

CTX = problem_of(parse_config({}))
LO, HI = CTX.lower, CTX.upper


def designs(n, seed):
    rng = np.random.default_rng(seed)
    X = LO + rng.random((n, 5)) * (HI - LO)
    X[:, 4] = rng.integers(int(LO[4]), int(HI[4]) + 1, n)
    return X


def data(n=60, seed=5):
    """Designs, two conditions' values with a jump each, their stop labels, f1 of them (the study's lambda)."""
    X = designs(n, seed)
    u = (X - LO) / (HI - LO)
    on = np.column_stack([u[:, 2] > 0.5, u[:, 3] > 0.4])
    V = np.column_stack([1.0 + np.sin(2 * u[:, 0]) + 0.4 * u[:, 3] + 5.0 * on[:, 0],
                         2.0 + u[:, 1] ** 2 + 0.5 * u[:, 4] + 3.0 * on[:, 1]])
    a, b = V[:, 0], V[:, 1]
    f1 = (a + b) / 2 + CTX.study.robustness_weight * np.abs(a - b) / 2  # mean + lambda sigma of two values
    return X, f1, on.any(axis=1), ConditionData(V, on, ("T20_f1", "T20_f2"))


def new(name, **kw):
    composition = Composition("f1", "rms", StudyFormula("f1", "rms", CTX.study)) if name in COMPOSED else None
    return make_surrogate(name, LO, HI, seed=2, composition=composition, **kw)


def same_params(a, b):
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], np.ndarray):
            np.testing.assert_array_equal(a[key], b[key])
        else:
            assert a[key] == b[key], key


@pytest.mark.parametrize("name", METAMODELS)
def test_clone_round_trip_keeps_every_setting(name):
    m = new(name)
    twin = clone(m)
    assert type(twin) is type(m) and twin is not m
    same_params(twin.get_params(), m.get_params())
    assert {"lower", "upper", "seed", "log_response"} <= set(m.get_params())
    assert m.get_params()["lower"] is LO  # stored as given, not converted
    with pytest.raises(NotFittedError):
        check_is_fitted(twin)


@pytest.mark.parametrize("name", METAMODELS)
def test_get_params_and_set_params(name):
    m = new(name)
    assert m.get_params()["seed"] == 2 and m.get_params()["log_response"] is False
    assert m.set_params(seed=7, log_response=True) is m
    assert m.seed == 7 and m.get_params()["log_response"] is True
    same_params(clone(m).get_params(), m.get_params())
    with pytest.raises(ValueError, match="Invalid parameter"):
        m.set_params(no_such_setting=1)


@pytest.mark.parametrize("name", ["gp_regimes", "gp_composed"])
def test_regime_reading_is_a_constructor_parameter(name):
    m = new(name, regime_reading="expected")
    assert m.get_params()["regime_reading"] == "expected" and clone(m).regime_reading == "expected"
    assert new(name).get_params()["regime_reading"] == "likeliest"
    X, y, regime, conditions = data()
    with pytest.raises(ValueError, match="regime_reading 'median'"):
        m.set_params(regime_reading="median").fit(X, y, regime=regime, conditions=conditions)


def test_settings_without_a_meaning_for_a_kind_are_not_its_parameters():
    assert "regime_reading" not in new("gp", regime_reading="expected").get_params()
    assert "composition" not in new("gp_regimes").get_params()
    assert new("gp_composed").get_params()["composition"] == Composition("f1", "rms", StudyFormula("f1", "rms", CTX.study))


@pytest.mark.parametrize("name", METAMODELS)
def test_a_cloned_refitted_metamodel_predicts_what_the_original_fit_does(name):
    X, y, regime, conditions = data()
    Xq = designs(50, 9)
    m = new(name).fit(X, y, regime=regime, conditions=conditions)
    twin = clone(m)
    with pytest.raises(NotFittedError):
        check_is_fitted(twin)
    twin.fit(X, y, regime=regime, conditions=conditions)
    check_is_fitted(twin)
    np.testing.assert_array_equal(twin.predict(Xq), m.predict(Xq))
    assert twin.n_train == m.n_train == len(y)
