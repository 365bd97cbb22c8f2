"""The shared part of every metamodel: input scaling, response transform, timing, refits.

A metamodel follows scikit-learn's estimator contract: ``fit(X, y) -> self``,
``predict(X) -> (n,)``. Inputs are scaled to the unit cube with the design
bounds given at construction (so length scales are in bound-widths), the
response is standardised (zero mean, unit deviation; after ``log`` with
``log_response=True``) and ``predict`` undoes both.

Every metamodel is a :class:`sklearn.base.BaseEstimator`: each setting is
a constructor parameter stored under its own name (``get_params``,
``set_params`` and :func:`sklearn.base.clone` work), what a fit learns sits
in attributes ending in ``_`` (``lower_``, ``upper_``, ``y_mean_``,
``y_std_``, ``n_train_``, the fitted model). ``info``, ``fit_time_s`` and
``n_train`` stay readable as before (the stages report them).

``refit`` makes a new metamodel of the same kind on new data, starting from
this one's hyperparameters (``hyperparameters()``): ``"fixed"`` keeps them and
only re-solves the model, ``"warm"`` optimises them again from there,
``"search"`` is a fit from scratch. Kinds without hyperparameters to reuse
(SMT's models, the response surface) fit from scratch in every mode and say
so in ``info["refit"]``.
"""
from __future__ import annotations

import contextlib
import time
from dataclasses import dataclass

import numpy as np
from sklearn.base import BaseEstimator, clone

BLAS_THREADS = 1  # per fit / predict: multithreaded BLAS was 20x slower for these small systems under load
PREDICT_CHUNK = 4096  # rows per predict call (SMT's Kriging builds n x n_train x d distance arrays)
#: How ``refit`` treats the hyperparameters of the model it starts from.
REFIT_MODES = ("fixed", "warm", "search")

_LIMITED = 0  # depth of open blas_limit() contexts
_CONTROLLER = None  # threadpoolctl's view of the loaded BLAS / OpenMP libraries, made at the first fit or predict


@contextlib.contextmanager
def blas_limit():
    """BLAS and OpenMP limited to :data:`BLAS_THREADS` threads; nested uses cost nothing.

    ``threadpool_limits`` scans the process's loaded libraries on every entry
    (2-3 ms, more than predicting 100 designs): the scan is done once and
    kept, and a composed metamodel's dozen parts enter the limit once.
    """
    global _LIMITED, _CONTROLLER
    if _LIMITED:
        yield
        return
    if _CONTROLLER is None:
        from threadpoolctl import ThreadpoolController

        _CONTROLLER = ThreadpoolController()
    with _CONTROLLER.limit(limits=BLAS_THREADS):
        _LIMITED += 1
        try:
            yield
        finally:
            _LIMITED -= 1


class SurrogateFitError(RuntimeError):
    """A metamodel could not be fitted (its message says why; ``info`` of the model has the details)."""


@dataclass(frozen=True)
class ConditionData:
    """Per-condition values a response is composed from (for the composed metamodels).

    Attributes
    ----------
    values : ndarray, shape (n, k)
        The per-condition quantity of each training design (e.g. the RMS body
        acceleration [m/s^2] or the peak side force [N] of each condition).
    regimes : ndarray of bool, shape (n, k), or None
        True where the design's steady state at the condition rides a travel
        stop (None: no labels).
    labels : tuple of str
        One name per condition (column), e.g. ``"T20_f1"``.
    """

    values: np.ndarray
    regimes: np.ndarray | None
    labels: tuple

    def rows(self, idx):
        """The same data for the training designs ``idx`` only."""
        return ConditionData(self.values[idx], None if self.regimes is None else self.regimes[idx], self.labels)


