"""The refine stage's designs after its rounds (:mod:`pipeline.stages.refine`): the front check with the final
designs, the walk on the full model from the verified front's extremes (:mod:`pipeline.stages.refine_walk`),
then the front's gaps (:mod:`pipeline.stages.refine_gaps`)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..moo.fronts import front_rows
from ..problem import objective_names
from .refine_gaps import fill_gaps
from .refine_plan import plan_final
from .refine_walk import walk_extremes


def after_rounds(models, pareto, data, infill, first_id, round_no, added, section, problem, full_model, ref):
    """The front check with the final designs (round ``round_no``), then the walk from the front's extremes
    (rounds from ``round_no + 1``), then the gaps of the front (the rounds after the walk's): (data, infill
    parts, the summary's counts)."""
    check = front_check(models, pareto, data, first_id, round_no, section, problem, full_model, ref,
                        section.max_designs - added)
    data = pd.concat([data, check.drop(columns=["round", "reason"])], ignore_index=True)
    spent = added + int(check["reason"].str.startswith("final").sum())
    walk = walk_extremes(data, first_id + len(check), round_no + 1, section, problem, full_model, ref,
                         min(section.anchor_designs, section.max_designs - spent))
    data = pd.concat([data, walk.drop(columns=["round", "reason"])], ignore_index=True)
    gap_round = int(walk["round"].max()) + 1 if len(walk) else round_no + 1
    gaps = fill_gaps(data, first_id + len(check) + len(walk), gap_round, section, problem, full_model, ref,
                     min(section.gap_designs, section.max_designs - spent - len(walk)))
    data = pd.concat([data, gaps.drop(columns=["round", "reason"])], ignore_index=True)
    counts = {"front_check_designs": int((check["reason"] == "front_check").sum()),
              "final_designs": int(check["reason"].str.startswith("final").sum()), "anchor_designs": int(len(walk)),
              "gap_designs": int(len(gaps))}
    return data, [*infill, check, walk, gaps], counts


def front_check(models, pareto, data, first_id, round_no, section, problem, full_model, ref, budget):
    """The designs after the rounds (:func:`~pipeline.stages.refine_plan.plan_final`), simulated with
    ``round`` = ``round_no``."""
    names = objective_names(problem)
    X, reasons = plan_final(models, pareto, data, round_no, section, problem, ref, budget,
                            lambda table, k: front_rows(table, k, names))
    if not len(X):
        return data.iloc[:0].assign(round=np.int64(round_no), reason="")
    return full_model(X, reasons, first_id, round_no)
