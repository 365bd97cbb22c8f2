"""The sensitivity stage: Sobol' sensitivity of the responses on the selected metamodels (paper Section 4.4, Fig. 13).

The metamodels are the final ones, after the refine stage's infill
(``metamodels``, not ``metamodels_initial``): the indices describe the
metamodels the final front and optimum were predicted with.

The inputs are independent and uniform over the design bounds: L1, L3, Dz, Dd
continuous (``scipy.stats.uniform``), n discrete uniform over its integer
levels (``scipy.stats.randint``), so the metamodels are only asked about
integer n. ``scipy.stats.sobol_indices`` (Saltelli 2010 estimators, ``n_base``
Sobol' base points, ``n_base * (d + 2)`` metamodel evaluations per response,
all responses in one call) gives the first-order and total indices;
``bootstrap`` (BCa, ``n_resamples``) their confidence intervals.

Normalisation. The paper's Fig. 13 reports each variable's share of the
sensitivity in percent; here ``share_percent = 100 * S_T,i / sum_j S_T,j``,
the total index of variable i over the sum of the total indices of all five
variables of that response (point estimates). Total indices count interactions
once per variable involved, so their sum exceeds 1 when variables interact;
the share is a ranking, not a variance decomposition (``first_order`` is).

Distinguishable. ``distinguishable`` is True when the lower bound of the total
index's confidence interval is above :data:`ZERO_INDEX_TOL`, 0.1 % of the
response variance, not above 0. The total-index estimator is a mean of
squares, so its bootstrap lower bound is > 0 for any input the metamodel
depends on at all: on the paper sample the Kriging of f1 has length scales of
~300 bound-widths in L1, L3 and Dd and total indices of 1e-10 to 1e-7 with
intervals well clear of 0, "distinguishable from zero" and meaningless. A
floor at 0.1 % of the variance (far below the metamodels' own error, 1 - R^2
~ 7 % there) keeps the flag to effects worth a sentence. For an exactly zero
effect the bootstrap distribution collapses, scipy's BCa interval is NaN
(scipy warns ``DegenerateDataWarning``; caught here) and the NaN is kept.
"""
from __future__ import annotations

import warnings
from contextlib import contextmanager

import numpy as np
import pandas as pd

from . import StageError

ZERO_INDEX_TOL = 1e-3  # total-index CI lower bounds up to this share of the variance count as zero

SOBOL_COLUMNS = ["response", "variable", "first_order", "first_low", "first_high", "total", "total_low",
                 "total_high", "share_percent", "distinguishable"]


def input_distributions(space):
    """Frozen scipy distributions of the design variables of ``space`` (its order): uniform, integers on
    their levels."""
    from scipy import stats

    dists = []
    for integer, lo, hi in zip(space.integer, space.lower, space.upper):
        if integer:
            dists.append(stats.randint(int(round(lo)), int(round(hi)) + 1))  # lo .. hi inclusive
        else:
            dists.append(stats.uniform(loc=float(lo), scale=float(hi - lo)))
    return dists


@contextmanager
def _seeded_global_rng(seed):
    """Seed numpy's global RandomState for the block, then restore it.

    ``SobolResult.bootstrap`` takes no ``rng`` and calls ``scipy.stats.bootstrap``
    without one, which then draws from numpy's global RandomState; seeding it
    makes the intervals reproducible.
    """
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        yield
    finally:
        np.random.set_state(state)


def _bootstrap(res, section):
    """Bootstrap confidence intervals; scipy's warning about NaN (degenerate) intervals is expected and dropped."""
    from scipy.stats import DegenerateDataWarning

    with warnings.catch_warnings(record=True) as caught, _seeded_global_rng(section.seed), \
            np.errstate(invalid="ignore", divide="ignore"):  # BCa acceleration 0/0 of a zero-effect variable
        warnings.simplefilter("always")
        boot = res.bootstrap(confidence_level=section.confidence, n_resamples=section.n_resamples)
    for w in caught:
        if not issubclass(w.category, DegenerateDataWarning):  # not ours to swallow
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return boot


def sensitivity(models: dict, section, problem) -> pd.DataFrame:
    """Sobol' indices of every response's metamodel over the design space.

    Parameters
    ----------
    models : dict
        Response name -> fitted metamodel with ``predict(X) -> (n,)``, X of
        shape (n, d) in natural units (the design space's order).
    section : SensitivitySection
        n_base (a power of two), n_resamples, confidence, seed.
    problem : Problem
        Its design space.

    Returns
    -------
    DataFrame
        One row per response x variable: :data:`SOBOL_COLUMNS`.
    """
    from scipy.stats import sobol_indices

    if not models:
        raise StageError("sensitivity: no metamodels given; run the fit stage first")
    responses = list(models)
    d = len(problem.space)

    def func(x):  # x: (d, n) -> (s, n)
        X = np.asarray(x, dtype=float).T
        return np.vstack([np.asarray(models[r].predict(X), dtype=float).reshape(1, -1) for r in responses])

    res = sobol_indices(func=func, n=section.n_base, dists=input_distributions(problem.space),
                        rng=section.seed)
    boot = _bootstrap(res, section)

    def grid(a):  # scipy squeezes a single response to (d,)
        return np.asarray(a, dtype=float).reshape(len(responses), d)

    first, total = grid(res.first_order), grid(res.total_order)
    f_ci, t_ci = boot.first_order.confidence_interval, boot.total_order.confidence_interval
    f_lo, f_hi, t_lo, t_hi = grid(f_ci.low), grid(f_ci.high), grid(t_ci.low), grid(t_ci.high)

    rows = []
    for i, r in enumerate(responses):
        s = total[i].sum()
        share = 100.0 * total[i] / s if s > 0 else np.full(d, np.nan)
        for j, v in enumerate(problem.space.names):
            rows.append(dict(response=r, variable=v, first_order=first[i, j], first_low=f_lo[i, j],
                             first_high=f_hi[i, j], total=total[i, j], total_low=t_lo[i, j],
                             total_high=t_hi[i, j], share_percent=share[j],
                             distinguishable=bool(np.isfinite(t_lo[i, j]) and t_lo[i, j] > ZERO_INDEX_TOL)))
    df = pd.DataFrame(rows, columns=SOBOL_COLUMNS)
    df["distinguishable"] = df["distinguishable"].astype(bool)
    return df


def run(inputs, section, problem):
    """Stage adapter (:mod:`pipeline.graph`): ``metamodels`` (the final, refined ones) -> ``sobol.csv``."""
    return {"sobol.csv": sensitivity(inputs["metamodels"], section, problem)}