class Surrogate(BaseEstimator):
    """Shared scaling, response transform, timing and checks; subclasses fit ``(U, z)``.

    Parameters
    ----------
    lower, upper : array_like, shape (d,)
        Bounds of the inputs in natural units; inputs are scaled to [0, 1]
        with them (checked by ``fit``: equal length, upper > lower).
    seed : int
        Seeds the optimiser starts and the inner folds.
    log_response : bool
        Fit log(y) and predict exp of the fit (y must be > 0).

    Attributes
    ----------
    name : str
    fit_time_s : float
        Wall time of the last ``fit`` [s] (NaN before).
    info : dict
        What the fit chose and how it went (JSON-serialisable; empty before).
    n_train : int
        Training designs of the last fit (0 before; ``n_train_``).
    """

    name = "surrogate"
    fit_time_s = float("nan")  # until a fit sets its own
    _start = None  # hyperparameters to start from (set by refit on its new, unfitted model)
    _mode = "search"

    def __init__(self, lower, upper, seed=0, log_response=False):
        self.lower = lower
        self.upper = upper
        self.seed = seed
        self.log_response = log_response

    def __sklearn_is_fitted__(self):
        return hasattr(self, "n_train_")

    @property
    def n_train(self):
        return getattr(self, "n_train_", 0)

    @property
    def info(self):
        return self.__dict__.setdefault("info_", {})

    @info.setter
    def info(self, value):
        self.info_ = value

    def __repr__(self, N_CHAR_MAX=700):
        return f"{type(self).__name__}(name={self.name!r}, fitted={self.__sklearn_is_fitted__()}, n_train={self.n_train})"

    def _bounds(self):
        """(lower, upper) as float arrays, checked."""
        lower = np.asarray(self.lower, dtype=float).ravel()
        upper = np.asarray(self.upper, dtype=float).ravel()
        if lower.shape != upper.shape or not np.all(upper > lower):
            raise ValueError(f"bounds must have equal length and upper > lower; got {lower}, {upper}")
        return lower, upper

    def _start_fit(self):
        """Forget the previous fit's state; the checked bounds in ``lower_``, ``upper_``."""
        for key in [k for k in vars(self) if k.endswith("_") and not k.startswith("_")]:
            delattr(self, key)
        self.lower_, self.upper_ = self._bounds()

    # -- scaling -----------------------------------------------------------
    def _scale(self, X):
        X = np.asarray(X, dtype=float)
        if X.ndim != 2 or X.shape[1] != self.lower_.size:
            raise ValueError(f"X must have shape (n, {self.lower_.size}); got {X.shape}")
        if not np.all(np.isfinite(X)):
            raise ValueError("X must be finite")
        return (X - self.lower_) / (self.upper_ - self.lower_)

    def _forward(self, y):
        y = np.asarray(y, dtype=float).ravel()
        if not np.all(np.isfinite(y)):
            raise ValueError("y must be finite (drop failed designs before fitting)")
        if self.log_response:
            if np.any(y <= 0):
                raise ValueError("log_response=True needs y > 0; found values <= 0")
            y = np.log(y)
        return y

    def _check_fitted(self):
        if not self.__sklearn_is_fitted__():
            raise RuntimeError(f"{self.name} metamodel is not fitted: call fit(X, y) first")

    # -- estimator interface ------------------------------------------------
    def fit(self, X, y, regime=None, conditions=None):
        """Fit on designs ``X`` (n, d) in natural units and responses ``y`` (n,).

        ``regime`` (n,) of bool, optional: which designs ride a travel stop
        (the regime metamodels use it, the others ignore it). ``conditions``
        (:class:`ConditionData`), optional: the per-condition values ``y`` is
        composed from (only the composed metamodels use it).
        """
        self._start_fit()
        U = self._scale(X)
        self._regime = None if regime is None else np.asarray(regime, dtype=bool).ravel()
        if self._regime is not None and len(self._regime) != len(U):
            raise ValueError(f"X has {len(U)} rows but regime has {len(self._regime)}")
        t = self._forward(y)
        if len(t) != len(U):
            raise ValueError(f"X has {len(U)} rows but y has {len(t)}")
        if len(t) < 2:
            raise ValueError("need at least 2 training points")
        y_mean = float(np.mean(t))
        std = float(np.std(t))
        y_std = std if std > 0 else 1.0
        z = (t - y_mean) / y_std
        self.info = {}
        t0 = time.perf_counter()
        with blas_limit():
            self._fit(U, z)
        self.fit_time_s = time.perf_counter() - t0
        self.y_mean_, self.y_std_ = y_mean, y_std
        self.n_train_ = len(z)
        return self

    def predict(self, X):
        """Predicted responses at ``X`` (n, d), natural units -> ndarray, shape (n,)."""
        self._check_fitted()
        U = self._scale(X)
        z = np.empty(len(U))
        with blas_limit():
            for i in range(0, len(U), PREDICT_CHUNK):
                z[i:i + PREDICT_CHUNK] = self._predict(U[i:i + PREDICT_CHUNK])
        t = self.y_mean_ + self.y_std_ * z
        return np.exp(t) if self.log_response else t

    # -- refits ----------------------------------------------------------------
    def hyperparameters(self):
        """What a refit can start from (None: nothing to reuse, every refit is a fit from scratch)."""
        return None

    def clone(self):
        """An unfitted metamodel with the same settings (:func:`sklearn.base.clone`)."""
        return clone(self)

    def refit(self, X, y, regime=None, conditions=None, hyperparameters="warm"):
        """A new metamodel of this kind fitted to ``(X, y)``, starting from this one's hyperparameters.

        Parameters
        ----------
        X, y, regime, conditions
            As for :meth:`fit`.
        hyperparameters : {"fixed", "warm", "search"}
            Keep this fit's hyperparameters and only re-solve, optimise them
            again starting from this fit's, or fit from scratch.

        Returns
        -------
        Surrogate
            A new fitted metamodel (this one is unchanged).
        """
        if hyperparameters not in REFIT_MODES:
            raise ValueError(f"hyperparameters={hyperparameters!r}: allowed {', '.join(REFIT_MODES)}")
        self._check_fitted()
        new = self.clone()
        start = self.hyperparameters()
        if start is not None and hyperparameters != "search":
            new._start, new._mode = start, hyperparameters
        new.fit(X, y, regime=regime, conditions=conditions)
        new.info["refit"] = new._mode if start is not None else "search (no hyperparameters to reuse)"
        return new

    def _fit(self, U, z):  # pragma: no cover - abstract
        raise NotImplementedError

    def _predict(self, U):  # pragma: no cover - abstract
        raise NotImplementedError
