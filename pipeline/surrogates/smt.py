"""The SMT and scikit-learn least-squares metamodels of paper Section 4.3 (Kriging, RBF, response surface).

- ``kriging``: SMT ``KRG`` (constant trend, squared-exponential kernel,
  hyperparameters and a noise variance by maximum likelihood with COBYLA).
  Conditioning and fit failures are checked and reported in ``info``; the
  fallback is a fixed nugget.
- ``kriging_regimes``: a logistic classifier of the stop-contact regime and an
  SMT Kriging per regime (a hard switch).
- ``rbf``: SMT ``RBF`` (Gaussian basis, linear trend), interpolating (``reg``
  tiny), its width ``d0`` chosen by k-fold CV on the training data.
- ``rbf_regularized``: SMT ``RBF`` with ``d0`` and ``reg`` chosen by k-fold
  cross-validation over a small grid, on the training data given to ``fit``
  only.
- ``quadratic``: the full second-order response surface (21 terms in five
  variables) by least squares, scikit-learn.

The integer n is treated as a continuous input on its scaled range (the paper
does not say how its surrogates treat it); the later stages only evaluate the
metamodels at integer n. These kinds refit from scratch (``Surrogate.refit``).
Fitted models pickle with joblib (SMT's RBF rebuilds its C extension object on
unpickling, KRG is plain numpy).
"""
from __future__ import annotations

import warnings

import numpy as np

from .base import Surrogate, SurrogateFitError

# Kriging (SMT KRG) settings and fallback chain.
KRIGING_HYPER_OPT = "Cobyla"  # ~10x faster than SMT's default TNC at equal accuracy (STACK-NOTES)
KRIGING_WARN_CONDITION = 1e12  # above this, info["ill_conditioned"] (a smooth 300-point fit reaches ~1e14)
KRIGING_MAX_CONDITION = 1e15  # above this the Cholesky factor is numerically meaningless: next attempt
KRIGING_MAX_TRAIN_NRMSE = 1e-2  # a (near-)interpolator missing its own training points this much has failed
KRIGING_FALLBACK_NUGGET = 1e-6  # fixed nugget of the fallback attempt (share of the response variance)

# RBF settings.
RBF_REG_INTERPOLATING = 1e-10  # diagonal regularisation of the interpolating RBF (SMT's default)
RBF_POLY_DEGREE = 1  # global trend of the RBF (SMT: -1 none, 0 constant, 1 linear)
RBF_D0_GRID = (0.1, 0.15, 0.25, 0.35, 0.5, 0.7, 1.0, 1.4, 2.0, 4.0)  # Gaussian widths tried [bound-widths]
RBF_REG_GRID = (1e-8, 1e-6, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1, 3e-1, 1.0)  # rbf_regularized (standardised response)
RBF_CV_FOLDS = 5  # inner folds of the RBF tuning


# ---------------------------------------------------------------------------
# Kriging
# ---------------------------------------------------------------------------
def _kriging_attempts():
    """(label, extra KRG options) tried in order until one passes :meth:`KrigingSurrogate._check`."""
    return [("eval_noise", {"eval_noise": True}), ("nugget", {"nugget": KRIGING_FALLBACK_NUGGET})]


