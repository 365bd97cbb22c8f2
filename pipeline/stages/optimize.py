"""The optimize stage: NSGA-II on the metamodels, a compromise point, a local polish.

The problem (paper Section 4.4): minimise the predicted objectives
(:data:`pipeline.model.study.OBJECTIVES`: f1, f2) over the
design bounds subject to

- max_rms_pred(v) <= rms_limit (skipped, and said so, without a ``max_rms``
  metamodel),
- L2_min <= L2(v) <= L2_max, with L2 computed exactly by
  :func:`~pipeline.model.study.crank_length_of` (it is a closed form of L1,
  never a metamodel),
- n integer: a repair rounds the n column of every new individual and leaves
  the continuous columns alone (pymoo's ``RoundingRepair`` would round them
  all).

Constraints reach pymoo as ``G <= 0``, each divided by a positive scale
(``rms_limit`` for the RMS limit, ``L2_max - L2_min`` for the crank length),
so the feasible set is the one above and a violation of one constraint is
comparable with one of another when pymoo ranks infeasible designs.

From the front a compromise is chosen by ``selection``, on objectives
normalised over the front (0 at the front's best, 1 at its worst value):

- ``knee``: the front point farthest from the chord joining the two extreme
  points, on the side of the ideal point. Normalised, the extremes are (0, 1)
  and (1, 0), the chord is f1n + f2n = 1, and the distance is
  (1 - f1n - f2n) / sqrt(2): the knee minimises f1n + f2n. (Not the point
  closest to the ideal point: that one depends on the metric and drifts
  towards the flatter branch.)
- ``weighted``: minimises w1 f1n + w2 f2n.
- ``f1_bound`` / ``f2_bound`` (``<objective>_bound``): minimises the other objective among the points
  with that objective <= ``bound`` (the point nearest to the bound when none
  meets it, flagged ``bound_met: false``).

The polish minimises the same scalarization with SciPy (``slsqp`` with the
constraints as inequalities, ``nelder-mead`` with a penalty), in scaled
coordinates within the bounds, with n held at the chosen integer level and at
its neighbours. A polished point replaces the NSGA-II one only if it satisfies
every constraint and lowers the scalarization (or the NSGA-II point itself
violated a constraint); the optimum records which.

(About 500 lines on purpose: the problem, the selection and the polish share
the normalisation and the constraint scaling above, and each is read with
the others; every function stays under a screenful.)
"""
from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd

from ..jsonable import jsonable
from ..model.parameters import DESIGN_VARIABLES, INTEGER_VARIABLES
from ..model.study import CONSTRAINT_RESPONSE, OBJECTIVES, RESPONSES, crank_length_of
from ..moo import front_rows as moo_front_rows
from ..moo import make_scalarization, non_dominated
from ..moo.infill import exclusion
from ..moo.repair import integer_levels, integer_repair
from . import StageError

#: Metamodels the objectives need.
OBJECTIVE_RESPONSES = tuple(o.name for o in OBJECTIVES)
#: Metamodel of the largest per-condition RMS acceleration (the RMS constraint).
RMS_RESPONSE = CONSTRAINT_RESPONSE.name
#: Scaled constraint value given to a design whose prediction is not finite.
NONFINITE_VIOLATION = 1e3
#: Objective value given to a design whose prediction is not finite (pymoo sorts it last).
NONFINITE_OBJECTIVE = 1e30
#: Share of the final population (least violation first) that forms the least-infeasible front.
LEAST_INFEASIBLE_SHARE = 0.1
#: Penalty weight of a scaled constraint violation in the Nelder-Mead polish.
PENALTY_WEIGHT = 1e3
#: Margin the SLSQP polish keeps inside each scaled constraint, so round-off cannot make it infeasible.
SLSQP_MARGIN = 1e-9
#: A polished scalarization must beat the NSGA-II one by this much (absolute, normalised units).
IMPROVEMENT_TOL = 1e-12
#: Iteration limits of the polish.
SLSQP_MAXITER = 200
NELDER_MEAD_MAXITER = 800  # scipy's default for four variables (200 per variable)


def objective_matrix(p):
    """The objectives of :meth:`SurrogateStudy.evaluate`'s predictions as columns, shape (k, n_obj)."""
    return np.column_stack([p[name] for name in OBJECTIVE_RESPONSES])


# --------------------------------------------------------------------------- the predicted study

