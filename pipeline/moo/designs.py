"""The designs a surrogate pipeline ran on the full model, gathered from its run's tables: the table its
verified front is taken on (:func:`pipeline.moo.verified_front`) and what they cost."""
from __future__ import annotations

import pandas as pd

#: verification.csv roles that are designs the surrogate pipeline found (the baseline and the paper's
#: optimum are references: simulated, counted, but not on its front).
FOUND_ROLES = ("optimum", "proposal", "pareto")


def pipeline_designs(responses, verification, columns, infill=None):
    """Every design the surrogate pipeline ran on the full model, with its full-model values.

    Parameters
    ----------
    responses : DataFrame
        ``responses.parquet`` (the sample).
    verification : DataFrame
        ``verification.csv``; its rows of :data:`FOUND_ROLES` join the table,
        the baseline and the paper's optimum (references) do not.
    columns : sequence of str
        The columns kept: the design, its full-model responses and ``feasible``
        (the study's :data:`~pipeline.model.study.DESIGN_COLUMNS`).
    infill : DataFrame, optional
        ``infill.parquet`` of the refine stage (the responses' columns).

    Returns
    -------
    DataFrame
        ``source`` (sample, infill, verify:<role>) and ``columns``.
    """
    parts = [responses.assign(source="sample")]
    if infill is not None and len(infill):
        parts.append(infill.assign(source="infill"))
    found = verification[verification["role"].isin(FOUND_ROLES)]
    parts.append(found.assign(source="verify:" + found["role"].astype(str)))
    return pd.concat([p[["source", *columns]] for p in parts], ignore_index=True)


def pipeline_cost(responses, verification, design_columns, infill=None):
    """Designs and simulations the surrogate pipeline spent: ``(distinct designs, design runs)``.

    Distinct designs (by ``design_columns``, the design variables) over the
    sample, the infill and every verified row (the baseline and the paper's
    optimum included); design runs count a design each time a stage simulated
    it (verify re-runs the optimum).
    """
    cols = list(design_columns)
    parts = [responses[cols], verification[cols]] + ([infill[cols]] if infill is not None else [])
    designs = pd.concat(parts, ignore_index=True)
    runs = len(responses) + (len(infill) if infill is not None else 0) + len(verification[cols].drop_duplicates())
    return int(len(designs.drop_duplicates())), int(runs)
