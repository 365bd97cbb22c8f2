"""The refine stage's last designs (:mod:`pipeline.stages.refine`): the walk on the full model from the verified
front's extremes and its knee (:class:`pipeline.moo.walk.ExtremeWalk`)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..moo import verified_front
from ..moo.selection import make_scalarization
from ..moo.walk import EDGE_DESIGNS, ExtremeWalk
from ..problem import exact_ok, objective_names


def walk_extremes(data, first_id, round_no, section, problem, full_model, ref, budget):
    """The compass search on the full model from the verified front's extremes (:class:`~pipeline.moo.walk.
    ExtremeWalk`), ``budget`` designs at most, reason ``anchor``; its batches are rounds ``round_no``,
    ``round_no + 1``, ... (each its own checkpoint store).

    Where the metamodels see no gain left at a tail of the front, they may be wrong there (a corner the
    sample hardly saw, a regime boundary the front runs along): each walker starts at the design with the
    smallest value of one objective and steps along the coordinates (one level of an integer variable),
    keeping a step when its full-model objectives add hypervolume to the verified front. A step to a design
    the exact limits rule out (the ISU's L2) is shortened without a simulation. The last
    :data:`~pipeline.moo.walk.EDGE_DESIGNS` designs bisect the distance to the edges the steps crossed (a design
    past the reference point, failed or infeasible: the ISU's lowest f1 sits within 0.005 mm of Dz of a
    rebound-stop orbit), beside each walker's step of largest gain. With ``refine.walk_minimax``,
    the walker from the extreme of an objective that is the largest of per-condition columns (:func:`max_parts`;
    the ISU's f2) also takes trust-region steps on linear models of those columns
    (:mod:`pipeline.moo.minimax`), which follow the kink where two conditions' values are equal.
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
    columns = max_parts(data, problem) if section.walk_minimax else {}
    walk = ExtremeWalk(space.to_unit(space.array(data)), F, ok, ref, np.where(integer, 1.0 / span, 0.0),
                       valid=lambda U: exact_ok(problem, natural(U)), starts=knee,
                       parts={j: data[c].to_numpy(float) for j, c in columns.items()})
    ids = list(data["sample_id"].astype(np.int64))  # per row of the walk's table
    out, k = [], 0
    while k < budget:
        U, notes = walk.plan(budget - k, edges=budget - k <= EDGE_DESIGNS)
        if not len(U) and budget - k <= EDGE_DESIGNS:
            U, notes = walk.plan(budget - k)
        if not len(U):
            break
        X = natural(U)
        why = [_reason(n, ids, OBJ, space, span) for n in notes]
        resp = full_model(X, why, first_id + k, round_no + len(out))
        ok = resp["feasible"].astype(bool).to_numpy() & resp["status"].eq("ok").to_numpy()
        walk.tell(space.to_unit(X), resp[list(OBJ)].to_numpy(float), ok, notes,
                  parts={j: resp[c].to_numpy(float) for j, c in columns.items()})
        ids += list(resp["sample_id"].astype(np.int64))
        out.append(resp)
        k += len(X)
    return pd.concat(out, ignore_index=True) if out else empty


def max_parts(data, problem):
    """Objective index -> the per-condition columns whose largest it is (the ISU's f2: the peak side force over
    the conditions), for the problem's compositions (:meth:`~pipeline.problem.Problem.composition`) whose
    objective equals their maximum on every design of ``data``."""
    out = {}
    suffixes = problem.condition_suffixes() if hasattr(problem, "condition_suffixes") else []
    for j, name in enumerate(objective_names(problem)):
        comp = problem.composition(name) if hasattr(problem, "composition") else None
        cols = [comp.prefix + c for c in suffixes] if comp is not None else []
        if len(cols) < 2 or not set(cols) <= set(data.columns):
            continue
        values, f = data[cols].to_numpy(float), data[name].to_numpy(float)
        rows = np.all(np.isfinite(values), axis=1) & np.isfinite(f)
        if rows.any() and np.allclose(values[rows].max(axis=1), f[rows], rtol=1e-12, atol=0.0):
            out[j] = cols
    return out


def _reason(note, ids, names, space, span):
    """``anchor: walk from the f1 extreme, from sample 457, L3 -0.04 bound-widths`` and the like."""
    start = f"{names[note['objective']]} extreme" if note["objective"] is not None else "knee"
    j = note["var"]
    if j is None:
        return (f"anchor: walk from the {start}, from sample {ids[note['base']]}, a minimax step of "
                f"{note['step']:.4g} bound-widths along the kink of its parts")
    step = (f"{note['step'] * span[j]:+.0f} level" if space.integer[j] else f"{note['step']:+.4g} bound-widths")
    edge = ", halfway to the edge past which a step left the front's regime" if note.get("edge") else ""
    return f"anchor: walk from the {start}, from sample {ids[note['base']]}, {space.names[j]} {step}{edge}"