class SurrogateStudy:
    """Predicted objectives and scaled constraints of designs.

    Parameters
    ----------
    models : dict
        Response name -> object with ``predict(X) -> ndarray (n,)``; needs
        ``"f1"`` and ``"f2"``, uses ``"max_rms"`` when present.
    ctx : ModelContext
    exclude : (ndarray (j, d), ndarray (j,)), optional
        Designs the full model refuted (scaled to the unit cube) and the
        radii of the zones around them that the optimizer must avoid
        (:func:`pipeline.moo.infill.exclusion`, one constraint more); the
        refine stage passes them.
    max_stop_probability : float, optional
        A design must have a predicted stop-regime probability at most this
        (the first metamodel with ``predict_proba_regime``; one constraint
        more): a margin from the regime boundary, which the refine stage
        keeps for its proposals.
    optimism : float
        The objectives are the lower confidence bounds ``predict - optimism
        x predict_std`` (0: the predictions; a metamodel without
        ``predict_std`` counts as certain). The constraints stay on the
        predictions.
    """

    def __init__(self, models, ctx, exclude=None, optimism=0.0, max_stop_probability=None):
        missing = [r for r in OBJECTIVE_RESPONSES if r not in models]
        if missing:
            raise StageError(f"optimize needs metamodels for {', '.join(OBJECTIVE_RESPONSES)}; missing "
                             f"{', '.join(missing)}: add them to fit.responses and rerun `make fit`")
        self.models = models
        self.has_rms = RMS_RESPONSE in models
        self.ctx = ctx
        self.study = ctx.study
        self.params = ctx.params
        self.exclude = exclude if exclude is not None and len(exclude[0]) else None
        self.optimism = float(optimism)
        self.classifier = None
        if max_stop_probability is not None:
            self.classifier = next((m for m in models.values() if callable(getattr(m, "predict_proba_regime", None))),
                                   None)
        self.max_stop_probability = max_stop_probability
        self.n_constr = (3 if self.has_rms else 2) + (self.exclude is not None) + (self.classifier is not None)

    def _predict(self, name, X):
        y = np.asarray(self.models[name].predict(X), dtype=float).reshape(-1)
        if y.shape[0] != X.shape[0]:
            raise StageError(f"metamodel {name!r} returned {y.shape[0]} values for {X.shape[0]} designs")
        return y

    def evaluate(self, X):
        """Predictions at designs ``X``.

        Parameters
        ----------
        X : ndarray, shape (k, 5)
            Designs in DESIGN_VARIABLES order, natural units.

        Returns
        -------
        dict
            ``f1``, ``f2``, ``max_rms`` (NaN without its metamodel), ``L2`` [m]:
            arrays of shape (k,); ``G``: scaled constraints, shape (k, n_constr),
            feasible where every entry is <= 0.
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        out = {name: self._predict(name, X) for name in OBJECTIVE_RESPONSES}
        if self.optimism:
            for name in OBJECTIVE_RESPONSES:
                std = getattr(self.models[name], "predict_std", None)
                if std is not None:
                    out[name] = out[name] - self.optimism * np.asarray(std(X), float).reshape(-1)
        rms = self._predict(RMS_RESPONSE, X) if self.has_rms else np.full(len(X), np.nan)
        L2 = crank_length_of(X, self.params)
        s = self.study
        span = s.L2_max - s.L2_min
        cols = [(s.L2_min - L2) / span, (L2 - s.L2_max) / span]
        if self.has_rms:
            cols.insert(0, (rms - s.rms_limit) / s.rms_limit)
        if self.exclude is not None:
            U = (X - np.asarray(self.ctx.lower, float)) / (np.asarray(self.ctx.upper, float) - self.ctx.lower)
            cols.append(exclusion(U, *self.exclude))
        if self.classifier is not None:
            p = np.asarray(self.classifier.predict_proba_regime(X), float).reshape(-1)
            cols.append(p - self.max_stop_probability)
        G = np.column_stack(cols)
        bad = ~np.all([np.isfinite(out[name]) for name in OBJECTIVE_RESPONSES], axis=0)
        G = np.where(np.isfinite(G), G, NONFINITE_VIOLATION)
        G[bad] = np.maximum(G[bad], NONFINITE_VIOLATION)
        return {**out, RMS_RESPONSE: rms, "L2": L2, "G": G}


def violation(G):
    """Total scaled constraint violation, sum of max(G, 0) per row (pymoo's CV)."""
    G = np.atleast_2d(G)
    return np.maximum(G, 0.0).sum(axis=1) if G.shape[1] else np.zeros(len(G))


# --------------------------------------------------------------------------- pymoo pieces

def _integer_columns():
    return [DESIGN_VARIABLES.index(name) for name in INTEGER_VARIABLES]


def make_repair(lower, upper):
    """A pymoo repair that rounds the integer columns (:data:`INTEGER_VARIABLES`) to their nearest level within
    the bounds (:func:`pipeline.moo.repair.integer_repair`)."""
    return integer_repair(_integer_columns(), lower, upper)


def make_problem(study: SurrogateStudy, lower, upper):
    """The vectorised pymoo problem: F = (f1_pred, f2_pred), G as :meth:`SurrogateStudy.evaluate`."""
    from pymoo.core.problem import Problem

    class ISUSurrogateProblem(Problem):
        def __init__(self):
            super().__init__(n_var=len(DESIGN_VARIABLES), n_obj=len(OBJECTIVES), n_ieq_constr=study.n_constr,
                             xl=np.asarray(lower, float), xu=np.asarray(upper, float))

        def _evaluate(self, X, out, *args, **kwargs):
            p = study.evaluate(X)
            F = objective_matrix(p)
            out["F"] = np.where(np.isfinite(F), F, NONFINITE_OBJECTIVE)
            out["G"] = p["G"]

    return ISUSurrogateProblem()


def initial_population(start, pop_size, lower, upper, seed):
    """NSGA-II's first population from the designs ``start`` (at most pop_size of them), padded with random ones.

    The random designs (uniform in the bounds, n rounded) keep the
    population diverse; a reoptimisation on refitted metamodels starts
    from the last front this way instead of from scratch.
    """
    start = np.atleast_2d(np.asarray(start, dtype=float))[:pop_size]
    rng = np.random.default_rng(seed)
    pad = lower + rng.random((pop_size - len(start), len(lower))) * (upper - lower)
    X = np.vstack([start, pad]) if len(start) else pad
    return make_repair(lower, upper)._do(None, X)  # n on its levels, as NSGA-II's repair puts it


def run_nsga2(study, section, lower, upper, start=None, n_gen=None):
    """NSGA-II over the bounds; returns (final population X, F, G, stats dict).

    ``start``: designs to begin from (:func:`initial_population`; default a
    random population); ``n_gen``: generations (default ``section.n_gen``).
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.operators.sampling.rnd import FloatRandomSampling
    from pymoo.optimize import minimize

    n_gen = section.n_gen if n_gen is None else int(n_gen)
    problem = make_problem(study, lower, upper)
    sampling = (FloatRandomSampling() if start is None
                else initial_population(start, section.pop_size, lower, upper, section.seed))
    algorithm = NSGA2(pop_size=section.pop_size, sampling=sampling, repair=make_repair(lower, upper),
                      eliminate_duplicates=True)
    t0 = time.perf_counter()
    res = minimize(problem, algorithm, ("n_gen", n_gen), seed=section.seed, verbose=False)
    dt = time.perf_counter() - t0
    pop = res.pop
    stats = {"pop_size": int(section.pop_size), "n_gen": n_gen, "seed": int(section.seed),
             "start": "random" if start is None else f"{min(len(start), section.pop_size)} given designs, padded",
             "n_evals": int(res.algorithm.evaluator.n_eval), "time_s": round(dt, 3)}
    return pop.get("X"), pop.get("F"), pop.get("G"), stats


def extract_front(X, F, G):
    """The feasible non-dominated points, or the least-infeasible front.

    Returns
    -------
    idx : ndarray of int
        Rows of the population on the reported front.
    feasible_found : bool
        False when no population member satisfies every constraint; the front
        is then the non-dominated subset of the :data:`LEAST_INFEASIBLE_SHARE`
        of the population with the least violation (at least one point).
    """
    cv = violation(G)
    feas = np.flatnonzero(cv <= 0.0)
    if feas.size:
        return feas[non_dominated(F[feas])], True
    k = max(1, int(math.ceil(LEAST_INFEASIBLE_SHARE * len(cv))))
    least = np.argsort(cv, kind="stable")[:k]
    return least[non_dominated(F[least])], False


# --------------------------------------------------------------------------- polish

def _merit(study, scal, X):
    """(scalarization, total violation incl. the selection's bound, predictions) at designs X."""
    p = study.evaluate(X)
    F = objective_matrix(p)
    G = np.hstack([p["G"], scal.constraint(F)])
    return scal.value(F), violation(G), p


def _polish_level(study, scal, x0, level, method, lower, upper):
    """Minimise the scalarization over the continuous variables with the integer ones held at ``level`` (one
    value per integer variable); returns the design."""
    from scipy.optimize import minimize

    ints = _integer_columns()
    cont = [j for j in range(len(DESIGN_VARIABLES)) if j not in ints]
    lo, span = lower[cont], upper[cont] - lower[cont]

    def design(u):
        x = np.array(x0, dtype=float, copy=True)
        x[cont] = lo + np.clip(u, 0.0, 1.0) * span
        x[ints] = level
        return x[None, :]

    def parts(u):
        p = study.evaluate(design(u))
        F = objective_matrix(p)
        G = np.hstack([p["G"], scal.constraint(F)])[0]
        return float(scal.value(F)[0]), G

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


def polish(study, scal, x_start, method, lower, upper):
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
    levels = integer_levels(x_start, _integer_columns(), lower, upper)
    best, best_v, messages = None, math.inf, []
    for level in levels:
        x, msg = _polish_level(study, scal, x_start, level, method, lower, upper)
        v, cv, _ = _merit(study, scal, x[None, :])
        ok = cv[0] <= 0.0
        held = ", ".join(f"{name}={val}" for name, val in zip(INTEGER_VARIABLES, level))
        messages.append(f"{held}: {msg}; scalarization {v[0]:.6g}{'' if ok else ', infeasible'}")
        if ok and v[0] < best_v:
            best, best_v = x, float(v[0])
    # the levels tried: one value each with one integer variable, else one {name: value} each
    record["n_levels_tried"] = [lv[0] if len(lv) == 1 else dict(zip(INTEGER_VARIABLES, lv)) for lv in levels]
    accept = best is not None and (cv0[0] > 0.0 or best_v < v0[0] - IMPROVEMENT_TOL)
    if accept:
        record.update(improved=True, scalarization_after=best_v)
        verdict = "kept the polished point"
    else:
        verdict = ("kept the NSGA-II point: no polished point both feasible and better"
                   if best is None or best_v >= v0[0] - IMPROVEMENT_TOL else "kept the NSGA-II point")
    record["message"] = f"{verdict} ({' | '.join(messages)})"
    return (best if accept else x_start), record


# --------------------------------------------------------------------------- the stage

def _frame(study, X):
    p = study.evaluate(X)
    df = pd.DataFrame(np.asarray(X, float), columns=list(DESIGN_VARIABLES))
    df["n"] = df["n"].round().astype(np.int64)
    df["L2"] = p["L2"]
    for r in RESPONSES:
        df[f"{r.name}_pred"] = p[r.name]
    cv = violation(p["G"])
    df["feasible_pred"] = cv <= 0.0
    df["constraint_violation"] = cv
    return df


def _num(v):
    """A float for JSON (None for NaN)."""
    return jsonable(float(v))


def optimize(models, section, ctx, start=None, n_gen=None, exclude=None, max_stop_probability=None):
    """NSGA-II on the metamodels, a compromise point and its local polish.

    Parameters
    ----------
    models : dict
        Response name -> fitted metamodel with ``predict(X) -> (n,)``, X of
        shape (n, 5) in natural units (DESIGN_VARIABLES order). Needs ``f1``
        and ``f2``; ``max_rms`` gives the RMS constraint.
    section : OptimizeSection
        ``pop_size``, ``n_gen``, ``seed``, ``selection``, ``weights``,
        ``bound``, ``polish``.
    ctx : ModelContext
        Bounds, study limits (rms_limit, L2_min, L2_max) and parameters.
    start, n_gen : optional
        NSGA-II's first designs and generations (:func:`run_nsga2`; the
        refine stage's reoptimisations start from the last front).
    exclude, max_stop_probability : optional
        Refuted designs and the radii of their zones, a margin from the regime
        boundary (:class:`SurrogateStudy`).

    Returns
    -------
    pareto : DataFrame
        The front, sorted by f1_pred: L1, L3, Dz, Dd [m], n [-], L2 [m],
        f1_pred [m/s^2], f2_pred [N], max_rms_pred [m/s^2] (NaN without its
        metamodel), feasible_pred, constraint_violation (scaled, 0 when
        feasible).
    optimum : dict
        JSON-serialisable record of the chosen design (see the module
        docstring); ``feasible_found`` is false when the front is the
        least-infeasible one.
    """
    lower = np.asarray(ctx.lower, float)
    upper = np.asarray(ctx.upper, float)
    study = SurrogateStudy(models, ctx, exclude=exclude, max_stop_probability=max_stop_probability)
    X, F, G, stats = run_nsga2(study, section, lower, upper, start=start, n_gen=n_gen)
    idx, feasible_found = extract_front(X, F, G)
    Xf = X[idx]
    pareto = _frame(study, Xf)
    pred = [f"{name}_pred" for name in OBJECTIVE_RESPONSES]
    order = np.lexsort([pareto[c].to_numpy() for c in reversed(pred)])  # by f1_pred, then f2_pred
    pareto = pareto.iloc[order].reset_index(drop=True)
    Xf = Xf[order]
    Ff = pareto[pred].to_numpy()

    scal = make_scalarization(section, Ff, OBJECTIVE_RESPONSES)
    if feasible_found:
        i, details = scal.choose(Ff)
    else:
        i = int(np.argmin(pareto["constraint_violation"].to_numpy()))
        details = {"method": "least_infeasible",
                   "definition": "no feasible point found: the front point with the least constraint violation",
                   "requested": section.selection}
    x_opt, polish_record = polish(study, scal, Xf[i], section.polish, lower, upper)
    details["front_index"] = i

    best = _frame(study, x_opt[None, :]).iloc[0]
    s = ctx.study
    optimum = {
        "design": {k: (int(best[k]) if k in INTEGER_VARIABLES else float(best[k])) for k in DESIGN_VARIABLES},
        "L2": _num(best["L2"]),
        **{f"{r.name}_pred": _num(best[f"{r.name}_pred"]) for r in RESPONSES},
        "feasible_pred": bool(best["feasible_pred"]),
        "selection": section.selection,
        "selection_details": details,
        "polish": polish_record,
        "feasible_found": bool(feasible_found),
        "n_front": int(len(pareto)),
        "constraints": {
            "rms": (f"max_rms_pred <= {s.rms_limit:g} m/s^2 (metamodel {RMS_RESPONSE!r})" if study.has_rms
                    else f"skipped: no metamodel for {RMS_RESPONSE!r}"),
            "L2": f"{s.L2_min:g} <= L2 <= {s.L2_max:g} m (exact, crank_length_of)",
            "n": "integer (repair rounds n only)",
            **({"refuted": f"outside {len(study.exclude[0])} zone(s) of radius "
                           f"{', '.join(f'{r:.3g}' for r in study.exclude[1])} (unit cube) around designs the full "
                           "model refuted"} if study.exclude is not None else {}),
            **({"regime": f"predicted stop probability <= {study.max_stop_probability:g}"}
               if study.classifier is not None else {}),
        },
        "nsga2": stats,
    }
    return pareto, optimum


def optimistic_front(models, section, ctx, start, n_gen, exclude=None, optimism=1.0):
    """NSGA-II on the metamodels' lower confidence bounds (:class:`SurrogateStudy` ``optimism``): where a
    metamodel is unsure (a corner of the space the sample hardly saw) the bound promises more than the
    prediction, so designs there compete for infill (SMS-EGO's criterion, Ponweiser et al. 2008).

    Returns
    -------
    (ndarray (k, d), ndarray (k, n_obj))
        The front's designs and their bounds, feasible on the predicted constraints.
    """
    study = SurrogateStudy(models, ctx, exclude=exclude, optimism=optimism)
    X, F, G, _ = run_nsga2(study, section, np.asarray(ctx.lower, float), np.asarray(ctx.upper, float),
                           start=start, n_gen=n_gen)
    idx, feasible = extract_front(X, F, G)
    return (X[idx], F[idx]) if feasible else (X[:0], F[:0])


def front_rows(pareto, front_points):
    """:func:`pipeline.moo.front_rows` on the study's objectives, for refine, which passes it to its final plan
    with two arguments (issue 15: goes when refine binds the objectives itself)."""
    return moo_front_rows(pareto, front_points, OBJECTIVE_RESPONSES)


def run(inputs, section, ctx):
    """Stage adapter (:mod:`pipeline.graph`): ``metamodels_initial`` -> ``pareto_initial.csv``,
    ``optimum_initial.json`` (the refine stage writes the final ``pareto.csv``, ``optimum.json``)."""
    pareto, optimum = optimize(inputs["metamodels_initial"], section, ctx)
    return {"pareto_initial.csv": pareto, "optimum_initial.json": optimum}
