"""NSGA-II (pymoo) on a study: the pymoo problem adapter, the integer repair, the first population, the front.

A *study* here is anything with ``space`` (:class:`pipeline.problem.DesignSpace`),
``names`` (the objectives), ``n_constr`` and ``evaluate(X) -> dict`` holding
each objective and the scaled constraints ``G`` (feasible where ``G <= 0``).
"""
from __future__ import annotations

import math
import time

import numpy as np

from .fronts import non_dominated
from .predicted import SurrogateStudy, objective_matrix, violation
from .repair import integer_repair

#: Objective value given to a design whose prediction is not finite (pymoo sorts it last).
NONFINITE_OBJECTIVE = 1e30
#: Share of the final population (least violation first) that forms the least-infeasible front.
LEAST_INFEASIBLE_SHARE = 0.1


def make_repair(space):
    """A pymoo repair that rounds the space's integer columns to their nearest level within the bounds
    (:func:`pipeline.moo.repair.integer_repair`)."""
    return integer_repair(np.flatnonzero(space.integer), space.lower, space.upper)


def make_problem(study):
    """The vectorised pymoo problem of a study (anything with ``space``, ``names``, ``n_constr`` and
    ``evaluate(X) -> dict`` of objectives and ``G``: :class:`~pipeline.moo.predicted.SurrogateStudy`, or the
    audit's full model): F the objectives, G the scaled constraints."""
    from pymoo.core.problem import Problem

    class StudyProblem(Problem):
        def __init__(self):
            super().__init__(n_var=len(study.space), n_obj=len(study.names), n_ieq_constr=study.n_constr,
                             xl=study.space.lower, xu=study.space.upper)

        def _evaluate(self, X, out, *args, **kwargs):
            p = study.evaluate(X)
            F = objective_matrix(p, study.names)
            out["F"] = np.where(np.isfinite(F), F, NONFINITE_OBJECTIVE)
            out["G"] = p["G"]

    return StudyProblem()


def initial_population(start, pop_size, space, seed):
    """NSGA-II's first population from the designs ``start`` (at most pop_size of them), padded with random ones.

    The random designs (uniform in the bounds, integers rounded) keep the
    population diverse; a reoptimisation on refitted metamodels starts
    from the last front this way instead of from scratch.
    """
    start = np.atleast_2d(np.asarray(start, dtype=float))[:pop_size]
    rng = np.random.default_rng(seed)
    pad = space.from_unit(rng.random((pop_size - len(start), len(space))))
    X = np.vstack([start, pad]) if len(start) else pad
    return make_repair(space)._do(None, X)  # integers on their levels, as NSGA-II's repair puts them


def run_nsga2(study, section, start=None, n_gen=None):
    """NSGA-II over the bounds; returns (final population X, F, G, stats dict).

    ``start``: designs to begin from (:func:`initial_population`; default a
    random population); ``n_gen``: generations (default ``section.n_gen``).
    """
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.operators.sampling.rnd import FloatRandomSampling
    from pymoo.optimize import minimize

    n_gen = section.n_gen if n_gen is None else int(n_gen)
    problem = make_problem(study)
    sampling = (FloatRandomSampling() if start is None
                else initial_population(start, section.pop_size, study.space, section.seed))
    algorithm = NSGA2(pop_size=section.pop_size, sampling=sampling, repair=make_repair(study.space),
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


def optimistic_front(models, section, problem, start, n_gen, exclude=None, optimism=1.0):
    """NSGA-II on the metamodels' lower confidence bounds (:class:`SurrogateStudy` ``optimism``): where a
    metamodel is unsure (a corner of the space the sample hardly saw) the bound promises more than the
    prediction, so designs there compete for infill (SMS-EGO's criterion, Ponweiser et al. 2008).

    Returns
    -------
    (ndarray (k, d), ndarray (k, n_obj))
        The front's designs and their bounds, feasible on the predicted constraints.
    """
    study = SurrogateStudy(models, problem, exclude=exclude, optimism=optimism)
    X, F, G, _ = run_nsga2(study, section, start=start, n_gen=n_gen)
    idx, feasible = extract_front(X, F, G)
    return (X[idx], F[idx]) if feasible else (X[:0], F[:0])
