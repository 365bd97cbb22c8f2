"""The verify stage: the full model at the recommendation (paper Section 4.4, Table 2).

The recommendation (role ``optimum``: the selection rule on the verified
front, made by the refine stage) and the metamodels' last proposal (role
``proposal``) are simulated with the full model under every study
condition, next to the paper's baseline design (Table A1), the
paper's own optimum (Table 1, for comparison) and, with ``verify_front``,
``front_points`` Pareto points spread evenly along the front in normalised f1
(:func:`~pipeline.moo.front_rows`, the rule of the refine
stage's front check; ``all`` or 0: every point), all in one vectorised
:func:`evaluate_designs` batch
(identical designs are simulated once). Each design runs the whole grid of
starts (MODEL.md section 6.1), so both readings of the objectives come from
one simulation: the worst steady state, and the orbit the start from rest
reaches (the paper's reading); the table's f1, f2, max_rms and feasible are
the study's reading (``study.orbit``). Improvements follow the paper's
convention, ``(baseline - value) / baseline * 100``: positive is better.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd

from ..model.parameters import BASELINE_DESIGN, DESIGN_VARIABLES, PAPER_OPTIMUM_DESIGN
from ..model.study import OBJECTIVES, ORBIT_CHOICES, RESPONSES, evaluate_designs
from ..moo import front_rows
from ..study_tables import study_frames
from . import StageError

#: Roles of the verified designs, in the order of the table.
ROLES = ("optimum", "proposal", "baseline", "paper_optimum", "pareto")
#: Roles whose per-condition rows go to the conditions table.
CONDITION_ROLES = ("optimum", "baseline", "paper_optimum")
#: Predicted responses, the objectives first (``f1_pred``, ``f2_pred``, ``max_rms_pred``).
PRED_COLUMNS = [f"{r.name}_pred" for r in RESPONSES]
OBJECTIVE_PRED_COLUMNS = [f"{o.name}_pred" for o in OBJECTIVES]
#: The objectives in both readings (MODEL.md section 7), from the same simulation: ``f1_from_rest`` ...
READING_COLUMNS = [f"{o.name}_{r}" for r in reversed(ORBIT_CHOICES) for o in OBJECTIVES]


def _design_rows(pareto, optimum, verify_front, front_points="all"):
    """One row per design to verify: role, design, predictions (NaN where none)."""
    rows = []
    try:
        d = optimum["design"]
        rows.append({"role": "optimum", **{k: float(d[k]) for k in DESIGN_VARIABLES},
                     **{c: optimum.get(c) for c in PRED_COLUMNS}})
    except (KeyError, TypeError):
        raise StageError("optimum.json has no complete 'design' (L1, L3, Dz, Dd, n): rerun `make optimize`") from None
    proposal = optimum.get("proposal") or {}
    if proposal.get("design"):  # the metamodels' last proposal, beside the recommendation made on verified designs
        rows.append({"role": "proposal", **{k: float(proposal["design"][k]) for k in DESIGN_VARIABLES},
                     **{c: proposal.get(c) for c in PRED_COLUMNS}})
    for role, design in (("baseline", BASELINE_DESIGN), ("paper_optimum", PAPER_OPTIMUM_DESIGN)):
        rows.append({"role": role, **{k: float(design[k]) for k in DESIGN_VARIABLES}})
    if verify_front and len(pareto):
        missing = [c for c in (*DESIGN_VARIABLES, *OBJECTIVE_PRED_COLUMNS) if c not in pareto.columns]
        if missing:
            raise StageError(f"pareto.csv lacks columns {missing}: rerun `make optimize`")
        cols = [*DESIGN_VARIABLES, *OBJECTIVE_PRED_COLUMNS] + [c for c in PRED_COLUMNS
                                                              if c not in OBJECTIVE_PRED_COLUMNS and c in pareto]
        for rec in pareto[cols].iloc[front_rows(pareto, front_points, [o.name for o in OBJECTIVES])].to_dict("records"):
            rows.append({"role": "pareto", **rec})
    df = pd.DataFrame(rows)
    for c in PRED_COLUMNS:
        df[c] = pd.to_numeric(df[c] if c in df else np.nan, errors="coerce").astype(float)
    df["n"] = df["n"].round().astype(np.int64)
    return df


def _readings(result, resp, ctx):
    """``resp`` with both readings' objectives (:data:`READING_COLUMNS`) and, when the study reads from rest,
    its f1, f2, max_rms, feasible, f1_nonperiodic, f1_rms_spread_max and per-condition RMS, side force and
    stop flag in that reading."""
    rest = result.from_rest_reading()
    resp = resp.copy()
    for o in OBJECTIVES:
        resp[f"{o.name}_from_rest"], resp[f"{o.name}_worst"] = rest[o.name], getattr(result, o.name)
    if ctx.study.orbit == "from_rest":
        for name in ("f1", "f2", "max_rms", "feasible"):
            resp[name] = rest[name]
        resp["f1_nonperiodic"], resp["f1_rms_spread_max"] = result.f1_nonperiodic("from_rest")
        for j, label in enumerate(ctx.condition_labels()):
            suffix = label.removeprefix("rms_")
            resp[label], resp["side_" + suffix], resp["stop_" + suffix] = (rest[k][:, j] for k in ("rms", "side", "stop"))
        failed = ~rest["ok"].all(axis=1) & (resp["status"] == "ok").to_numpy()
        resp.loc[failed, "status"] = "failed"
        resp.loc[failed, "message"] = "the start from rest failed in some condition (see the conditions table)"
    return resp


def verify(pareto, optimum, section, ctx):
    """Full-model verification of the optimum, the baseline, the paper's optimum and the front.

    Parameters
    ----------
    pareto : DataFrame
        From the optimize stage (L1, L3, Dz, Dd, n, f1_pred, f2_pred, ...).
    optimum : dict
        From the optimize stage (``design``, ``f1_pred``, ``f2_pred``, ...).
    section : VerifySection
        ``verify_front``: also simulate Pareto points; ``front_points``: how
        many, spread along the front ("all" or 0: every point).
    ctx : ModelContext

    Returns
    -------
    table : DataFrame
        One row per design: ``design_id``, ``role`` (optimum: the
        recommendation; proposal; baseline; paper_optimum; pareto), L1, L3, Dz, Dd [m], n, L2 [m], f1_pred,
        f2_pred, max_rms_pred (NaN for the baseline and the paper's optimum),
        f1 [m/s^2], f2 [N], max_rms [m/s^2] (full model, in the study's reading:
        ``study.orbit``), f1_from_rest, f2_from_rest (the orbit the start from
        rest reaches), f1_worst, f2_worst (every steady state found), both from
        the same simulation of the whole grid of starts, worst_differs (in some
        condition the worst orbit's RMS differs from rest's), rel_error_f1,
        rel_error_f2, rel_error_max_rms ((pred - actual) / actual),
        the per-condition RMS (``rms_T20_f1`` ...), feasible (every condition
        ran, every RMS <= limit, L2 within its limits), n_failed, status,
        message, improvement_f1_percent, improvement_f2_percent (vs the
        baseline, positive = better).
    conditions : DataFrame
        The rows per condition and orbit (:data:`pipeline.study_tables.SIM_COLUMNS`:
        ``orbit_id`` 0 the worst, ``basin_share``, ``from_rest``; ``sample_id``
        renamed ``design_id``) of the optimum, the baseline and the paper's
        optimum, plus ``role``.
    """
    rows = _design_rows(pareto, optimum, section.verify_front, section.front_points)
    X = rows[list(DESIGN_VARIABLES)].to_numpy(float)
    uniq, first, inverse = np.unique(X, axis=0, return_index=True, return_inverse=True)
    # Simulate each distinct design once, in the order it first appears.
    order = np.argsort(first, kind="stable")
    Xu = uniq[order]
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    which = rank[np.asarray(inverse).reshape(-1)]

    # Every steady state, so that both readings come from one simulation (the start from rest is one start).
    result = evaluate_designs(Xu, replace(ctx.study, orbit="worst"), ctx.params, eos=ctx.eos, ride_settings=ctx.ride)
    sims, resp = study_frames(result, ctx, np.arange(len(Xu)))
    resp = _readings(result, resp, ctx)

    out = resp.iloc[which].reset_index(drop=True).drop(columns=["sample_id", *DESIGN_VARIABLES])
    table = pd.concat([rows[["role", *DESIGN_VARIABLES]].reset_index(drop=True),
                       out[["L2"]],
                       rows[PRED_COLUMNS].reset_index(drop=True),
                       out.drop(columns=["L2"])], axis=1)
    table.insert(0, "design_id", np.arange(len(table), dtype=np.int64))
    with np.errstate(divide="ignore", invalid="ignore"):
        for r in (r.name for r in RESPONSES):
            table[f"rel_error_{r}"] = (table[f"{r}_pred"] - table[r]) / table[r]
        base = table.loc[table["role"] == "baseline"].iloc[0]
        for r in (o.name for o in OBJECTIVES):
            table[f"improvement_{r}_percent"] = (base[r] - table[r]) / base[r] * 100.0
    names = [r.name for r in RESPONSES]
    lead = ["design_id", "role", *DESIGN_VARIABLES, "L2", *PRED_COLUMNS, *names, *READING_COLUMNS, "worst_differs",
            *(f"rel_error_{r}" for r in names), "feasible", "status", "message",
            *(f"improvement_{o.name}_percent" for o in OBJECTIVES)]
    table = table[lead + [c for c in table.columns if c not in lead]]

    parts = []
    for i in np.flatnonzero(table["role"].isin(CONDITION_ROLES).to_numpy()):
        c = sims.loc[sims["sample_id"] == which[i]].copy()
        c["sample_id"] = int(table.at[i, "design_id"])
        c.insert(1, "role", table.at[i, "role"])
        parts.append(c)
    conditions = (pd.concat(parts, ignore_index=True).rename(columns={"sample_id": "design_id"}))
    return table, conditions


def run(inputs, section, ctx):
    """Stage adapter (:mod:`pipeline.graph`): ``pareto.csv``, ``optimum.json`` -> ``verification.csv``,
    ``verification_conditions.csv``."""
    table, conditions = verify(inputs["pareto.csv"], inputs["optimum.json"], section, ctx)
    return {"verification.csv": table, "verification_conditions.csv": conditions}
