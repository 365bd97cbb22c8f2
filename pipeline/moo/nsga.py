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
from ..workers import parallel_map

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


def pooled_nsga2(study, section, start=None, n_gen=None):
    """NSGA-II ``section.restarts`` times, the final populations pooled; returns (X, F, G, stats) as
    :func:`run_nsga2`. The runs share ``section.n_jobs`` processes (each run is seeded: the same result for
    any number).

    The first run starts from ``start`` (the refine rounds' last front) with
    ``n_gen`` generations; the others from random populations (seeds
    ``seed + 1``, ...) with ``section.n_gen``. A front with branches is
    missed by one run about as often as it is found: the ISU's low-f2 tail,
    at Dd's lower bound with L1 at the L2 limit and L3 at its bound, was in
    5 of 10 seeded runs of 100 x 200 on one run's final metamodels (README).
    When the pooled feasible front has more than ``pop_size`` designs, only
    ``pop_size`` of them are returned, chosen by NSGA-II's survival (pymoo's
    rank and crowding with the pruning crowding distance, recomputed after
    each removal: the extremes kept, the most crowded dropped one by one;
    the distance computed once leaves gaps where the runs' fronts overlap),
    without the dominated rows, which the thinning would
    otherwise lift onto the front; so the next round starts from a front of
    the usual size.
    """
    jobs = [(study, section, start, n_gen)] + [(study, section.model_copy(update={"seed": int(section.seed) + r}),
                                                None, None) for r in range(1, int(section.restarts))]
    runs = parallel_map(_run, jobs, section.n_jobs)
    if len(runs) == 1:
        return runs[0]
    X, F, G = (np.vstack([run[k] for run in runs]) for k in range(3))
    keep = np.arange(len(X))
    idx, feasible = extract_front(X, F, G)
    if feasible and len(idx) > section.pop_size:
        keep = idx[_crowding_survivors(X[idx], F[idx], section.pop_size, section.seed)]
    stats = {**runs[0][3], "restarts": len(runs), "n_evals": sum(run[3]["n_evals"] for run in runs),
             "runs": [{k: v for k, v in run[3].items() if k != "time_s"} for run in runs],
             "time_s": round(sum(run[3]["time_s"] for run in runs), 3)}
    return X[keep], F[keep], G[keep], stats


def _run(job):
    """One of :func:`pooled_nsga2`'s runs (a worker's call): ``run_nsga2(study, section, start, n_gen)``."""
    return run_nsga2(*job)


def _crowding_survivors(X, F, n, seed):
    """Rows of the front ``F`` that NSGA-II's survival keeps when it must drop all but ``n``."""
    from pymoo.algorithms.moo.nsga2 import RankAndCrowding
    from pymoo.core.population import Population

    survival = RankAndCrowding(crowding_func="pcd")  # pruning: the crowding recomputed after each removal
    survival.filter_infeasible = False  # every row is feasible (and no problem is needed to say so)
    pop = Population.new(X=np.asarray(X, float), F=np.asarray(F, float))
    return np.sort(np.asarray(survival.do(None, pop, n_survive=int(n), return_indices=True,
                                          random_state=np.random.default_rng(int(seed))), int))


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
    X, F, G, _ = pooled_nsga2(study, section, start=start, n_gen=n_gen)
    idx, feasible = extract_front(X, F, G)
    return (X[idx], F[idx]) if feasible else (X[:0], F[:0])
