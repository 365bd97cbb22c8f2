"""Metamodels that know the orbit regime: a classifier of the stop regime and a smooth model per regime.

The study's responses jump where a design's steady state at a condition
starts riding a travel stop (at A = 0.05 m: at 1 Hz, RMS ~10 m/s^2 instead of
~1; MODEL.md section 6.1). On each side of that boundary they are smooth: on
the paper sample a ``gp`` of one condition's RMS or side force restricted to
one regime reaches 5-fold CV R^2 0.99-1.00, while one ``gp`` of f1 over both
regimes reaches 0.82 from rest (SMT's Kriging 0.80). So:

- ``gp_composed`` models what is smooth: per condition (a column of
  :class:`~pipeline.surrogates.base.ConditionData`: each condition's RMS for
  f1 and max_rms, its peak side force for f2), a
  :class:`~pipeline.surrogates.classifier.RegimeClassifier` of that
  condition's stop regime (where the training designs have both, at least
  :data:`REGIME_MIN_DESIGNS` each) and a
  :class:`~pipeline.surrogates.gp.GPSurrogate` per regime. The response is
  its expectation over the conditions' regimes, composed by the study's own
  formula (:class:`~pipeline.surrogates.composition.Composition`: f1 = mean + lambda sigma, max_rms = max,
  f2 = max), with the regimes drawn together: one uniform u per design, the
  stop at every condition whose probability exceeds u (a design stop-prone
  enough for the less likely stop also rides the likelier one: every design
  with a 2 Hz stop orbit has one at 1 Hz, and the temperatures of a
  frequency flip together). A condition whose values correlate with an
  earlier one's (the same frequency at another temperature) shares its
  kernel hyperparameters, as a multi-output Gaussian process would.
- ``gp_regimes`` does the same for the response itself with one design-level
  label (``stop_contact``): no per-condition columns needed.

The classifiers decide the accuracy, not the regressors: given the true
regimes of the held-out designs the composed f1 reaches CV R^2 1.000 (from
rest) and 0.994 (worst orbits). With the classifiers, composed f1 CV R^2
from rest / worst: 0.876 / 0.955 with the regimes drawn together, 0.877 /
0.935 mixing each condition's values by its probability, 0.868 / 0.936 with
the conditions' regimes independent, 0.840 / 0.949 with a hard switch at
p = 0.5. Against those, ``gp_regimes`` 0.863 / 0.964 and one ``gp`` 0.818 /
0.955. Worst-orbit f1 is won by ``gp_regimes`` because its label there is
the 1 Hz stop orbit, which a plane in the log design variables separates
(inner-CV Brier skill 0.96-0.99), while the composed kind must also classify
the 2 Hz stop (skill 0.72-0.83) and the 3 Hz one (21-28 training designs,
skill ~0); f2, whose jump is at 1 Hz, is won by the composed kind (CV R^2
0.990 against 0.989). The fit stage selects per response by CV. SMT's
mixture of experts (``smt.applications.MOE``, two clusters, Kriging /
quadratic / RBF experts) reached from-rest f1 CV R^2 0.71 (hard
recombination) and 0.74 (smooth), f2 0.85, at 30-65 s per fit: it must find
the boundary by clustering the data it fits, where here the labels are known.

Both kinds expose ``predict_proba_regime(X)`` (the probability of the stop
regime; composed, the largest over the conditions), so that a design whose
regime is uncertain can be an infill candidate rather than a trusted
optimum, and ``predict_std(X)`` (the spread over the regimes plus the
Kriging deviations; composed, the conditions' Kriging deviations added
through the composition's Jacobian as if fully correlated: an upper bound to
first order).

:func:`~pipeline.surrogates.shared.shared_fits` lets the fit stage fit each
per-condition model once for the responses composed of the same values (f1
and max_rms both of the RMS) and each classifier once for the quantities
sharing its labels: within the context, identical fits are memoised. The
composition itself is :mod:`pipeline.surrogates.composition`.
"""
from __future__ import annotations

import time

import numpy as np

from .base import ConditionData, Surrogate, SurrogateFitError, blas_limit
from .classifier import RegimeClassifier
from .gp import GPSurrogate
from .shared import shared

