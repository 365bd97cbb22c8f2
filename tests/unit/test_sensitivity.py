"""Sobol' indices on the metamodels (pipeline.stages.sensitivity).

The metamodels are replaced by functions whose Sobol' indices are known in
closed form, on the study's own input distributions (uniform over the bounds,
n uniform over its integer levels):

- additive ``f = sum c_i z_i`` of standardised inputs z_i (zero mean, unit
  variance): ``S_i = S_T,i = c_i^2 / sum_j c_j^2``; Dd has c = 0, no effect at all;
- ``g = z_L1 + z_L1 z_L3``: var g = 2, ``S = (1/2, 0)`` and
  ``S_T = (1, 1/2)`` for (L1, L3), the others 0 — an interaction, so first
  and total indices differ and the total shares are not the first-order ones;
- the Ishigami function, the standard test of Sobol' estimators, with its
  first-order and total indices and the shares they give in closed form.
"""
import numpy as np
import pytest

from pipeline.problems import problem_of
from pipeline.config import SensitivitySection, parse_config
from pipeline.model.parameters import DESIGN_VARIABLES
from pipeline.stages import StageError
from pipeline.stages.sensitivity import SOBOL_COLUMNS, sensitivity

CTX = problem_of(parse_config({}))
LO, HI = CTX.lower, CTX.upper
N_LEVELS = int(HI[4] - LO[4] + 1)
MEAN = np.r_[(LO[:4] + HI[:4]) / 2, (LO[4] + HI[4]) / 2]
SD = np.r_[(HI[:4] - LO[:4]) / np.sqrt(12.0), np.sqrt((N_LEVELS**2 - 1) / 12.0)]  # uniform / discrete uniform
C = np.array([2.0, 1.0, 1.5, 0.0, 1.0])  # L1, L3, Dz, Dd (no effect), n


def z(X):
    return (np.asarray(X, float) - MEAN) / SD


class Additive:
    def __init__(self):
        self.seen_n = set()

    def predict(self, X):
        self.seen_n.update(np.unique(X[:, 4]).tolist())
        return 10.0 + z(X) @ C


class Interaction:
    def predict(self, X):
        zz = z(X)
        return zz[:, 0] + zz[:, 0] * zz[:, 1]


def section(**kw):
    return SensitivitySection(**{**dict(n_base=4096, n_resamples=100, confidence=0.95, seed=11), **kw})


@pytest.fixture(scope="module")
def result():
    additive = Additive()
    return additive, sensitivity({"f1": additive, "f2": Interaction()}, section(), CTX)


def table(df, response):
    return df[df["response"] == response].set_index("variable").loc[list(DESIGN_VARIABLES)]


def test_columns_and_one_row_per_response_and_variable(result):
    _, df = result
    assert list(df.columns) == SOBOL_COLUMNS
    assert len(df) == 2 * len(DESIGN_VARIABLES)
    assert df["distinguishable"].dtype == bool


def test_additive_function_matches_the_analytic_indices(result):
    _, df = result
    t = table(df, "f1")
    exact = C**2 / np.sum(C**2)
    np.testing.assert_allclose(t["first_order"], exact, atol=0.03)
    np.testing.assert_allclose(t["total"], exact, atol=0.03)
    np.testing.assert_allclose(t["share_percent"], 100 * exact, atol=2.0)


def test_interaction_separates_first_order_from_total(result):
    _, df = result
    t = table(df, "f2")
    np.testing.assert_allclose(t["first_order"], [0.5, 0, 0, 0, 0], atol=0.03)
    np.testing.assert_allclose(t["total"], [1.0, 0.5, 0, 0, 0], atol=0.03)
    # shares normalise the totals (which sum to 1.5 here), not the first-order indices
    np.testing.assert_allclose(t["share_percent"], [200 / 3, 100 / 3, 0, 0, 0], atol=2.0)