class KrigingSurrogate(Surrogate):
    """Ordinary Kriging (SMT KRG), squared-exponential kernel, constant trend.

    The first attempt estimates a noise variance with the hyperparameters
    (SMT ``eval_noise``; its lower bound is ~1e-14 of the response variance,
    so on smooth data the likelihood drives it to an interpolator). The
    study's responses switch regime where a design starts riding a travel
    stop, which an interpolator cannot follow: on one 304/76 split of the
    380-point paper sample, noise estimation raised the held-out R^2 of f1
    from 0.67 to 0.81 and of f2 from 0.84 to 0.90. If
    that fit fails the check, a fixed nugget is tried; if every attempt fails,
    :class:`SurrogateFitError`.

    ``info`` holds ``theta`` (one inverse squared length scale per scaled
    input), ``theta_at_bound``, ``noise`` (variance, as a share of the
    response variance, if estimated), ``likelihood``, ``condition_number``
    (of the correlation matrix incl. nugget / noise), ``ill_conditioned``,
    ``fallback`` (None or the attempt that replaced the first), ``attempts``
    (each tried option and its outcome) and SMT's ``warnings``.
    """

    name = "kriging"

    def _fit(self, U, z):
        attempts = []
        for i, (label, extra) in enumerate(_kriging_attempts()):
            caught = []
            try:
                model, caught = self._train(U, z, extra)
                problem = self._check(model, U, z)
            except (np.linalg.LinAlgError, ValueError, FloatingPointError) as e:
                model, problem = None, f"{type(e).__name__}: {e}"
            attempts.append({"option": label, "outcome": problem or "ok"})
            if problem is None:
                self.model_ = model
                self.info = self._describe(model, None if i == 0 else label, attempts, caught)
                return
        self.info = {"attempts": attempts}
        raise SurrogateFitError("Kriging fit failed with every fallback: "
                                + "; ".join(f"{a['option']}: {a['outcome']}" for a in attempts)
                                + ". Check the training data for duplicate designs or outliers, "
                                "or drop 'kriging' from fit.candidates.")

    def _train(self, U, z, extra):
        from smt.surrogate_models import KRG

        options = {"poly": "constant", "corr": "squar_exp", **extra}
        model = KRG(print_global=False, hyper_opt=KRIGING_HYPER_OPT, seed=self.seed, **options)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")  # SMT warns e.g. on duplicate rows: reported in info
            model.set_training_values(U, z)
            model.train()
        return model, sorted({f"{w.category.__name__}: {w.message}" for w in caught})

    @staticmethod
    def _condition(model):
        C = model.optimal_par.get("C")  # Cholesky factor of the correlation matrix
        if C is None or not np.all(np.isfinite(C)):
            return float("nan")
        return float(np.linalg.cond(C) ** 2)

    def _check(self, model, U, z):
        """None if the fit is usable, else the reason."""
        if not np.isfinite(model.optimal_rlf_value):
            return "likelihood optimisation failed (no finite likelihood)"
        cond = self._condition(model)
        if not np.isfinite(cond) or cond > KRIGING_MAX_CONDITION:
            return f"ill-conditioned correlation matrix (condition number {cond:.3g} > {KRIGING_MAX_CONDITION:.0e})"
        zt = model.predict_values(U).ravel()
        if not np.all(np.isfinite(zt)):
            return "non-finite predictions at the training points"
        if not model.options["eval_noise"]:
            nrmse = float(np.sqrt(np.mean((zt - z) ** 2)))  # z has unit deviation
            if nrmse > KRIGING_MAX_TRAIN_NRMSE:
                return f"interpolator misses its training points (normalised RMSE {nrmse:.3g})"
        return None

    def _describe(self, model, fallback, attempts, caught):
        theta = np.asarray(model.optimal_theta, dtype=float).ravel()
        lo, hi = model.options["theta_bounds"]
        cond = self._condition(model)
        info = {
            "corr": model.options["corr"], "poly": model.options["poly"], "hyper_opt": KRIGING_HYPER_OPT,
            "eval_noise": bool(model.options["eval_noise"]), "nugget": float(model.options["nugget"]),
            "theta": [float(v) for v in theta],
            "theta_at_bound": [bool(v <= lo * 1.0001 or v >= hi * 0.9999) for v in theta],
            "likelihood": float(model.optimal_rlf_value),
            "condition_number": cond,
            "ill_conditioned": bool(cond > KRIGING_WARN_CONDITION),
            "fallback": fallback,
            "attempts": attempts,
            "warnings": caught,
        }
        if model.options["eval_noise"]:
            info["noise"] = float(np.ravel(model.optimal_noise)[0])
        return info

    def _predict(self, U):
        return self.model_.predict_values(U).ravel()


# ---------------------------------------------------------------------------
# Radial basis functions
# ---------------------------------------------------------------------------
def _rbf_train(U, z, d0, reg):
    """An SMT Gaussian RBF on (U, z); raises LinAlgError for a singular system."""
    from scipy.linalg import LinAlgWarning
    from smt.surrogate_models import RBF

    model = RBF(print_global=False, d0=float(d0), reg=float(reg), poly_degree=RBF_POLY_DEGREE)
    model.set_training_values(U, z)
    with warnings.catch_warnings():
        warnings.simplefilter("error", LinAlgWarning)  # singular LU: a failed fit, not a warning
        try:
            model.train()
        except LinAlgWarning as e:
            raise np.linalg.LinAlgError(str(e)) from None
    if not np.all(np.isfinite(model.sol)):
        raise np.linalg.LinAlgError("non-finite RBF weights")
    return model


class RBFSurrogate(Surrogate):
    """Interpolating Gaussian RBF (SMT RBF, reg tiny, linear trend); width ``d0`` by k-fold CV.

    The width decides everything (STACK-NOTES: test RMSE 0.52 vs 0.19 on the
    same data), so it is chosen from :data:`RBF_D0_GRID` by
    :data:`RBF_CV_FOLDS` shuffled folds (seeded) of the data given to ``fit``,
    pooled out-of-fold RMSE; the best is refit on all of it. ``info`` has the
    choice, its CV RMSE (standardised response), whether it lies on the
    grid's edge and the condition number of the final system.
    """

    name = "rbf"
    reg_grid = (RBF_REG_INTERPOLATING,)

    def _fit(self, U, z):
        from sklearn.model_selection import KFold

        folds = min(RBF_CV_FOLDS, len(z))
        splits = list(KFold(n_splits=folds, shuffle=True, random_state=self.seed).split(U))
        best = (np.inf, None, None)
        for d0 in RBF_D0_GRID:
            for reg in self.reg_grid:
                oof = np.empty_like(z)
                try:
                    for tr, te in splits:
                        oof[te] = _rbf_train(U[tr], z[tr], d0, reg).predict_values(U[te]).ravel()
                except np.linalg.LinAlgError:
                    continue
                rmse = float(np.sqrt(np.mean((oof - z) ** 2)))
                if np.isfinite(rmse) and rmse < best[0]:
                    best = (rmse, d0, reg)
        cv_rmse, d0, reg = best
        if d0 is None:
            raise SurrogateFitError(f"{self.name}: every (d0, reg) of the grid gave a singular system; "
                                    "duplicate designs in the training data?")
        try:
            self.model_ = _rbf_train(U, z, d0, reg)
        except np.linalg.LinAlgError as e:
            raise SurrogateFitError(f"{self.name}: RBF system singular (d0={d0}, reg={reg}): {e}; "
                                    "duplicate designs in the training data?") from None
        edge = d0 in (RBF_D0_GRID[0], RBF_D0_GRID[-1]) or (
            len(self.reg_grid) > 1 and reg in (self.reg_grid[0], self.reg_grid[-1]))
        self.info = {"d0": float(d0), "reg": float(reg), "poly_degree": RBF_POLY_DEGREE, "cv_folds": folds,
                     "cv_rmse_standardised": cv_rmse, "on_grid_edge": bool(edge),
                     "condition_number": float(np.linalg.cond(self.model_.mtx))}

    def _predict(self, U):
        return self.model_.predict_values(U).ravel()