REGIME_MIN_DESIGNS = 10  # fewest training designs of a regime for a classifier and a model of its own
REGIME_MIN_REFIT = 3  # ... in a refit that keeps a split fit's hyperparameters (a CV fold of a small sample)
COMPOSE_CHECK_RTOL = 1e-6  # the composition of the training values must reproduce the training response
SIMILAR_CORRELATION = 0.9  # a condition correlating this well with an earlier one shares its kernel hyperparameters

#: The metamodels that need per-condition values (``conditions`` in ``fit``) and a :class:`Composition`.
COMPOSED = ("gp_composed",)

def _correlation(a, b):
    """Pearson correlation of two columns (0 when one is constant)."""
    sa, sb = np.std(a), np.std(b)
    return 0.0 if sa == 0 or sb == 0 else float(np.mean((a - a.mean()) * (b - b.mean())) / (sa * sb))


#: How the regime metamodels read their two regimes (``fit.regime_reading``): the likelier one, or the expectation.
REGIME_READINGS = ("likeliest", "expected")


class _RegimeModel:
    """One quantity: a classifier and a ``gp`` per regime, or one ``gp`` (a regime too rare, no labels)."""

    def __init__(self, lower, upper, seed, log_response):
        self.lower, self.upper, self.seed, self.log_response = lower, upper, seed, log_response

    def _gp(self, X, y, start, mode):
        gp = GPSurrogate(self.lower, self.upper, seed=self.seed, log_response=self.log_response)
        if start is not None:
            gp._start, gp._mode = start, mode
        return gp.fit(X, y)

    def fit(self, X, y, labels, start=None, mode="search"):
        counts = [len(y), 0] if labels is None else [int((~labels).sum()), int(labels.sum())]
        keeps = start is not None and start["two"] and mode != "search"  # a refit of a fit that split
        can_split = labels is not None and min(counts) >= (REGIME_MIN_REFIT if keeps else REGIME_MIN_DESIGNS)
        if start is not None and (mode == "search" or start["two"] != can_split):
            start = None  # a fit from scratch, or the regimes changed (a refit that gained a regime splits): new fits
        self.classifier, self.unsplit = None, None
        if not can_split:
            self.unsplit = "no regime labels" if labels is None else f"a regime has < {REGIME_MIN_DESIGNS} designs"
        if can_split:
            choice = None if start is None or mode == "warm" else start["classifier"]
            self.classifier = _fit_classifier(X, labels, self.lower, self.upper, self.seed, choice)
        if self.classifier is not None:
            self.models = [self._gp(X[labels == r], y[labels == r], None if start is None else start["gp"][i], mode)
                           for i, r in enumerate((False, True))]
        else:
            self.models = [self._gp(X, y, None if start is None or start["two"] else start["gp"][0], mode)]
        self.designs_per_regime = counts
        return self

    def hyperparameters(self):
        return {"two": self.classifier is not None,
                "classifier": None if self.classifier is None else (self.classifier.space_, self.classifier.degree_,
                                                                   self.classifier.C_),
                "gp": [m.hyperparameters() for m in self.models]}

    def predict(self, X, with_std=False, reading="expected"):
        """(mean, P(stop), std or None), each (n,).

        ``reading`` (:data:`REGIME_READINGS`): ``"expected"`` the
        probability-weighted mixture of the regimes' values, ``"likeliest"``
        the value of the likelier regime (P(stop) > 0.5: the stop's). The std
        is the spread about that mean over both regimes (the regime's
        uncertainty included) plus the Krigings' deviations.
        """
        calm, stop, p, s_calm, s_stop = self.regime_predictions(X, with_std)
        mean = p * stop + (1 - p) * calm if reading == "expected" else np.where(p > 0.5, stop, calm)
        if not with_std:
            return mean, p, None
        second = p * (s_stop ** 2 + (stop - mean) ** 2) + (1 - p) * (s_calm ** 2 + (calm - mean) ** 2)
        return mean, p, np.sqrt(np.maximum(second, 0.0))

    def regime_predictions(self, X, with_std=False):
        """(calm, stop, P(stop), std calm, std stop), each (n,); one model: stop = calm, P = 0; stds None."""
        if with_std:
            values, stds = zip(*(m.predict_mean_std(X) for m in self.models))
        else:
            values, stds = [m.predict(X) for m in self.models], [None, None]
        p = np.zeros(len(X)) if self.classifier is None else self.classifier.predict_proba(X)
        return values[0], values[-1], p, stds[0], stds[-1]

    def describe(self):
        d = {"regimes": 2 if self.classifier is not None else 1, "designs_per_regime": self.designs_per_regime}
        if self.unsplit is not None and self.designs_per_regime[1]:
            d["one_model_because"] = self.unsplit
        if self.classifier is not None:
            d.update(classifier_inputs=self.classifier.space_, classifier_degree=self.classifier.degree_,
                     classifier_C=self.classifier.C_, classifier_cv_brier_skill=self.classifier.skill_,
                     classifier_train_accuracy=self.classifier.train_accuracy_)
        d["gp"] = [{k: m.info[k] for k in ("length_scale", "noise", "condition_number", "fallback")}
                   for m in self.models]
        return d


