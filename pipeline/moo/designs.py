"""The designs a run simulated on the full model, what they cost, and two fronts compared by hypervolume."""
from __future__ import annotations

import pandas as pd

from ..problem import modelled_limits, objective_names

#: verification.csv roles that are designs the surrogate pipeline found (the reference designs, such as the
#: ISU's baseline and the paper's optimum, are simulated and counted, but not on its front).
FOUND_ROLES = ("optimum", "proposal", "pareto")


def design_columns(problem):
    """Columns a table of full-model designs needs for its verified front (:func:`pipeline.moo.verified_front`):
    the design variables, the derived quantities, the objectives, the limited responses, ``feasible``."""
    return [*problem.space.names, *problem.derived_names, *objective_names(problem),
            *(lim.name for lim in modelled_limits(problem)), "feasible"]


def pipeline_designs(responses, verification, columns, infill=None):
    """Every design the surrogate pipeline ran on the full model, with its full-model values.

    Parameters
    ----------
    responses : DataFrame
        ``responses.parquet`` (the sample).
    verification : DataFrame
        ``verification.csv``; its rows of :data:`FOUND_ROLES` join the table,
        the reference designs (the ISU's baseline and the paper's optimum) do not.
    columns : sequence of str
        The columns kept (:func:`design_columns`).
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


def pipeline_cost(responses, verification, names, infill=None):
    """Designs and simulations the surrogate pipeline spent: ``(distinct designs, design runs)``.

    Distinct designs over the sample, the infill and every verified row (the
    reference designs included); design runs count a design each time a stage
    simulated it (verify re-runs the optimum). ``names``: the design variables.
    """
    cols = list(names)
    parts = [responses[cols], verification[cols]] + ([infill[cols]] if infill is not None else [])
    designs = pd.concat(parts, ignore_index=True)
    runs = len(responses) + (len(infill) if infill is not None else 0) + len(verification[cols].drop_duplicates())
    return int(len(designs.drop_duplicates())), int(runs)
