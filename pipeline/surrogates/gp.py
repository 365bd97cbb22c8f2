"""Kriging by scikit-learn: ``GaussianProcessRegressor``, ARD Matern-5/2 kernel plus white noise, L-BFGS-B.

The ``gp`` candidate, and the regressor inside the regime and composed
metamodels (:mod:`pipeline.surrogates.regime`). Against SMT's ``KRG`` with
COBYLA (``kriging``) on the paper study's 304 training designs: 0.2-0.5 s
per fit of a smooth response instead of 2-4 s (L-BFGS-B on the likelihood's
analytic gradient), and on f1 / f2 / max_rms, which jump, 5-fold CV R^2
0.82 / 0.90 / 0.82 against 0.80 / 0.89 / 0.80 (held-out test R^2 0.90 /
0.91 / 0.92 against 0.93 / 0.91 / 0.94). It refits with fixed or
warm-started hyperparameters (:meth:`~pipeline.surrogates.base.Surrogate.refit`):
the fit stage's cross-validation and the refine stage's rounds use that.

Kernel on the scaled inputs (bound-widths) and the standardised response:
``amplitude * Matern(length_scale per input, nu=2.5) + noise``. Matern-5/2
rather than the squared exponential: of 10 paper-study responses (f1, f2,
max_rms and seven per-condition, per-regime ones) the squared exponential
fell into the degenerate optimum (length scales at their lower bound: no two
designs correlate, the model is the mean) on 5 from length scales 1 and on 3
from 0.5, Matern-5/2 on 3 (f1, f2, max_rms, which jump) and 0; on the
per-regime ones, which the composed metamodels fit, never (and from 1 they
fit faster). Every fit starts from length scales :data:`GP_LENGTH_START`; a
degenerate fit (more than
:data:`GP_MAX_NOISE_SHARE` of the variance called noise, or every length
scale below :data:`GP_MIN_LONGEST_LENGTH`), a non-finite likelihood or an
ill-conditioned kernel matrix is retried from :data:`GP_RETRY_STARTS` and
then with the noise floor raised to :data:`GP_FALLBACK_NOISE_FLOOR`
(a fixed-hyperparameter refit that fails is optimised from its start
first). ``info`` records the hyperparameters, the likelihood, the condition
number, every start tried and its outcome, the fallback used, and
scikit-learn's warnings (e.g. a length scale at its upper bound: the
response is flat in that input).
"""
from __future__ import annotations

import warnings

import numpy as np

from .base import PREDICT_CHUNK, Surrogate, SurrogateFitError, blas_limit

GP_NU = 2.5  # Matern smoothness: twice differentiable responses, less rigid than the squared exponential
GP_LENGTH_START = 1.0  # initial length scale of every input [bound-widths]
GP_LENGTH_BOUNDS = (1e-2, 1e3)  # [bound-widths]; the upper bound means "flat in this input"
GP_AMPLITUDE_BOUNDS = (1e-2, 1e3)  # signal variance [share of the response variance]
GP_NOISE_START = 1e-4  # initial noise variance [share of the response variance]
GP_NOISE_BOUNDS = (1e-8, 1.0)  # the floor keeps interpolating fits of smooth data below condition ~1e13
GP_MAX_NOISE_SHARE = 0.5  # a fit calling more of the variance noise is the degenerate optimum: retry
GP_MIN_LONGEST_LENGTH = 0.1  # [bound-widths] shorter in every input: no two designs correlate, degenerate too
GP_RETRY_STARTS = (0.3, 3.0)  # further initial length scales [bound-widths]
GP_FALLBACK_NOISE_FLOOR = 1e-6  # raised lower bound of the noise variance of the last attempt
#: Relative decrease of the likelihood at which L-BFGS-B stops (scikit-learn's default is 2.2e-9).
GP_FTOL = 1e-7
GP_WARN_CONDITION = 1e12  # above this, info["ill_conditioned"]
GP_MAX_CONDITION = 1e15  # above this the Cholesky factor is numerically meaningless: next attempt


def _kernel(d, length, noise_bounds=GP_NOISE_BOUNDS):
    from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

    return (ConstantKernel(1.0, GP_AMPLITUDE_BOUNDS)
            * Matern(np.full(d, float(length)), GP_LENGTH_BOUNDS, nu=GP_NU)
            + WhiteKernel(GP_NOISE_START, noise_bounds))


