"""Non-dominated and verified fronts (minimisation), and points spread along a front."""
from __future__ import annotations

import numpy as np


def non_dominated(F):
    """Indices of the non-dominated rows of F, shape (k, n_obj), minimisation (pymoo's sorting)."""
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    F = np.asarray(F, float)
    if len(F) == 0:
        return np.array([], dtype=int)
    return np.asarray(NonDominatedSorting().do(F, only_non_dominated_front=True), dtype=int)


def verified_front(table, objectives, design_columns):
    """Positions of the rows of ``table`` (full-model results) on its verified front.

    The rows that ran (``status`` ok where the column exists), are feasible on
    the full model and have finite objectives; of those the non-dominated
    ones, each design once (its first row), sorted by the objectives in order.

    Parameters
    ----------
    table : DataFrame
        Full-model results: the ``objectives`` columns, ``feasible``, the
        ``design_columns`` and optionally ``status``.
    objectives : sequence of str
    design_columns : sequence of str
        The columns that identify a design (a repeated design counts once).

    Returns
    -------
    ndarray of int
    """
    F = table[list(objectives)].to_numpy(float)
    ok = table["feasible"].astype(bool).to_numpy() & np.all(np.isfinite(F), axis=1)
    if "status" in table:
        ok &= table["status"].eq("ok").to_numpy()
    ok &= ~table[list(design_columns)].duplicated().to_numpy()
    rows = np.flatnonzero(ok)
    rows = rows[non_dominated(F[rows])]
    return rows[np.lexsort([F[rows, j] for j in reversed(range(F.shape[1]))])]


def spread_indices(F, k, keep=()):
    """Up to ``k`` rows of a front spread evenly along it in its first objective, normalised.

    Parameters
    ----------
    F : ndarray, shape (m, n_obj)
        The front's objectives (any order).
    k : int
        How many rows to pick; ``k >= m`` (or ``k <= 0``: all) gives every row.
    keep : sequence of int
        Rows that are always picked; they count towards ``k``.

    Returns
    -------
    ndarray of int
        Distinct row indices, ascending. The rest of ``k`` are the rows
        nearest to evenly spaced targets in the first objective normalised to
        [0, 1] over the front, the two extremes included, each row once.
    """
    F = np.atleast_2d(np.asarray(F, float))
    m = len(F)
    if k <= 0 or k >= m:
        return np.arange(m)
    picked = list(dict.fromkeys(int(i) for i in keep))[:k]
    f1 = F[:, 0]
    span = np.ptp(f1)
    u = (f1 - f1.min()) / span if span > 0 else np.zeros(m)
    free = np.setdiff1d(np.arange(m), picked)
    for t in np.linspace(0.0, 1.0, k - len(picked)):
        j = free[np.argmin(np.abs(u[free] - t))]
        picked.append(int(j))
        free = free[free != j]
    return np.sort(np.asarray(picked, dtype=int))


def front_rows(pareto, front_points, objectives):
    """Positions of the rows of a predicted front the verify stage simulates: ``front_points`` spread along it
    (:func:`spread_indices` on the predicted objectives, the columns ``<name>_pred``; "all" or 0: every row).

    Parameters
    ----------
    pareto : DataFrame
        The predicted front (``pareto.csv``), a column ``<name>_pred`` per objective.
    front_points : int or "all"
    objectives : sequence of str
        The objectives' names, in order (the first is the one the points are spread along).

    Returns
    -------
    ndarray of int
    """
    k = 0 if front_points == "all" else int(front_points)
    return spread_indices(pareto[[f"{name}_pred" for name in objectives]].to_numpy(float), k)

