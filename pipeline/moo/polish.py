"""The local polish of a chosen front point (SciPy), the integer variables held at their levels in turn.

The polish minimises the selection's scalarization with SciPy (``slsqp`` with
the constraints as inequalities, ``nelder-mead`` with a penalty), in scaled
coordinates within the bounds, with the integer variables held at the chosen
levels and at their neighbours. A polished point replaces the start point
only if it satisfies every constraint and lowers the scalarization (or the
start point itself violated a constraint).
"""
from __future__ import annotations

import math

import numpy as np

from .predicted import objective_matrix, violation
from .repair import integer_levels

#: Penalty weight of a scaled constraint violation in the Nelder-Mead polish.
PENALTY_WEIGHT = 1e3
#: Margin the SLSQP polish keeps inside each scaled constraint, so round-off cannot make it infeasible.
SLSQP_MARGIN = 1e-9
#: A polished scalarization must beat the start point's by this much (absolute, normalised units).
IMPROVEMENT_TOL = 1e-12
#: Iteration limits of the polish.
SLSQP_MAXITER = 200
NELDER_MEAD_MAXITER = 800  # scipy's default for four variables (200 per variable)


def _merit(study, scal, X):
    """(scalarization, total violation incl. the selection's bound, predictions) at designs X."""
    p = study.evaluate(X)
    F = objective_matrix(p, study.names)
    G = np.hstack([p["G"], scal.constraint(F)])
    return scal.value(F), violation(G), p


def _polish_level(study, scal, x0, level, method):
    """Minimise the scalarization over the continuous variables with the integer ones held at ``level`` (one
    value per integer variable); returns the design."""
    from scipy.optimize import minimize

    space = study.space
    ints = list(np.flatnonzero(space.integer))
    cont = [j for j in range(len(space)) if j not in ints]
    lo, span = space.lower[cont], space.upper[cont] - space.lower[cont]

    def design(u):
        x = np.array(x0, dtype=float, copy=True)
        x[cont] = lo + np.clip(u, 0.0, 1.0) * span
        x[ints] = level
        return x[None, :]

    seen = {}  # SLSQP asks for the objective and the constraints at the same points (finite differences too)

    def parts(u):
        key = np.asarray(u, dtype=float).tobytes()
        if key not in seen:
            p = study.evaluate(design(u))
            F = objective_matrix(p, study.names)
            seen[key] = (float(scal.value(F)[0]), np.hstack([p["G"], scal.constraint(F)])[0])
        return seen[key]

    u0 = np.clip((x0[cont] - lo) / span, 0.0, 1.0)
    bounds = [(0.0, 1.0)] * len(cont)
    if method == "slsqp":
        res = minimize(lambda u: parts(u)[0], u0, method="SLSQP", bounds=bounds,
                       constraints=[{"type": "ineq", "fun": lambda u: -parts(u)[1] - SLSQP_MARGIN}],
                       options={"maxiter": SLSQP_MAXITER, "ftol": 1e-10})
    else:
        def penalised(u):
            v, G = parts(u)
            return v + PENALTY_WEIGHT * float(np.maximum(G, 0.0).sum())

        res = minimize(penalised, u0, method="Nelder-Mead", bounds=bounds,
                       options={"maxiter": NELDER_MEAD_MAXITER, "xatol": 1e-8, "fatol": 1e-12})
    return design(res.x)[0], str(res.message)


def polish(study, scal, x_start, method):
    """Local polish of the chosen point; returns (design, record).

    The integer variables are held at the start point's levels, then at the
    neighbouring level of each in turn (:func:`pipeline.moo.repair.integer_levels`,
    within the bounds); the best polished design that satisfies every
    constraint replaces the start point only if it lowers the scalarization
    (or the start point violates a constraint).
    """
    x_start = np.asarray(x_start, float)
    v0, cv0, _ = _merit(study, scal, x_start[None, :])
    record = {"method": method, "improved": False, "scalarization_before": float(v0[0]),
              "scalarization_after": float(v0[0])}
    if method == "none":
        record["message"] = "polish disabled (optimize.polish = none)"
        return x_start, record
    space = study.space
    levels = integer_levels(x_start, np.flatnonzero(space.integer), space.lower, space.upper)
    best, best_v, messages = None, math.inf, []
    for level in levels:
        x, msg = _polish_level(study, scal, x_start, level, method)
        v, cv, _ = _merit(study, scal, x[None, :])
        ok = cv[0] <= 0.0
        held = ", ".join(f"{name}={val}" for name, val in zip(space.integer_names, level))
        messages.append(f"{held}: {msg}; scalarization {v[0]:.6g}{'' if ok else ', infeasible'}")
        if ok and v[0] < best_v:
            best, best_v = x, float(v[0])
    # the levels tried: one value each with one integer variable, else one {name: value} each
    record["n_levels_tried"] = [lv[0] if len(lv) == 1 else dict(zip(space.integer_names, lv)) for lv in levels]
    accept = best is not None and (cv0[0] > 0.0 or best_v < v0[0] - IMPROVEMENT_TOL)
    if accept:
        record.update(improved=True, scalarization_after=best_v)
        verdict = "kept the polished point"
    else:
        verdict = ("kept the NSGA-II point: no polished point both feasible and better"
                   if best is None or best_v >= v0[0] - IMPROVEMENT_TOL else "kept the NSGA-II point")
    record["message"] = f"{verdict} ({' | '.join(messages)})"
    return (best if accept else x_start), record
