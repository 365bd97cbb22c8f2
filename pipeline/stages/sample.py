"""The sample stage: Latin-hypercube sample of the design space (paper Section 4.2).

Continuous variables are scaled from the hypercube to their bounds; an
integer variable takes its hypercube column in equal strata, one per level,
so every integer level gets the same share of the points (within one).
"""
from __future__ import annotations

import numpy as np

from ..problem import design_table


def unit_hypercube(n_samples, n_dims, method, seed):
    """A space-filling Latin hypercube on [0, 1)^d."""
    if method == "scipy-lhs":
        from scipy.stats import qmc

        return qmc.LatinHypercube(d=n_dims, optimization="random-cd", rng=seed).random(n_samples)
    from smt.sampling_methods import LHS

    criterion = {"smt-ese": "ese", "smt-maximin": "maximin"}[method]
    lhs = LHS(xlimits=np.array([[0.0, 1.0]] * n_dims), criterion=criterion, seed=seed)
    return np.clip(lhs(n_samples), 0.0, np.nextafter(1.0, 0.0))


def to_designs(u, space):
    """Map unit-cube points to designs of ``space``; integer columns by equal strata per level."""
    x = space.from_unit(u)
    for j in np.flatnonzero(space.integer):
        levels = np.arange(int(space.lower[j]), int(space.upper[j]) + 1)
        x[:, j] = levels[np.minimum((u[:, j] * len(levels)).astype(int), len(levels) - 1)]
    return x


def sample(section, problem):
    """Draw the sample.

    Parameters
    ----------
    section : SampleSection
        ``n_samples``, ``method``, ``seed``.
    problem : Problem
        Its design space, and its derived quantities for the table.

    Returns
    -------
    DataFrame
        ``sample_id``, the design variables (integers as int64), the derived quantities.
    """
    u = unit_hypercube(section.n_samples, len(problem.space), section.method, section.seed)
    return design_table(problem, to_designs(u, problem.space), np.arange(section.n_samples))


def run(inputs, section, problem):
    """Stage adapter (:mod:`pipeline.graph`): no inputs -> ``samples.parquet``."""
    return {"samples.parquet": sample(section, problem)}