def _new_classifier(X, labels, lower, upper, seed, choice):
    return RegimeClassifier(lower, upper, seed).fit(X, labels, choice)


def _fit_classifier(X, labels, lower, upper, seed, choice):
    """A fitted :class:`RegimeClassifier` (``choice`` None: by inner CV), shared inside ``shared_fits``."""
    return shared(_new_classifier, X, labels, lower, upper, seed, choice)[0]


def _new_regime_model(X, y, labels, lower, upper, seed, log_response, start, mode):
    return _RegimeModel(lower, upper, seed, log_response).fit(X, y, labels, start, mode)


def _fit_regime_model(X, y, labels, lower, upper, seed, log_response, start, mode):
    """(a fitted :class:`_RegimeModel`, whether it was shared) inside ``shared_fits``."""
    return shared(_new_regime_model, X, y, labels, lower, upper, seed, log_response, start, mode)


class _RegimeBase(Surrogate):
    """Validation, timing and refits shared by the regime metamodels (they fit natural X and y directly).

    Parameters
    ----------
    lower, upper, seed, log_response
        As for :class:`~pipeline.surrogates.base.Surrogate`.
    regime_reading : {"likeliest", "expected"}
        How ``predict`` reads the two regimes (:data:`REGIME_READINGS`,
        config ``fit.regime_reading``): the likelier one's value or their
        probability-weighted expectation.
    """

    def __init__(self, lower, upper, seed=0, log_response=False, regime_reading="likeliest"):
        super().__init__(lower, upper, seed=seed, log_response=log_response)
        self.regime_reading = regime_reading

    def fit(self, X, y, regime=None, conditions=None):
        if self.regime_reading not in REGIME_READINGS:
            raise ValueError(f"regime_reading {self.regime_reading!r}; allowed: {', '.join(REGIME_READINGS)}")
        self._start_fit()
        self._scale(X)  # validates shape and finiteness
        X = np.asarray(X, dtype=float)
        y = np.asarray(y, dtype=float).ravel()
        if len(y) != len(X) or len(y) < 2:
            raise ValueError(f"X has {len(X)} rows but y has {len(y)} (need >= 2)")
        if regime is not None and len(np.ravel(regime)) != len(X):
            raise ValueError(f"X has {len(X)} rows but regime has {len(np.ravel(regime))}")
        self._forward(y)  # validates finiteness (and positivity with log_response)
        t0 = time.perf_counter()
        self.info = {}
        with blas_limit():
            self._fit_parts(X, y, regime, conditions)
        self.fit_time_s = time.perf_counter() - t0
        self.n_train_ = len(y)
        return self

    def predict_with_regime(self, X, with_std=False):
        """:meth:`predict`, :meth:`predict_proba_regime` and (``with_std``) :meth:`predict_std` at ``X`` (n, d)
        in one pass -> (ndarray (n,), ndarray (n,), ndarray (n,) or None): the optimizer asks for all of
        them at every population, and each is a pass over every Kriging and classifier of the model."""
        self._check_fitted()
        self._scale(X)
        with blas_limit():
            return self._predict_parts(np.asarray(X, dtype=float), with_std=bool(with_std))

    def predict(self, X):
        return self.predict_with_regime(X)[0]

    def predict_std(self, X):
        """Predictive standard deviation at ``X`` (n, d) -> (n,) (mixture of the regimes' deviations)."""
        return self.predict_with_regime(X, with_std=True)[2]

    def predict_proba_regime(self, X):
        """Probability that the design at ``X`` (n, d) is in the stop regime -> (n,) (0 without a classifier)."""
        return self.predict_with_regime(X)[1]