class RegularizedRBFSurrogate(RBFSurrogate):
    """Gaussian RBF with ``d0`` and ``reg`` both tuned by k-fold CV on the training data.

    Grid :data:`RBF_D0_GRID` x :data:`RBF_REG_GRID` (``reg`` on the
    standardised response: a smoothing, not an interpolating, fit).
    """

    name = "rbf_regularized"
    reg_grid = RBF_REG_GRID


# ---------------------------------------------------------------------------
# Quadratic response surface
# ---------------------------------------------------------------------------
class QuadraticSurrogate(Surrogate):
    """Full second-order polynomial (constant, linear, squares, products) by least squares."""

    name = "quadratic"

    def _fit(self, U, z):
        from sklearn.linear_model import LinearRegression
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import PolynomialFeatures

        self.model_ = make_pipeline(PolynomialFeatures(degree=2), LinearRegression()).fit(U, z)
        n_terms = self.model_[0].n_output_features_
        if len(z) < n_terms:
            self.info = {"n_terms": int(n_terms), "underdetermined": True}
        else:
            self.info = {"n_terms": int(n_terms), "underdetermined": False}

    def _predict(self, U):
        return self.model_.predict(U)


# ---------------------------------------------------------------------------
# Kriging per regime
# ---------------------------------------------------------------------------
REGIME_MIN_DESIGNS = 10  # fewest designs of a regime for a Kriging of its own
REGIME_CLASSIFIER_C = 100.0  # inverse regularisation of the logistic regime classifier


class RegimeKrigingSurrogate(Surrogate):
    """A Kriging per regime, and a classifier that says which regime a design is in.

    The study's responses jump where a design starts to ride a travel stop
    in some condition (at 0.05 m: at 1 Hz, settling on an orbit with RMS ~10
    instead of ~1). One smooth metamodel treats the jump as noise; here a
    logistic regression on the quadratic features of the scaled design
    (scikit-learn) learns the regime from the training designs' ``regime``
    labels (given to ``fit``), and each regime gets its own Kriging
    (:class:`KrigingSurrogate`). ``predict`` uses the Kriging of the regime
    the classifier predicts (a hard switch, as the model has).

    With no labels, or fewer than :data:`REGIME_MIN_DESIGNS` designs in a
    regime, it is one Kriging on all designs (``info["regimes"] = 1``).
    """

    name = "kriging_regimes"

    def _fit(self, U, z):
        regime = self._regime
        counts = [0, 0] if regime is None else [int((~regime).sum()), int(regime.sum())]
        unit = (np.zeros(U.shape[1]), np.ones(U.shape[1]))
        if regime is None or min(counts) < REGIME_MIN_DESIGNS:
            self.classifier_ = None
            self.models_ = [KrigingSurrogate(*unit, seed=self.seed).fit(U, z)]
            self.info = {"regimes": 1, "designs_per_regime": counts, "kriging": self.models_[0].info,
                         "reason": "no regime labels" if regime is None else
                         f"a regime has fewer than {REGIME_MIN_DESIGNS} designs"}
            return
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import PolynomialFeatures, StandardScaler

        self.classifier_ = make_pipeline(PolynomialFeatures(degree=2), StandardScaler(),
                                         LogisticRegression(C=REGIME_CLASSIFIER_C, max_iter=10000))
        self.classifier_.fit(U, regime)
        self.models_ = [KrigingSurrogate(*unit, seed=self.seed).fit(U[regime == r], z[regime == r])
                        for r in (False, True)]
        self.info = {"regimes": 2, "designs_per_regime": counts,
                     "classifier": "logistic regression, quadratic features",
                     "classifier_train_accuracy": float(self.classifier_.score(U, regime)),
                     "kriging_free": self.models_[0].info, "kriging_on_stop": self.models_[1].info}

    def _predict(self, U):
        if self.classifier_ is None:
            return self.models_[0].predict(U)
        on_stop = self.classifier_.predict(U).astype(bool)
        return np.where(on_stop, self.models_[1].predict(U), self.models_[0].predict(U))


