"""The refine stage's record (:mod:`pipeline.stages.refine`): the recommendation on the verified front with
its decision set, the metamodels' last proposal with its verification, the designs counted."""
from __future__ import annotations

import numpy as np

from ..jsonable import jsonable
from ..model.parameters import BASELINE_DESIGN, DESIGN_VARIABLES, INTEGER_VARIABLES, PAPER_OPTIMUM_DESIGN
from ..model.study import OBJECTIVES, RESPONSES
from ..moo import decision_set, front_rows, make_scalarization, verified_front
from .refine_plan import _Batch, _unit

OBJ = tuple(o.name for o in OBJECTIVES)

def _origins(data, infill):
    """Per row of ``data``: where its design came from (``sample``, or ``round k: <reason>``)."""
    by_id = {int(s): f"round {int(r)}: {why}" for s, r, why in zip(infill["sample_id"], infill["round"],
                                                                     infill["reason"])}
    return [by_id.get(int(s), "sample") for s in data["sample_id"]]


def _design_record(row):
    return {v: (int(row[v]) if v in INTEGER_VARIABLES else float(row[v])) for v in DESIGN_VARIABLES}


def recommend(data, infill, models, ctx):
    """The selection rule on the verified front of ``data`` and the decision set around its choice.

    Returns
    -------
    dict or None
        The ``optimum.json`` fields of the recommendation (None when no design
        is feasible on the full model).
    """
    osec = ctx.config.optimize
    rows = verified_front(data, OBJ, DESIGN_VARIABLES)
    if not len(rows):
        return None
    front = data.iloc[rows].reset_index(drop=True)
    origin = np.asarray(_origins(front, infill), dtype=object)
    F = front[list(OBJ)].to_numpy(float)
    i, details = make_scalarization(osec, F, OBJ).choose(F)
    close = decision_set(F, i, osec.decision_share)
    best = front.iloc[i]
    X = best[list(DESIGN_VARIABLES)].to_numpy(float)[None, :]
    pred = {f"{r.name}_pred": float(np.asarray(models[r.name].predict(X), float).reshape(-1)[0])
            for r in RESPONSES if r.name in models}
    span = np.ptp(F, axis=0)
    return {
        "design": _design_record(best), "L2": float(best["L2"]),
        **{name: float(best[name]) for name in (*OBJ, "max_rms")}, "feasible": True, **pred,
        "selection": osec.selection, "selection_details": {**details, "front_index": int(i)},
        "recommendation": {
            "basis": (f"optimize.selection = {osec.selection!r} on the verified front: the {len(front)} non-dominated "
                      f"feasible designs among the {len(data)} the run simulated on the full model (samples, infill, "
                      "front check); its f1, f2 and max_rms are full-model values, the *_pred ones the final "
                      "metamodels' at it (which have seen it)"),
            "sample_id": int(best["sample_id"]), "origin": str(origin[i]), "n_front": int(len(front)),
            "decision_share": float(osec.decision_share),
            "decision_range": {o: float(osec.decision_share * s) for o, s in zip(OBJ, span)},
            "decision_set": [{"sample_id": int(front.at[j, "sample_id"]), "origin": str(origin[j]),
                              "design": _design_record(front.iloc[j]),
                              **{o: float(front.at[j, o]) for o in OBJ}, "chosen": bool(j == i)} for j in close],
            "decision_note": (f"{len(close)} design(s) of the verified front lie within "
                              f"{osec.decision_share:.0%} of the front's range of the recommendation in every "
                              "objective" + (": the choice is firm" if len(close) == 1 else
                                             ": any of them is as good a choice by the rule's measure")),
        },
    }


def _proposal_record(optimum, infill, history):
    """The metamodels' last proposal (the optimize record) with its verification by the round that simulated it."""
    out = dict(optimum)
    last = history.iloc[-1] if len(history) else None
    if last is not None and np.isfinite(last[f"rel_error_{OBJ[0]}"]):
        k = int(last["round"])
        row = infill.loc[infill["round"] == k].iloc[0]
        out["verified"] = {
            "round": k, **{o: float(row[o]) for o in (*OBJ, "max_rms")}, "feasible": bool(row["feasible"]),
            "sample_id": int(row["sample_id"]), **{f"rel_error_{o}": float(last[f"rel_error_{o}"]) for o in OBJ},
            "prediction": (f"{', '.join(f'{o}_pred' for o in OBJ)} were predicted before this design was simulated, "
                           f"by the metamodels of round {k - 1}" + (" (the fit stage's)" if k == 1 else ""))}
    else:
        out["verified"] = None
        out["note"] = ("no refine round simulated this proposal fresh (refine off, or it had been simulated before): "
                       "the verify stage checks it")
    return out


def count_designs(data, n_samples, record, pareto, ctx):
    """Distinct designs the pipeline simulates: samples, infill (the front check included) and those verify adds.

    verify simulates the recommendation, the proposal, the baseline, the
    paper's optimum and, with ``verify.verify_front``, ``verify.front_points``
    front points (:func:`pipeline.moo.front_rows`); those not
    simulated already count.
    """
    vsec = ctx.config.verify
    X = [[float(d[v]) for v in DESIGN_VARIABLES]
         for d in (record["design"], record["proposal"]["design"], BASELINE_DESIGN, PAPER_OPTIMUM_DESIGN)]
    if vsec.verify_front and len(pareto):
        X += pareto[list(DESIGN_VARIABLES)].to_numpy(float)[front_rows(pareto, vsec.front_points, OBJ)].tolist()
    batch = _Batch(_unit(data[list(DESIGN_VARIABLES)].to_numpy(float), ctx), ctx)
    verified_new = sum(batch.add(x, "verify") for x in X)
    return {"samples": int(n_samples), "infill": int(len(data) - n_samples), "verify_new": int(verified_new),
            "total_distinct": int(len(data) + verified_new),
            "note": "distinct designs run on the full model: samples + infill (the front check included) + those "
                    "verify adds (the baseline and the paper's optimum, unless simulated before)"}


def _record(optimum, infill, history, summary, data, responses, models, pareto, ctx):
    """``optimum.json``: the recommendation, the metamodels' last proposal beside it, refine's summary."""
    proposal = _proposal_record(optimum, infill, history)
    rec = recommend(data, infill, models, ctx)
    if rec is None:  # nothing feasible on the full model: the proposal is all there is, and it says so
        rec = {k: optimum.get(k) for k in ("design", "L2", *(f"{r.name}_pred" for r in RESPONSES))}
        rec.update(selection=optimum.get("selection"), feasible=False, recommendation={
            "basis": "no design the run simulated is feasible on the full model: the metamodels' last proposal "
                     "stands in, unverified by any feasible design", "decision_set": []})
    out = {**rec, "proposal": proposal}
    summary["designs"] = count_designs(data, len(responses), out, pareto, ctx)
    out["refine"] = summary
    return jsonable(out)
