"""The gaps of a two-objective front and the designs halfway across them (path relinking on the full model).

A verified front found by a metamodel's picks and a walk from its ends is
sparse in places: two neighbours on it, (f1_a, f2_a) and (f1_b, f2_b) with
f1_a < f1_b, leave a rectangle of (f1_b - f1_a)(f2_a - f2_b) that no design
covers, the most hypervolume one design between them can add. Where the
front is a curve through the design space (the ISU's: L1 at the L2 limit,
L3 at its bound, the orifices' area and Dd varying together), the design
halfway between the two neighbours in the model's inputs lands on it or
near it: the relinking of two elite solutions of scatter search and path
relinking (Glover, Laguna, Marti 2000), here one step at the midpoint and
judged on the full model.
"""
from __future__ import annotations

import numpy as np

#: A midpoint's features within this of the target (max-norm, bound-widths of the features) reach it.
MIDPOINT_TOL = 1e-6


def front_gaps(F):
    """The gaps between neighbours of a two-objective front.

    Parameters
    ----------
    F : ndarray, shape (k, 2)
        Non-dominated objective values (minimised), any order.

    Returns
    -------
    order : ndarray of int, shape (k,)
        The rows of F by increasing first objective.
    areas : ndarray, shape (k - 1,)
        The rectangle between the neighbours ``order[i]`` and ``order[i + 1]``.
    """
    F = np.asarray(F, dtype=float)
    if F.ndim != 2 or F.shape[1] != 2:
        raise ValueError(f"front gaps need two objectives; got values of shape {F.shape}")
    order = np.lexsort((F[:, 1], F[:, 0]))
    G = F[order]
    return order, np.maximum(np.diff(G[:, 0]), 0.0) * np.maximum(-np.diff(G[:, 1]), 0.0)


def input_scaler(space, features=None):
    """``scale(X) -> ndarray (n, k)``: designs in the model's inputs, scaled to their bounds (the features'
    when given, else the design space's unit cube)."""
    if features is None:
        return lambda X: space.to_unit(np.atleast_2d(X))
    lo, hi = np.asarray(features.lower, float), np.asarray(features.upper, float)
    return lambda X: (features(np.atleast_2d(X)) - lo) / (hi - lo)


def midpoint(a, b, space, features=None):
    """The design halfway between designs ``a`` and ``b`` in the model's inputs.

    ``features`` (:class:`pipeline.problem.Features`, optional; default the
    design variables themselves) are what the full model depends on: the
    target is the mean of a's and b's features, scaled to the features'
    bounds. The integer variables take a's levels (b's when a's cannot reach
    the target within the bounds); the continuous ones are solved for by
    bounded least squares from the midpoint in the unit cube (exact for the
    design variables, and for the ISU's orifice area on a's number of
    orifices).

    Returns
    -------
    ndarray, shape (d,)
        In natural units, on the space's bounds and integer levels.
    """
    from scipy.optimize import least_squares

    a, b = (np.asarray(v, dtype=float).reshape(-1) for v in (a, b))
    cont = ~np.asarray(space.integer, bool)
    scale = input_scaler(space, features)
    target = 0.5 * (scale(a)[0] + scale(b)[0])
    U0 = 0.5 * (space.to_unit(a[None, :])[0] + space.to_unit(b[None, :])[0])
    best = None
    for levels in (a, b):
        def design(u, levels=levels):
            U = U0.copy()
            U[cont] = u
            x = space.from_unit(U[None, :])[0]
            x[~cont] = levels[~cont]
            return x

        if cont.any():
            sol = least_squares(lambda u: scale(design(u))[0] - target, U0[cont], bounds=(0.0, 1.0))
            x = design(np.clip(sol.x, 0.0, 1.0))
        else:
            x = design(np.zeros(0))
        miss = float(np.max(np.abs(scale(x)[0] - target)))
        if best is None or miss < best[1]:
            best = (x, miss)
        if miss <= MIDPOINT_TOL or np.array_equal(a[~cont], b[~cont]):
            break
    return best[0]
