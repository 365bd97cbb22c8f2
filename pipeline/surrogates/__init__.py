"""Metamodels of the study's responses behind one fit / predict interface.

The candidates of :data:`METAMODELS` (paper Section 4.3: Kriging, RBF and a
response surface, and the regime-aware kinds of issue 9), each a small class
following scikit-learn's estimator contract (:mod:`.base`):

- :mod:`.gp`: ``gp``, Kriging by scikit-learn (ARD Matern-5/2 + noise,
  L-BFGS-B; fast, refits warm);
- :mod:`.regime`: ``gp_regimes`` (a classifier of the stop regime and a
  ``gp`` per regime, mixed by the classifier's probability) and
  ``gp_composed`` (a ``gp`` per condition and orbit regime, composed into
  f1 = mean + lambda sigma, max_rms or f2 = max over the conditions);
- :mod:`.smt`: ``kriging`` (SMT KRG), ``kriging_regimes``, ``rbf``,
  ``rbf_regularized`` (SMT RBF) and ``quadratic`` (scikit-learn).

Every metamodel is a scikit-learn estimator (``get_params``, ``set_params``,
:func:`sklearn.base.clone`; every setting a constructor parameter) and has
``fit(X, y, regime=None, conditions=None) -> self``,
``predict(X) -> (n,)``, ``refit(X, y, ..., hyperparameters=...)``,
``name``, ``fit_time_s`` and ``info``; some also ``predict_std(X)`` and
``predict_proba_regime(X)``.
"""
from __future__ import annotations

from .base import REFIT_MODES, ConditionData, Surrogate, SurrogateFitError
from .gp import GPSurrogate
from .composition import Composition
from .regime import COMPOSED, REGIME_READINGS, ComposedSurrogate, RegimeGPSurrogate
from .shared import shared_fits
from .smt import (KrigingSurrogate, QuadraticSurrogate, RBFSurrogate, RegimeKrigingSurrogate,
                  RegularizedRBFSurrogate)

__all__ = ["DEFAULT_CANDIDATES", "METAMODELS", "COMPOSED", "REGIME_READINGS", "REFIT_MODES", "ConditionData", "Composition", "Surrogate",
           "SurrogateFitError", "make_surrogate", "shared_fits"]

_CLASSES = {
    "gp_composed": ComposedSurrogate,
    "gp_regimes": RegimeGPSurrogate,
    "gp": GPSurrogate,
    "kriging": KrigingSurrogate,
    "kriging_regimes": RegimeKrigingSurrogate,
    "rbf": RBFSurrogate,
    "rbf_regularized": RegularizedRBFSurrogate,
    "quadratic": QuadraticSurrogate,
}
#: Names of the candidate metamodels (``fit.candidates``).
METAMODELS = tuple(_CLASSES)
#: The default ``fit.candidates``: the kinds that won a response on the paper study (the others stay available).
DEFAULT_CANDIDATES = ("gp_composed", "gp_regimes")


def make_surrogate(name, lower, upper, seed=0, log_response=False, composition=None, regime_reading=None):
    """An unfitted metamodel by name.

    Parameters
    ----------
    name : str
        One of :data:`METAMODELS`.
    lower, upper : array_like, shape (d,)
        Bounds of the inputs in natural units (DESIGN_VARIABLES order: L1, L3,
        Dz, Dd [m], n [-]); inputs are scaled to [0, 1] with them.
    seed : int
        Seeds the optimiser starts and the inner folds.
    log_response : bool
        Fit log(y) and predict exp of the fit (y must be > 0).
    composition : Composition, optional
        How a composed metamodel (:data:`COMPOSED`) makes the response of the
        per-condition values; required for those, ignored by the others.
    regime_reading : str, optional
        How a regime metamodel (``gp_regimes``, ``gp_composed``) reads its two
        regimes (:data:`REGIME_READINGS`; default its class's, ``likeliest``);
        ignored by the others.

    Returns
    -------
    Surrogate
    """
    try:
        cls = _CLASSES[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown metamodel {name!r}; allowed: {', '.join(METAMODELS)}") from None
    params = {"seed": seed, "log_response": log_response}
    if name in COMPOSED:
        if composition is None:
            raise ValueError(f"metamodel {name!r} needs a composition (which response of which per-condition "
                             "values)")
        params["composition"] = composition
    if regime_reading is not None and "regime_reading" in cls._get_param_names():
        if regime_reading not in REGIME_READINGS:
            raise ValueError(f"regime_reading {regime_reading!r}; allowed: {', '.join(REGIME_READINGS)}")
        params["regime_reading"] = regime_reading
    model = cls(lower, upper, **params)
    model._bounds()  # equal lengths, upper > lower: say so now rather than at the first fit
    return model
