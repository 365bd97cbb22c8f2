"""NSGA-II on the metamodels, a compromise point, a local polish (paper Section 4.4; the optimize stage).

The problem: minimise the predicted objectives over the design bounds subject
to the problem's limits (:class:`pipeline.moo.predicted.SurrogateStudy`): a
limit on a response through its metamodel (skipped, and said so, without
one), a limit on a derived quantity exactly (the ISU's crank length L2 is a
closed form of the design, never a metamodel); integer variables through a
repair that rounds them only (:func:`pipeline.moo.nsga.make_repair`; pymoo's
``RoundingRepair`` would round every variable).

From the front a compromise is chosen by ``selection``
(:mod:`pipeline.moo.selection`), on objectives normalised over the front (0 at
the front's best, 1 at its worst value):

- ``knee``: the front point farthest from the chord joining the extreme
  points, on the side of the ideal point: with two objectives, normalised, the
  extremes are (0, 1) and (1, 0), the chord is f1n + f2n = 1, and the knee
  minimises f1n + f2n. (Not the point closest to the ideal point: that one
  depends on the metric and drifts towards the flatter branch.)
- ``weighted``: minimises the weighted sum of the normalised objectives.
- ``<objective>_bound``: minimises the other objectives among the points with
  that objective <= ``bound`` (the point nearest to the bound when none meets
  it, flagged ``bound_met: false``).

The polish (:mod:`pipeline.moo.polish`) minimises the same scalarization with
SciPy, the integer variables held at the chosen levels and at their
neighbours; the optimum records whether it replaced the NSGA-II point.
"""
from __future__ import annotations

import numpy as np

from ..jsonable import jsonable
from .nsga import extract_front, pooled_nsga2
from .polish import polish
from .predicted import SurrogateStudy, violation
from .selection import make_scalarization


def _frame(study, X):
    p = study.evaluate(X)
    df = study.space.frame(X)
    for name in study.problem.derived_names:
        df[name] = p[name]
    for r in study.problem.responses:
        df[f"{r.name}_pred"] = p[r.name] if r.name in p else np.nan
    cv = violation(p["G"])
    df["feasible_pred"] = cv <= 0.0
    df["constraint_violation"] = cv
    return df


def _num(v):
    """A float for JSON (None for NaN)."""
    return jsonable(float(v))


def _constraints(study):
    """The optimum record's constraints: each limit (predicted, skipped, exact), the integers, the margins."""
    out = {}
    for lim in study.limits:
        out[lim.key] = f"{lim.name}_pred {lim.text().removeprefix(lim.name).strip()} (metamodel {lim.name!r})"
    for lim in study.skipped:
        out[lim.key] = f"skipped: no metamodel for {lim.name!r}"
    for lim in study.exact:
        out[lim.key] = f"{lim.text()} (exact{', ' + lim.method if lim.method else ''})"
    ints = study.space.integer_names
    for name in ints:
        out[name] = f"integer (repair rounds {', '.join(ints)} only)"
    if study.exclude is not None:
        out["refuted"] = (f"outside {len(study.exclude[0])} zone(s) of radius "
                          f"{', '.join(f'{r:.3g}' for r in study.exclude[1])} (unit cube) around designs the full "
                          "model refuted")
    if study.classifier is not None:
        out["regime"] = f"predicted stop probability <= {study.max_stop_probability:g}"
    return out


def optimize(models, section, problem, start=None, n_gen=None, exclude=None, max_stop_probability=None):
    """NSGA-II on the metamodels, a compromise point and its local polish.

    Parameters
    ----------
    models : dict
        Response name -> fitted metamodel with ``predict(X) -> (n,)``, X of
        shape (n, d) in natural units (the space's order). Needs one per
        objective; one per modelled limit gives that constraint.
    section : OptimizeSection
        ``pop_size``, ``n_gen``, ``seed``, ``selection``, ``weights``,
        ``bound``, ``polish``.
    problem : Problem
        The design space, the objectives, the limits.
    start, n_gen : optional
        NSGA-II's first designs and generations (:func:`~pipeline.moo.nsga.pooled_nsga2`; the
        refine stage's reoptimisations start from the last front).
    exclude, max_stop_probability : optional
        Refuted designs and the radii of their zones, a margin from the regime
        boundary (:class:`SurrogateStudy`).

    Returns
    -------
    pareto : DataFrame
        The front, sorted by the first objective's prediction: the design
        variables, the derived quantities, ``<response>_pred`` of every
        response (NaN without its metamodel), feasible_pred,
        constraint_violation (scaled, 0 when feasible).
    optimum : dict
        JSON-serialisable record of the chosen design (see the module
        docstring); ``feasible_found`` is false when the front is the
        least-infeasible one.
    """
    study = SurrogateStudy(models, problem, exclude=exclude, max_stop_probability=max_stop_probability)
    X, F, G, stats = pooled_nsga2(study, section, start=start, n_gen=n_gen)
    idx, feasible_found = extract_front(X, F, G)
    Xf = X[idx]
    pareto = _frame(study, Xf)
    pred = [f"{name}_pred" for name in study.names]
    order = np.lexsort([pareto[c].to_numpy() for c in reversed(pred)])  # by f1_pred, then f2_pred
    pareto = pareto.iloc[order].reset_index(drop=True)
    Xf = Xf[order]
    Ff = pareto[pred].to_numpy()

    scal = make_scalarization(section, Ff, study.names)
    if feasible_found:
        i, details = scal.choose(Ff)
    else:
        i = int(np.argmin(pareto["constraint_violation"].to_numpy()))
        details = {"method": "least_infeasible",
                   "definition": "no feasible point found: the front point with the least constraint violation",
                   "requested": section.selection}
    x_opt, polish_record = polish(study, scal, Xf[i], section.polish)
    details["front_index"] = i

    best = _frame(study, x_opt[None, :]).iloc[0]
    optimum = {
        "design": study.space.record(best),
        **{name: _num(best[name]) for name in problem.derived_names},
        **{f"{r.name}_pred": _num(best[f"{r.name}_pred"]) for r in problem.responses},
        "feasible_pred": bool(best["feasible_pred"]),
        "selection": section.selection,
        "selection_details": details,
        "polish": polish_record,
        "feasible_found": bool(feasible_found),
        "n_front": int(len(pareto)),
        "constraints": _constraints(study),
        "nsga2": stats,
    }
    return pareto, optimum
