"""The verify stage: the full model at the recommendation (paper Section 4.4, Table 2).

The recommendation (role ``optimum``: the selection rule on the verified
front, made by the refine stage) and the metamodels' last proposal (role
``proposal``) are simulated with the full model, next to the problem's
reference designs (the ISU's: the paper's baseline, Table A1, and the paper's
own optimum, Table 1, for comparison) and, with ``verify_front``,
``front_points`` Pareto points spread evenly along the front
(:func:`~pipeline.moo.fronts.front_rows`, the rule of the refine stage's front
check; ``all`` or 0: every point), all in one batch of
:meth:`~pipeline.problem.Problem.evaluate` with ``verify=True`` (identical
designs are simulated once). The ISU runs each design on the whole grid of
starts (MODEL.md section 6.1) there, so both readings of the objectives come
from one simulation: the worst steady state, and the orbit the start from rest
reaches (the paper's reading), its ``verify_columns``; the table's f1, f2,
max_rms and feasible are the study's reading (``study.orbit``). Improvements
follow the paper's convention, ``(baseline - value) / baseline * 100``:
positive is better.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..evaluation import simulate_batch
from ..moo.fronts import front_rows
from ..problem import objective_names, response_names
from . import StageError


def roles(problem):
    """Roles of the verified designs, in the order of the table."""
    return ("optimum", "proposal", *problem.references, "pareto")


def condition_roles(problem):
    """Roles whose per-condition rows go to the conditions table."""
    return ("optimum", *problem.references)


def _design_rows(pareto, optimum, verify_front, front_points, problem):
    """One row per design to verify: role, design, predictions (NaN where none)."""
    names = problem.space.names
    pred_cols = [f"{r}_pred" for r in response_names(problem)]
    obj_cols = [f"{o}_pred" for o in objective_names(problem)]
    rows = []
    try:
        d = optimum["design"]
        rows.append({"role": "optimum", **{k: float(d[k]) for k in names}, **{c: optimum.get(c) for c in pred_cols}})
    except (KeyError, TypeError):
        raise StageError(f"optimum.json has no complete 'design' ({', '.join(names)}): rerun `make optimize`") from None
    proposal = optimum.get("proposal") or {}
    if proposal.get("design"):  # the metamodels' last proposal, beside the recommendation made on verified designs
        rows.append({"role": "proposal", **{k: float(proposal["design"][k]) for k in names},
                     **{c: proposal.get(c) for c in pred_cols}})
    for role, design in problem.references.items():
        rows.append({"role": role, **{k: float(design[k]) for k in names}})
    if verify_front and len(pareto):
        missing = [c for c in (*names, *obj_cols) if c not in pareto.columns]
        if missing:
            raise StageError(f"pareto.csv lacks columns {missing}: rerun `make optimize`")
        cols = [*names, *obj_cols] + [c for c in pred_cols if c not in obj_cols and c in pareto]
        for rec in pareto[cols].iloc[front_rows(pareto, front_points, objective_names(problem))].to_dict("records"):
            rows.append({"role": "pareto", **rec})
    df = pd.DataFrame(rows)
    for c in pred_cols:
        df[c] = pd.to_numeric(df[c] if c in df else np.nan, errors="coerce").astype(float)
    for k in problem.space.integer_names:
        df[k] = df[k].round().astype(np.int64)
    return df


def _distinct(X):
    """(the distinct designs in the order they first appear, the row of each design among them)."""
    uniq, first, inverse = np.unique(X, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    return uniq[order], rank[np.asarray(inverse).reshape(-1)]


def verify(pareto, optimum, section, problem):
    """Full-model verification of the recommendation, the proposal, the reference designs and the front.

    Parameters
    ----------
    pareto : DataFrame
        From the refine stage (the design variables, ``<objective>_pred``, ...).
    optimum : dict
        From the refine stage (``design``, ``<response>_pred``, ``proposal``, ...).
    section : VerifySection
        ``verify_front``: also simulate Pareto points; ``front_points``: how
        many, spread along the front ("all" or 0: every point).
    problem : Problem

    Returns
    -------
    table : DataFrame
        One row per design: ``design_id``, ``role`` (:func:`roles`: optimum, the
        recommendation; proposal; the reference designs; pareto), the design
        variables, the derived quantities, ``<response>_pred`` (NaN for the
        reference designs), every response on the full model (in the study's
        reading), the problem's ``verify_columns`` (the ISU's: both readings'
        objectives, ``f1_from_rest`` ..., and ``worst_differs``),
        ``rel_error_<response>`` ((pred - actual) / actual), feasible, status,
        message, ``improvement_<objective>_percent`` (vs the baseline, positive
        = better), then the responses table's other columns (per condition).
    conditions : DataFrame
        The problem's per-condition rows (the ISU's ``simulations.parquet``
        columns; ``sample_id`` renamed ``design_id``) of the optimum and the
        reference designs, plus ``role``.
    """
    rows = _design_rows(pareto, optimum, section.verify_front, section.front_points, problem)
    names = list(problem.space.names)
    Xu, which = _distinct(problem.space.array(rows))
    sims, resp = simulate_batch(Xu, np.arange(len(Xu)), problem, verify=True)

    out = resp.iloc[which].reset_index(drop=True).drop(columns=["sample_id", *names])
    derived = list(problem.derived_names)
    pred_cols = [f"{r}_pred" for r in response_names(problem)]
    table = pd.concat([rows[["role", *names]].reset_index(drop=True), out[derived],
                       rows[pred_cols].reset_index(drop=True), out.drop(columns=derived)], axis=1)
    table.insert(0, "design_id", np.arange(len(table), dtype=np.int64))
    responses, objectives = response_names(problem), objective_names(problem)
    with np.errstate(divide="ignore", invalid="ignore"):
        for r in responses:
            table[f"rel_error_{r}"] = (table[f"{r}_pred"] - table[r]) / table[r]
        base = table.loc[table["role"] == "baseline"].iloc[0]
        for r in objectives:
            table[f"improvement_{r}_percent"] = (base[r] - table[r]) / base[r] * 100.0
    lead = ["design_id", "role", *names, *derived, *pred_cols, *responses, *getattr(problem, "verify_columns", ()),
            *(f"rel_error_{r}" for r in responses), "feasible", "status", "message",
            *(f"improvement_{o}_percent" for o in objectives)]
    table = table[lead + [c for c in table.columns if c not in lead]]

    parts = []
    for i in np.flatnonzero(table["role"].isin(condition_roles(problem)).to_numpy()):
        c = sims.loc[sims["sample_id"] == which[i]].copy()
        c["sample_id"] = int(table.at[i, "design_id"])
        c.insert(1, "role", table.at[i, "role"])
        parts.append(c)
    conditions = (pd.concat(parts, ignore_index=True).rename(columns={"sample_id": "design_id"}))
    return table, conditions


def run(inputs, section, problem):
    """Stage adapter (:mod:`pipeline.graph`): ``pareto.csv``, ``optimum.json`` -> ``verification.csv``,
    ``verification_conditions.csv``."""
    table, conditions = verify(inputs["pareto.csv"], inputs["optimum.json"], section, problem)
    return {"verification.csv": table, "verification_conditions.csv": conditions}
