"""The refine stage's record (:mod:`pipeline.stages.refine`): the recommendation on the verified front with
its decision set, the metamodels' last proposal with its verification, the designs counted."""
from __future__ import annotations

import numpy as np

from ..jsonable import jsonable
from ..moo import decision_set, verified_front
from ..moo.fronts import front_rows
from ..moo.selection import make_scalarization
from ..problem import modelled_limits, objective_names
from .refine_plan import _Batch, _unit


def _origins(data, infill):
    """Per row of ``data``: where its design came from (``sample``, or ``round k: <reason>``)."""
    by_id = {int(s): f"round {int(r)}: {why}" for s, r, why in zip(infill["sample_id"], infill["round"],
                                                                     infill["reason"])}
    return [by_id.get(int(s), "sample") for s in data["sample_id"]]


def _and(names):
    """``a, b and c``."""
    names = list(names)
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def _limit_names(problem):
    """The responses the problem limits (the ISU's max_rms): full-model values the records carry."""
    return tuple(lim.name for lim in modelled_limits(problem))


def recommend(data, infill, models, problem):
    """The selection rule on the verified front of ``data`` and the decision set around its choice.

    Returns
    -------
    dict or None
        The ``optimum.json`` fields of the recommendation (None when no design
        is feasible on the full model).
    """
    osec = problem.config.optimize
    OBJ = objective_names(problem)
    rows = verified_front(data, OBJ, problem.space.names)
    if not len(rows):
        return None
    front = data.iloc[rows].reset_index(drop=True)
    origin = np.asarray(_origins(front, infill), dtype=object)
    F = front[list(OBJ)].to_numpy(float)
    i, details = make_scalarization(osec, F, OBJ).choose(F)
    close = decision_set(F, i, osec.decision_share)
    best = front.iloc[i]
    X = problem.space.array(front.iloc[[i]])
    pred = {f"{r.name}_pred": float(np.asarray(models[r.name].predict(X), float).reshape(-1)[0])
            for r in problem.responses if r.name in models}
    span = np.ptp(F, axis=0)
    return {
        "design": problem.space.record(best), **{name: float(best[name]) for name in problem.derived_names},
        **{name: float(best[name]) for name in (*OBJ, *_limit_names(problem))}, "feasible": True, **pred,
        "selection": osec.selection, "selection_details": {**details, "front_index": int(i)},
        "recommendation": {
            "basis": (f"optimize.selection = {osec.selection!r} on the verified front: the {len(front)} non-dominated "
                      f"feasible designs among the {len(data)} the run simulated on the full model (samples, infill, "
                      f"front check); its {_and((*OBJ, *_limit_names(problem)))} are full-model values, the "
                      "*_pred ones the final metamodels' at it (which have seen it)"),
            "sample_id": int(best["sample_id"]), "origin": str(origin[i]), "n_front": int(len(front)),
            "decision_share": float(osec.decision_share),
            "decision_range": {o: float(osec.decision_share * s) for o, s in zip(OBJ, span)},
            "decision_set": [{"sample_id": int(front.at[j, "sample_id"]), "origin": str(origin[j]),
                              "design": problem.space.record(front.iloc[j]),
                              **{o: float(front.at[j, o]) for o in OBJ}, "chosen": bool(j == i)} for j in close],
            "decision_note": (f"{len(close)} design(s) of the verified front lie within "
                              f"{osec.decision_share:.0%} of the front's range of the recommendation in every "
                              "objective" + (": the choice is firm" if len(close) == 1 else
                                             ": any of them is as good a choice by the rule's measure")),
        },
    }


def _proposal_record(optimum, infill, history, problem):
    """The metamodels' last proposal (the optimize record) with its verification by the round that simulated it."""
    OBJ = objective_names(problem)
    out = dict(optimum)
    last = history.iloc[-1] if len(history) else None
    if last is not None and np.isfinite(last[f"rel_error_{OBJ[0]}"]):
        k = int(last["round"])
        row = infill.loc[infill["round"] == k].iloc[0]
        out["verified"] = {
            "round": k, **{o: float(row[o]) for o in (*OBJ, *_limit_names(problem))}, "feasible": bool(row["feasible"]),
            "sample_id": int(row["sample_id"]), **{f"rel_error_{o}": float(last[f"rel_error_{o}"]) for o in OBJ},
            "prediction": (f"{', '.join(f'{o}_pred' for o in OBJ)} were predicted before this design was simulated, "
                           f"by the metamodels of round {k - 1}" + (" (the fit stage's)" if k == 1 else ""))}
    else:
        out["verified"] = None
        out["note"] = ("no refine round simulated this proposal fresh (refine off, or it had been simulated before): "
                       "the verify stage checks it")
    return out


def count_designs(data, n_samples, record, pareto, problem):
    """Distinct designs the pipeline simulates: samples, infill (the front check included) and those verify adds.

    verify simulates the recommendation, the proposal, the problem's reference
    designs (the ISU's baseline and the paper's optimum) and, with
    ``verify.verify_front``, ``verify.front_points`` front points
    (:func:`pipeline.moo.fronts.front_rows`); those not simulated already count.
    """
    vsec = problem.config.verify
    space = problem.space
    X = [[float(d[v]) for v in space.names]
         for d in (record["design"], record["proposal"]["design"], *problem.references.values())]
    if vsec.verify_front and len(pareto):
        X += space.array(pareto)[front_rows(pareto, vsec.front_points, objective_names(problem))].tolist()
    batch = _Batch(_unit(space.array(data), problem), problem)
    verified_new = sum(batch.add(x, "verify") for x in X)
    labels = getattr(problem, "reference_labels", {})
    refs = _and([labels.get(k, k) for k in problem.references])
    return {"samples": int(n_samples), "infill": int(len(data) - n_samples), "verify_new": int(verified_new),
            "total_distinct": int(len(data) + verified_new),
            "note": "distinct designs run on the full model: samples + infill (the front check included) + those "
                    f"verify adds ({refs}, unless simulated before)"}


def _record(optimum, infill, history, summary, data, responses, models, pareto, problem):
    """``optimum.json``: the recommendation, the metamodels' last proposal beside it, refine's summary."""
    proposal = _proposal_record(optimum, infill, history, problem)
    rec = recommend(data, infill, models, problem)
    if rec is None:  # nothing feasible on the full model: the proposal is all there is, and it says so
        rec = {k: optimum.get(k) for k in ("design", *problem.derived_names,
                                           *(f"{r.name}_pred" for r in problem.responses))}
        rec.update(selection=optimum.get("selection"), feasible=False, recommendation={
            "basis": "no design the run simulated is feasible on the full model: the metamodels' last proposal "
                     "stands in, unverified by any feasible design", "decision_set": []})
    out = {**rec, "proposal": proposal}
    summary["designs"] = count_designs(data, len(responses), out, pareto, problem)
    out["refine"] = summary
    return jsonable(out)
