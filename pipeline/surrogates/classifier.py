"""The classifier of the orbit regime: P(a design's steady state at a condition rides a travel stop).

Logistic regression (scikit-learn) on polynomial features of the design
variables, scaled to the unit cube or log-scaled (a boundary along products
of powers, such as the orifice area n Dz^2, is a plane in the log inputs),
with the input space, the degree and the regularisation chosen together by
inner stratified cross-validation on the Brier score: the mean squared error
of the probability, which is what the probability-weighted mixture of
:mod:`pipeline.surrogates.regime` pays (its error at a jump of height h is h
times the probability's). On the paper sample, from rest, it made fewer
cross-validated mistakes at 1 Hz than a Gaussian-process classifier, an RBF
SVM or a random forest (51 of 912 against 57-82). On the worst orbits a
Gaussian-process classifier made fewer at 2 Hz (19 of 304 against 26) but
its probabilities gave the composed f1 a lower CV R^2 (0.931 against 0.955),
at ~1 s per fit against a few milliseconds. At 1 Hz on the worst orbits the
choice is a plane in the log inputs (inner-CV Brier skill 0.96-0.99).
"""
from __future__ import annotations

import numpy as np
from sklearn.base import BaseEstimator

CLASSIFIER_SPACES = ("log", "unit")  # inputs of the classifier: log-scaled or scaled to the unit cube
CLASSIFIER_DEGREES = (1, 2)  # polynomial features: a plane, or a quadric (21 terms in five inputs)
CLASSIFIER_CS = (1.0, 10.0, 100.0, 1000.0)  # inverse regularisations tried by the inner CV
CLASSIFIER_CV_FOLDS = 5  # inner stratified folds choosing the regularisation
CLASSIFIER_SOLVER = "newton-cholesky"  # 6-10 Newton steps where lbfgs took 24-134 iterations (21 features)
CLASSIFIER_MAX_ITER = 1000


class RegimeClassifier(BaseEstimator):
    """P(stop regime | design): logistic regression on polynomial features of the scaled or log-scaled inputs.

    The input space (:data:`CLASSIFIER_SPACES`), the degree
    (:data:`CLASSIFIER_DEGREES`) and the inverse regularisation
    (:data:`CLASSIFIER_CS`) are chosen together by inner stratified CV on the
    Brier score (the mean squared error of the probability: the mixture's
    error at a jump of height h is h times it), unless given.

    Parameters
    ----------
    lower, upper : array_like, shape (d,)
        Bounds of the design variables (natural units, > 0 for the log space).
    seed : int
        Seeds the inner folds.

    Attributes
    ----------
    space_, degree_, C_
        The chosen input space, degree and inverse regularisation.
    skill_ : float
        The inner CV's Brier skill score (NaN when the choice was given).
    train_accuracy_ : float
    model_ : Pipeline
        The fitted scikit-learn pipeline (features, scaling, logistic regression).
    """

    def __init__(self, lower, upper, seed=0):
        self.lower = lower
        self.upper = upper
        self.seed = seed

    def _features(self, X, space):
        lower, upper = np.asarray(self.lower, float), np.asarray(self.upper, float)
        if space == "log":
            return (np.log(X) - np.log(lower)) / (np.log(upper) - np.log(lower))
        return (X - lower) / (upper - lower)

    @staticmethod
    def _pipeline(degree, C):
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import PolynomialFeatures, StandardScaler

        return make_pipeline(PolynomialFeatures(degree=degree), StandardScaler(),
                             LogisticRegression(C=float(C), solver=CLASSIFIER_SOLVER, max_iter=CLASSIFIER_MAX_ITER))

    def _choose(self, X, labels):
        """The (space, degree, C) with the least inner-CV Brier score (the first on ties).

        By hand rather than ``cross_val_predict`` per candidate: that gives the
        same probabilities to the digit but recomputes each fold's features and
        scaling for every C and validates its input at every call: 1.3-2.5x the
        time of a choice on the paper sample's stop labels (the fit and refine
        stages make dozens of choices).
        """
        from sklearn.linear_model import LogisticRegression
        from sklearn.model_selection import StratifiedKFold
        from sklearn.preprocessing import PolynomialFeatures, StandardScaler

        folds = list(StratifiedKFold(min(CLASSIFIER_CV_FOLDS, int(min(labels.sum(), (~labels).sum()))),
                                     shuffle=True, random_state=self.seed).split(X, labels))
        p = {(s, d, C): np.empty(len(labels)) for s in CLASSIFIER_SPACES for d in CLASSIFIER_DEGREES
             for C in CLASSIFIER_CS}
        for space in CLASSIFIER_SPACES:
            for degree in CLASSIFIER_DEGREES:
                F = PolynomialFeatures(degree=degree).fit_transform(self._features(X, space))
                for tr, te in folds:  # the features of a fold once, then every C
                    scale = StandardScaler().fit(F[tr])
                    Ftr, Fte = scale.transform(F[tr]), scale.transform(F[te])
                    for C in CLASSIFIER_CS:
                        head = LogisticRegression(C=C, solver=CLASSIFIER_SOLVER, max_iter=CLASSIFIER_MAX_ITER)
                        p[space, degree, C][te] = head.fit(Ftr, labels[tr]).predict_proba(Fte)[:, 1]
        brier = {key: float(np.mean((q - labels) ** 2)) for key, q in p.items()}
        best = min(brier, key=brier.get)  # dicts keep insertion order: the first of equals
        return best, brier[best]

    def fit(self, X, labels, choice=None):
        """Fit on designs (n, d) and bool labels (n,); ``choice`` (space, degree, C) given: no inner CV.

        With the inner CV, ``skill`` is its Brier skill score: 1 - Brier /
        the Brier of always predicting the share of stop designs (1: perfect,
        0: no better than the share); NaN when ``choice`` was given.
        """
        labels = np.asarray(labels, dtype=bool)
        self.skill_ = float("nan")
        if choice is None:
            choice, brier = self._choose(X, labels)
            share = float(np.mean(labels))
            self.skill_ = 1.0 - brier / (share * (1.0 - share))
        self.space_, self.degree_, self.C_ = choice
        F = self._features(X, self.space_)
        self.model_ = self._pipeline(self.degree_, self.C_).fit(F, labels)
        self.train_accuracy_ = float(self.model_.score(F, labels))
        self._unpack()
        return self

    def _unpack(self):
        """The fitted pipeline's parameters as arrays, for :meth:`predict_proba`."""
        poly, scaler, head = (step for _, step in self.model_.steps)
        self.powers_ = poly.powers_.astype(float)  # (features, d)
        self.mean_, self.scale_ = scaler.mean_, scaler.scale_
        self.coef_, self.intercept_ = head.coef_[0], float(head.intercept_[0])

    def predict_proba(self, X):
        """P(stop regime) at designs (n, d) -> (n,).

        The fitted pipeline's arithmetic written out (monomials, standard
        scaling, the logistic of the linear score): scikit-learn's
        ``predict_proba`` validates its input at each of the pipeline's steps,
        ~3 ms per call, which was 60 % of NSGA-II's and the polish's time.
        """
        from scipy.special import expit

        F = self._features(np.atleast_2d(np.asarray(X, dtype=float)), self.space_)
        monomials = np.prod(F[:, None, :] ** self.powers_[None], axis=2)
        return expit(((monomials - self.mean_) / self.scale_) @ self.coef_ + self.intercept_)
