"""The sample stage: Latin-hypercube sample of the design space (paper Section 4.2).

Continuous variables (L1, L3, Dz, Dd) are scaled from the hypercube to their
bounds; the integer n takes the hypercube column in equal strata, one per
level, so every integer level gets the same share of the points (within one).
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..model.parameters import DESIGN_VARIABLES, INTEGER_VARIABLES
from ..model.study import crank_length_of


def unit_hypercube(n_samples, n_dims, method, seed):
    """A space-filling Latin hypercube on [0, 1)^d."""
    if method == "scipy-lhs":
        from scipy.stats import qmc

        return qmc.LatinHypercube(d=n_dims, optimization="random-cd", rng=seed).random(n_samples)
    from smt.sampling_methods import LHS

    criterion = {"smt-ese": "ese", "smt-maximin": "maximin"}[method]
    lhs = LHS(xlimits=np.array([[0.0, 1.0]] * n_dims), criterion=criterion, seed=seed)
    return np.clip(lhs(n_samples), 0.0, np.nextafter(1.0, 0.0))


def to_designs(u, lower, upper):
    """Map unit-cube points to designs; integer columns by equal strata per level."""
    x = lower + u * (upper - lower)
    for name in INTEGER_VARIABLES:
        j = DESIGN_VARIABLES.index(name)
        levels = np.arange(int(lower[j]), int(upper[j]) + 1)
        x[:, j] = levels[np.minimum((u[:, j] * len(levels)).astype(int), len(levels) - 1)]
    return x


def sample(section, lower, upper, params):
    """Draw the sample.

    Parameters
    ----------
    section : SampleSection
        ``n_samples``, ``method``, ``seed``.
    lower, upper : ndarray, shape (5,)
        Design bounds (DESIGN_VARIABLES order).
    params : ISUParameters
        For the derived crank length L2.

    Returns
    -------
    DataFrame
        ``sample_id``, L1, L3, Dz, Dd [m], n [-], L2 [m].
    """
    u = unit_hypercube(section.n_samples, len(DESIGN_VARIABLES), section.method, section.seed)
    x = to_designs(u, np.asarray(lower, float), np.asarray(upper, float))
    df = pd.DataFrame(x, columns=list(DESIGN_VARIABLES))
    df["n"] = df["n"].astype(np.int64)
    df.insert(0, "sample_id", np.arange(len(df), dtype=np.int64))
    df["L2"] = crank_length_of(x, params)
    return df


def run(inputs, section, ctx):
    """Stage adapter (:mod:`pipeline.graph`): no inputs -> ``samples.parquet``."""
    return {"samples.parquet": sample(section, ctx.lower, ctx.upper, ctx.params)}