def test_ishigami_indices_and_shares_match_the_closed_form():
    """The Ishigami function (Ishigami & Homma 1990; a = 7, b = 0.1) on L1, L3, Dz mapped to [-pi, pi]:
    f = sin x1 + a sin^2 x2 + b x3^4 sin x1. Closed form (Sobol' & Levitan 1999): V1 = (1 + b pi^4 / 5)^2 / 2,
    V2 = a^2 / 8, V3 = 0, V13 = 8 b^2 pi^8 / 225, so S = (0.3139, 0.4424, 0), S_T = (0.5576, 0.4424, 0.2437) and
    the shares 100 S_T / sum S_T = (44.83, 35.57, 19.59) %; Dd and n have no effect."""
    a, b = 7.0, 0.1

    class Ishigami:
        def predict(self, X):
            x = -np.pi + 2 * np.pi * (np.asarray(X, float)[:, :3] - LO[:3]) / (HI[:3] - LO[:3])
            return np.sin(x[:, 0]) + a * np.sin(x[:, 1]) ** 2 + b * x[:, 2] ** 4 * np.sin(x[:, 0])

    t = table(sensitivity({"f1": Ishigami()}, section(n_base=2048, n_resamples=100), CTX), "f1")
    np.testing.assert_allclose(t["first_order"], [0.3139, 0.4424, 0, 0, 0], atol=0.01)
    np.testing.assert_allclose(t["total"], [0.5576, 0.4424, 0.2437, 0, 0], atol=0.01)
    np.testing.assert_allclose(t["share_percent"], [44.83, 35.57, 19.59, 0, 0], atol=0.5)
    live = t.iloc[:3]
    assert (live["total_low"] <= [0.5576, 0.4424, 0.2437]).all() and ([0.5576, 0.4424, 0.2437] <= live["total_high"]).all()
    assert list(t["distinguishable"]) == [True, True, True, False, False]


def test_a_variable_without_effect_is_not_distinguishable(result):
    _, df = result
    t1, t2 = table(df, "f1"), table(df, "f2")
    assert not t1.loc["Dd", "distinguishable"]
    assert abs(t1.loc["Dd", "total"]) < 1e-20  # rounding noise at most
    assert t1.drop(index="Dd")["distinguishable"].all()
    assert list(t2["distinguishable"]) == [True, True, False, False, False]


def test_intervals_bracket_the_estimates_and_the_truth(result):
    _, df = result
    t = table(df, "f1").drop(index="Dd")
    exact = C[C > 0] ** 2 / np.sum(C**2)
    assert (t["total_low"] <= t["total"]).all() and (t["total"] <= t["total_high"]).all()
    assert (t["first_low"] <= t["first_order"]).all() and (t["first_order"] <= t["first_high"]).all()
    assert (t["total_high"] - t["total_low"] < 0.1).all()
    slack = 0.01  # the 95 % interval of one seeded run may miss the truth by a hair
    assert (t["total_low"] - slack <= exact).all() and (exact <= t["total_high"] + slack).all()


def test_an_exactly_zero_effect_gives_nan_intervals_without_a_warning():
    class Exact:  # Dd and n enter nowhere: f_A and f_AB are bit-identical for them
        def predict(self, X):
            zz = z(X)
            return zz[:, 0] + 0.5 * zz[:, 1] * zz[:, 2]

    t = table(sensitivity({"f1": Exact()}, section(n_base=512, n_resamples=20), CTX), "f1")
    assert t.loc["Dd", "total"] == 0.0 and np.isnan(t.loc["Dd", "total_low"]) and np.isnan(t.loc["n", "total_high"])
    assert list(t["distinguishable"]) == [True, True, True, False, False]


def test_a_negligible_effect_is_not_distinguishable_a_small_one_is():
    class Weak:  # S_T: L1 ~0.95, L3 ~0.05, Dz ~1e-5 (detectable by the estimator, negligible)
        def predict(self, X):
            zz = z(X)
            return zz[:, 0] + np.sqrt(0.05 / 0.95) * zz[:, 1] + np.sqrt(1e-5) * zz[:, 2]

    t = table(sensitivity({"f1": Weak()}, section(n_base=1024, n_resamples=30), CTX), "f1")
    assert 0 < t.loc["Dz", "total_low"] < 1e-4
    assert list(t["distinguishable"]) == [True, True, False, False, False]


def test_integer_variable_is_sampled_on_its_levels_only(result):
    additive, _ = result
    assert additive.seen_n == set(range(int(LO[4]), int(HI[4]) + 1))


def test_reproducible_and_leaves_numpy_global_rng_alone():
    models = {"f2": Interaction()}
    np.random.seed(1)
    a = sensitivity(models, section(n_base=512, n_resamples=20), CTX)
    after = np.random.random()
    np.random.seed(1)
    assert np.random.random() == after
    b = sensitivity(models, section(n_base=512, n_resamples=20), CTX)
    np.testing.assert_array_equal(a[["first_low", "total_low", "total_high"]].to_numpy(),
                                  b[["first_low", "total_low", "total_high"]].to_numpy())


def test_no_models_is_a_stage_error():
    with pytest.raises(StageError, match="run the fit stage"):
        sensitivity({}, section(), CTX)