def _lbfgs(obj_func, initial_theta, bounds):
    """scikit-learn's L-BFGS-B on the negative log marginal likelihood, stopping at :data:`GP_FTOL`."""
    from scipy.optimize import minimize

    res = minimize(obj_func, initial_theta, method="L-BFGS-B", jac=True, bounds=bounds, options={"ftol": GP_FTOL})
    return res.x, res.fun


def _train(U, z, kernel, optimize, seed):
    """A fitted ``GaussianProcessRegressor`` and scikit-learn's warnings as strings."""
    from sklearn.gaussian_process import GaussianProcessRegressor

    gp = GaussianProcessRegressor(kernel=kernel, optimizer=_lbfgs if optimize else None,
                                  normalize_y=False, random_state=seed, copy_X_train=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gp.fit(U, z)
    return gp, sorted({f"{w.category.__name__}: {w.message}" for w in caught})


def _condition(gp):
    """1-norm condition number of the kernel matrix incl. noise (LAPACK dpocon estimate from its Cholesky factor)."""
    from scipy.linalg.lapack import dpocon

    L = getattr(gp, "L_", None)
    if L is None or not np.all(np.isfinite(L)):
        return float("nan")
    K = gp.kernel_(gp.X_train_)
    K[np.diag_indices_from(K)] += gp.alpha
    rcond, info = dpocon(L, float(np.abs(K).sum(axis=0).max()), uplo="L")
    return float(1.0 / rcond) if info == 0 and rcond > 0 else float("inf")


def _params(gp):
    """(amplitude, length scales, noise) of a fitted kernel."""
    k = gp.kernel_
    return float(k.k1.k1.constant_value), np.atleast_1d(k.k1.k2.length_scale).astype(float), float(k.k2.noise_level)


def _problem(gp, need_signal):
    """None if the fit is usable, else the reason."""
    lml = float(gp.log_marginal_likelihood_value_)
    if not np.isfinite(lml):
        return "no finite likelihood"
    cond = _condition(gp)
    if not np.isfinite(cond) or cond > GP_MAX_CONDITION:
        return f"ill-conditioned kernel matrix (condition number {cond:.3g} > {GP_MAX_CONDITION:.0e})"
    amplitude, length, noise = _params(gp)
    if need_signal and noise / (noise + amplitude) > GP_MAX_NOISE_SHARE:
        return f"degenerate optimum: noise is {noise / (noise + amplitude):.0%} of the variance"
    if need_signal and length.max() < GP_MIN_LONGEST_LENGTH:
        return f"degenerate optimum: every length scale below {GP_MIN_LONGEST_LENGTH} (no two designs correlate)"
    return None


class GPSurrogate(Surrogate):
    """Kriging (scikit-learn ``GaussianProcessRegressor``), ARD Matern-5/2 + white noise, constant zero mean.

    ``info`` holds ``amplitude``, ``length_scale`` (per scaled input),
    ``length_at_bound``, ``noise`` (variance, share of the response
    variance), ``likelihood`` (log marginal), ``condition_number`` (of the
    kernel matrix incl. noise, 1-norm, LAPACK's estimate), ``ill_conditioned``, ``fallback``,
    ``attempts`` and ``warnings``. :meth:`predict_std` gives the predictive
    standard deviation.
    """

    name = "gp"

    def hyperparameters(self):
        return np.array(self.gp_.kernel_.theta, dtype=float) if self.__sklearn_is_fitted__() else None

    def _attempts(self, d):
        """(label, kernel, optimise?) in the order tried."""
        if self._start is not None:
            base = _kernel(d, GP_LENGTH_START).clone_with_theta(np.asarray(self._start, dtype=float))
            first = [(f"{self._mode} start", base, self._mode != "fixed")]
            if self._mode == "fixed":  # if the kept hyperparameters do not fit the new data: optimise from them
                first.append(("warm start", base, True))
        else:
            first = [(f"length {GP_LENGTH_START:g}", _kernel(d, GP_LENGTH_START), True)]
        retries = [(f"length {s:g}", _kernel(d, s), True) for s in GP_RETRY_STARTS]
        floor = (GP_FALLBACK_NOISE_FLOOR, GP_NOISE_BOUNDS[1])
        return first + retries + [("noise floor", _kernel(d, GP_LENGTH_START, floor), True)]

    def _fit(self, U, z):
        attempts, ok, degenerate = [], None, None
        for label, kernel, optimize in self._attempts(U.shape[1]):
            try:
                gp, caught = _train(U, z, kernel, optimize, self.seed)
                problem = _problem(gp, need_signal=optimize)
            except (np.linalg.LinAlgError, ValueError, FloatingPointError) as e:
                gp, caught, problem = None, [], f"{type(e).__name__}: {e}"
            attempts.append({"start": label, "outcome": problem or "ok"})
            if problem is None:
                ok = (gp, caught, label)
                break
            if problem.startswith("degenerate") and (
                    degenerate is None or gp.log_marginal_likelihood_value_ > degenerate[0].log_marginal_likelihood_value_):
                degenerate = (gp, caught, label)  # kept if no start does better: the data may be mostly noise
        chosen = ok or degenerate
        if chosen is None:
            self.info = {"attempts": attempts}
            raise SurrogateFitError("Gaussian-process fit failed from every start: "
                                    + "; ".join(f"{a['start']}: {a['outcome']}" for a in attempts)
                                    + ". Check the training data for duplicate designs or outliers.")
        self.gp_, caught, label = chosen
        self.info = self._describe(attempts, label, caught)

    def _describe(self, attempts, label, caught):
        amplitude, length, noise = _params(self.gp_)
        cond = _condition(self.gp_)
        lo, hi = GP_LENGTH_BOUNDS
        return {"kernel": f"Matern(nu={GP_NU}) ARD + white noise", "optimizer": "L-BFGS-B",
                "amplitude": amplitude, "length_scale": [float(v) for v in length],
                "length_at_bound": [bool(v <= lo * 1.0001 or v >= hi * 0.9999) for v in length],
                "noise": noise, "likelihood": float(self.gp_.log_marginal_likelihood_value_),
                "condition_number": cond, "ill_conditioned": bool(cond > GP_WARN_CONDITION),
                "fallback": None if label == attempts[0]["start"] else label, "attempts": attempts,
                "warnings": caught}

    def _predict(self, U):
        # the posterior mean k(U, X_train) alpha from the fitted attributes, as GaussianProcessRegressor.predict
        # computes it (the white-noise term is zero off the training points), without its input checks (which
        # cost more than the product for the optimiser's populations)
        gp = self.gp_
        return gp.kernel_.k1(U, gp.X_train_) @ gp.alpha_

    def _mean_std(self, U):
        # GaussianProcessRegressor.predict(U, return_std=True) from the fitted attributes, the same operations
        # (so the same values), with the kernel between U and the training designs computed once for both
        from scipy.linalg import solve_triangular

        gp = self.gp_
        K = gp.kernel_.k1(U, gp.X_train_)
        V = solve_triangular(gp.L_, K.T, lower=True, check_finite=False)
        var = gp.kernel_.diag(U).copy()  # the white noise included, as scikit-learn's predictive variance
        var -= np.einsum("ij,ji->i", V.T, V)
        return K @ gp.alpha_, np.sqrt(np.maximum(var, 0.0))  # negative variances (round-off) clipped to 0

    def predict_mean_std(self, X):
        """Prediction and predictive standard deviation at ``X`` (n, d), natural units, in one pass ->
        (ndarray (n,), ndarray (n,)): :meth:`predict` and :meth:`predict_std`, the kernel computed once.

        With ``log_response`` the deviation of log(y) times the predicted y
        (first order).
        """
        self._check_fitted()
        U = self._scale(X)
        z, s = np.empty(len(U)), np.empty(len(U))
        with blas_limit():
            for i in range(0, len(U), PREDICT_CHUNK):
                z[i:i + PREDICT_CHUNK], s[i:i + PREDICT_CHUNK] = self._mean_std(U[i:i + PREDICT_CHUNK])
        t = self.y_mean_ + self.y_std_ * z
        s = self.y_std_ * s
        return (np.exp(t), np.exp(t) * s) if self.log_response else (t, s)

    def predict_std(self, X):
        """Predictive standard deviation at ``X`` (n, d), natural units -> ndarray, shape (n,)
        (:meth:`predict_mean_std`)."""
        return self.predict_mean_std(X)[1]
