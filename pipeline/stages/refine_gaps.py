"""The refine stage's last designs (:mod:`pipeline.stages.refine`): the gaps of the verified front filled on the
full model (:mod:`pipeline.moo.gaps`)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..moo import hypervolume, verified_front
from ..moo.gaps import front_gaps, input_scaler, midpoint
from ..moo.infill import is_new
from ..problem import exact_ok, objective_names, problem_features
from .refine_plan import FRONT_MIN_GAIN


def fill_gaps(data, first_id, round_no, section, problem, full_model, ref, budget):
    """Designs halfway across the largest gaps of the verified front, ``budget`` at most, reason ``gap``; its
    batches are rounds ``round_no``, ``round_no + 1``, ... (each its own checkpoint store).

    After the walk has stretched the front's ends, what it lacks is between its designs: each batch takes
    the ``refine.n_jobs`` largest gaps between neighbours of the verified front (:func:`~pipeline.moo.gaps.
    front_gaps`, the most hypervolume a design between them can add) whose pair has not been tried, and
    simulates the design halfway between the two in the model's inputs (:func:`~pipeline.moo.gaps.midpoint`:
    the ISU's orifice area, not its diameter on two numbers of orifices). A midpoint that lands on the front
    splits its gap into two, which later batches may take. It stops when no untried gap is larger than
    :data:`~pipeline.stages.refine_plan.FRONT_MIN_GAIN` of the front's hypervolume. A midpoint the exact
    limits rule out (the ISU's L2), or equal in the model's inputs to a design simulated, is skipped without a
    simulation. Two objectives only (a front of more has no neighbours in a line): otherwise no designs.
    """
    empty = data.iloc[:0].assign(round=np.int64(round_no), reason="")
    names = list(objective_names(problem))
    if budget <= 0 or len(names) != 2 or not len(data):
        return empty
    space, features = problem.space, problem_features(problem)
    inputs = input_scaler(space, features)
    tried, out, k = set(), [], 0
    while k < budget:
        rows = verified_front(data, names, space.names)
        F, X = data[names].to_numpy(float)[rows], space.array(data)[rows]
        ids = data["sample_id"].to_numpy(np.int64)[rows]
        order, areas = front_gaps(F)
        min_area = FRONT_MIN_GAIN * hypervolume(F, ref)
        known = inputs(space.array(data))
        plan, why = [], []
        for i in np.argsort(-areas, kind="stable"):
            if areas[i] <= min_area or len(plan) == min(section.n_jobs, budget - k):
                break
            a, b = order[i], order[i + 1]
            if (ids[a], ids[b]) in tried:
                continue
            tried.add((ids[a], ids[b]))
            x = midpoint(X[a], X[b], space, features)
            taken = np.vstack([known, inputs(np.array(plan))]) if plan else known
            if exact_ok(problem, x[None, :])[0] and is_new(inputs(x), taken)[0]:
                plan.append(x)
                why.append(f"gap: halfway between samples {ids[a]} and {ids[b]} of the verified front "
                           f"(a gap of {areas[i]:.4g})")
        if not plan:
            break
        resp = full_model(np.array(plan), why, first_id + k, round_no + len(out))
        data = pd.concat([data, resp.drop(columns=["round", "reason"])], ignore_index=True)
        out.append(resp)
        k += len(plan)
    return pd.concat(out, ignore_index=True) if out else empty