class RegimeGPSurrogate(_RegimeBase):
    """A classifier of the design-level stop regime (``regime`` given to ``fit``) and a ``gp`` per regime.

    ``predict`` reads the two by ``regime_reading`` (the likelier one by default); with no
    labels or a regime of fewer than :data:`REGIME_MIN_DESIGNS` designs, one
    ``gp`` on all designs (``info["regimes"] = 1``).
    """

    name = "gp_regimes"

    def _fit_parts(self, X, y, regime, conditions):
        labels = None if regime is None else np.asarray(regime, dtype=bool).ravel()
        self.part_, hit = _fit_regime_model(X, y, labels, self.lower_, self.upper_, self.seed, self.log_response,
                                            self._start, self._mode)
        self.info = {**self.part_.describe(), "reading": self.regime_reading, "shared_fit": hit}

    def hyperparameters(self):
        return self.part_.hyperparameters() if self.__sklearn_is_fitted__() else None

    def _predict_parts(self, X, with_std):
        mean, p, std = self.part_.predict(X, with_std, self.regime_reading)
        return mean, p, std


class ComposedSurrogate(_RegimeBase):
    """Per-condition regime models composed into the response (module docstring).

    Parameters
    ----------
    lower, upper, seed, log_response, regime_reading
        As for :class:`_RegimeBase`.
    composition : Composition
        The response and the per-condition quantity it is made of (``fit``
        refuses None).
    """

    name = "gp_composed"

    def __init__(self, lower, upper, seed=0, log_response=False, regime_reading="likeliest", composition=None):
        super().__init__(lower, upper, seed=seed, log_response=log_response, regime_reading=regime_reading)
        self.composition = composition

    def _fit_parts(self, X, y, regime, conditions):
        if self.composition is None:
            raise ValueError("gp_composed needs a composition")
        if not isinstance(conditions, ConditionData):
            raise SurrogateFitError(f"{self.name} of {self.composition.response} needs the per-condition "
                                    f"{self.composition.quantity} values of the training designs")
        V = np.asarray(conditions.values, dtype=float)
        if V.shape[0] != len(y):
            raise ValueError(f"X has {len(y)} rows but the per-condition values have {V.shape[0]}")
        composed = self.composition(V)
        if not np.allclose(composed, y, rtol=COMPOSE_CHECK_RTOL, atol=0.0):
            worst = float(np.max(np.abs(composed - y) / np.maximum(np.abs(y), 1e-300)))
            raise SurrogateFitError(f"{self.name}: {self.composition.response} composed of the per-condition "
                                    f"values differs from the responses table by up to {worst:.2g} (relative); "
                                    "were the responses computed with other study settings? rerun the simulate stage")
        R = conditions.regimes
        if self._start is not None and len(self._start) != V.shape[1]:
            self._start, self._mode = None, "search"  # other conditions than the fit started from
        self.labels_ = tuple(conditions.labels)
        self.parts_, self.sources_, hits = [], [], []
        for j in range(V.shape[1]):
            labels = None if R is None else np.asarray(R[:, j], dtype=bool)
            start, mode, source = self._part_start(V, j)
            part, hit = _fit_regime_model(X, V[:, j], labels, self.lower_, self.upper_, self.seed, self.log_response,
                                          start, mode)
            self.parts_.append(part)
            self.sources_.append(source)
            hits.append(hit)
        self.info = {"response": self.composition.response, "quantity": self.composition.quantity,
                     "reading": f"{self.regime_reading}, per condition", "shared_fit": all(hits),
                     "conditions": {lab: {**p.describe(), "hyperparameters_of": lab if src is None else self.labels_[src]}
                                    for lab, p, src in zip(self.labels_, self.parts_, self.sources_)}}

    def _part_start(self, V, j):
        """(start, mode, source) of condition ``j``'s fit.

        A condition whose values correlate better than
        :data:`SIMILAR_CORRELATION` with an earlier, own-fitted condition's
        (the same frequency at another temperature) shares that condition's
        hyperparameters (kept fixed, as a multi-output Gaussian process shares
        its kernel) and its classifier's form (inputs, degree, C: its stop
        boundary is the same kind of surface), each refitted on its own
        values and labels; a refit keeps the sharing and starts the others
        from their previous hyperparameters.
        """
        if self._start is not None:
            source = self._start[j]["shared_from"]
            if source is not None:
                return {**self.parts_[source].hyperparameters(), "classifier": self._start[j]["classifier"]}, "fixed", source
            return self._start[j], self._mode, None
        for i in range(j):
            if self.sources_[i] is None and _correlation(V[:, i], V[:, j]) > SIMILAR_CORRELATION:
                return self.parts_[i].hyperparameters(), "fixed", i  # its classifier's form too, refitted on its labels
        return None, "search", None

    def hyperparameters(self):
        if not self.__sklearn_is_fitted__():
            return None
        return [{**p.hyperparameters(), "shared_from": src} for p, src in zip(self.parts_, self.sources_)]

    def predict_conditions(self, X):
        """Per-condition predictions at ``X`` (n, d): (mixture means (n, k), P(stop) (n, k))."""
        self._check_fitted()
        self._scale(X)
        out = [p.predict(np.asarray(X, dtype=float), reading=self.regime_reading) for p in self.parts_]
        return np.column_stack([o[0] for o in out]), np.column_stack([o[1] for o in out])

    def _predict_parts(self, X, with_std):
        out = [p.regime_predictions(X, with_std) for p in self.parts_]
        calm, stop, P = (np.column_stack([o[i] for o in out]) for i in range(3))
        if self.regime_reading == "likeliest" and not with_std:  # the optimizer's hot path: one composition
            return self.composition(np.where(P > 0.5, stop, calm)), P.max(axis=1), None
        mean, var = self._expected(calm, stop, P, self.regime_reading)
        std = None
        if with_std:  # + the Kriging errors of the conditions, taken as fully correlated: an upper bound, first order
            s_calm, s_stop = (np.column_stack([o[i] for o in out]) for i in (3, 4))
            s_gp = np.sqrt(P * s_stop ** 2 + (1 - P) * s_calm ** 2)
            J = self.composition.jacobian(P * stop + (1 - P) * calm)
            std = np.sqrt(var + np.sum(np.abs(J) * s_gp, axis=1) ** 2)
        return mean, P.max(axis=1), std

    def _expected(self, calm, stop, P, reading="expected"):
        """Mean and variance of the response over the conditions' regimes, drawn together.

        One uniform u per design: the design rides the stop at every
        condition c with u < P[:, c]. Between consecutive sorted
        probabilities the regimes are fixed, so the expectation is exact
        with k + 1 compositions. With ``reading="likeliest"`` the mean is
        the composition of each condition's likelier regime (the draw
        u = 0.5) and the variance the spread of the draws about it.
        """
        n, k = P.shape
        cuts = np.sort(np.column_stack([np.zeros(n), P, np.ones(n)]), axis=1)
        weights = np.diff(cuts, axis=1)  # (n, k + 1)
        mids = (cuts[:, :-1] + cuts[:, 1:]) / 2
        values = np.column_stack([self.composition(np.where(P > mids[:, [i]], stop, calm)) for i in range(k + 1)])
        if reading == "expected":
            mean = np.sum(weights * values, axis=1)
        else:
            mean = self.composition(np.where(P > 0.5, stop, calm))
        return mean, np.sum(weights * (values - mean[:, None]) ** 2, axis=1)
