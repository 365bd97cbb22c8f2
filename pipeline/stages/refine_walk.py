"""The refine stage's last designs (:mod:`pipeline.stages.refine`): the walk on the full model from the verified
front's extremes and its knee (:class:`pipeline.moo.walk.ExtremeWalk`)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..moo import verified_front
from ..moo.selection import make_scalarization
from ..moo.walk import ExtremeWalk
from ..problem import exact_ok, objective_names


def walk_extremes(data, first_id, round_no, section, problem, full_model, ref, budget):
    """The compass search on the full model from the verified front's extremes (:class:`~pipeline.moo.walk.
    ExtremeWalk`), ``budget`` designs at most, reason ``anchor``; its batches are rounds ``round_no``,
    ``round_no + 1``, ... (each its own checkpoint store).

    Where the metamodels see no gain left at a tail of the front, they may be wrong there (a corner the
    sample hardly saw, a regime boundary the front runs along): each walker starts at the design with the
    smallest value of one objective and steps along the coordinates (one level of an integer variable),
    keeping a step when its full-model objectives add hypervolume to the verified front. A step to a design
    the exact limits rule out (the ISU's L2) is shortened without a simulation.
    """
    empty = data.iloc[:0].assign(round=np.int64(round_no), reason="")
    if budget <= 0 or not len(data):
        return empty
    space, OBJ = problem.space, objective_names(problem)
    span = space.upper - space.lower
    integer = space.integer
    natural = lambda U: np.where(integer, np.round(space.from_unit(U)), space.from_unit(U))
    ok = data["feasible"].astype(bool).to_numpy() & (data["status"].eq("ok").to_numpy() if "status" in data else True)
    F = data[list(OBJ)].to_numpy(float)
    rows = verified_front(data, OBJ, space.names)
    knee = [int(rows[make_scalarization(problem.config.optimize, F[rows], OBJ).choose(F[rows])[0]])] if len(rows) else []
    walk = ExtremeWalk(space.to_unit(space.array(data)), F, ok, ref, np.where(integer, 1.0 / span, 0.0),
                       valid=lambda U: exact_ok(problem, natural(U)), starts=knee)
    ids = list(data["sample_id"].astype(np.int64))  # per row of the walk's table
    out, k = [], 0
    while k < budget:
        U, notes = walk.plan(budget - k)
        if not len(U):
            break
        X = natural(U)
        why = [_reason(n, ids, OBJ, space, span) for n in notes]
        resp = full_model(X, why, first_id + k, round_no + len(out))
        ok = resp["feasible"].astype(bool).to_numpy() & resp["status"].eq("ok").to_numpy()
        walk.tell(space.to_unit(X), resp[list(OBJ)].to_numpy(float), ok, notes)
        ids += list(resp["sample_id"].astype(np.int64))
        out.append(resp)
        k += len(X)
    return pd.concat(out, ignore_index=True) if out else empty


def _reason(note, ids, names, space, span):
    """``anchor: walk from the f1 extreme, from sample 457, L3 -0.04 bound-widths`` and the like."""
    start = f"{names[note['objective']]} extreme" if note["objective"] is not None else "knee"
    j = note["var"]
    step = (f"{note['step'] * span[j]:+.0f} level" if space.integer[j] else f"{note['step']:+.4g} bound-widths")
    return f"anchor: walk from the {start}, from sample {ids[note['base']]}, {space.names[j]} {step}"
