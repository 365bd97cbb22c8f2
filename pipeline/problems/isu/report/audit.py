"""The audit in the report: the surrogate pipeline's verified front against NSGA-II run on the full model.

Shown only when the run folder holds a current audit (``make audit``; the
report node's optional inputs ``audit_front.csv``, ``audit.json``). The
numbers come from :mod:`pipeline.moo`'s pure functions: both
fronts on full-model values, their hypervolumes on the audit's reference
point, the ratio surrogate / direct, and the designs and simulations each
spent.
"""
from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from .... import graph
from ....model.parameters import DESIGN_VARIABLES
from ....model.study import OBJECTIVES, RESPONSES
from ....moo import compare_fronts, pipeline_cost, pipeline_designs, verified_front
from ....report.format import sig, table_view
from .tables import objective, role

OBJ = tuple(o.name for o in OBJECTIVES)
#: Columns of a table of the ISU's full-model designs (:func:`pipeline.moo.designs.design_columns` of the problem).
DESIGN_COLUMNS = (*DESIGN_VARIABLES, "L2", *(r.name for r in RESPONSES), "feasible")
SURROGATE_LABEL = "surrogate pipeline (verified front)"
#: The stages whose wall time is the surrogate pipeline's: those the verified front depends on.
SURROGATE_STAGES = graph.upstream("verify")


def comparison(inputs, manifest):
    """The audit against the surrogate pipeline, or None without a current audit.

    Parameters
    ----------
    inputs : dict
        The report's inputs; ``audit.json``, ``audit_front.csv`` and
        ``infill.parquet`` when present.
    manifest : dict
        ``timings`` per stage [s].

    Returns
    -------
    dict or None
        ``hypervolume_surrogate``, ``hypervolume_direct``, ``ratio``,
        ``reference_point`` (:func:`~pipeline.moo.compare_fronts`),
        ``surrogate`` and ``direct`` (the two fronts, DataFrames), ``table``
        (one row per method), ``record`` (``audit.json``), ``baseline`` (its
        verification row or None), ``designs_share`` (the pipeline's designs
        / the audit's).
    """
    if not {"audit.json", "audit_front.csv"} <= set(inputs):
        return None
    rec, direct = inputs["audit.json"], inputs["audit_front.csv"]
    responses, ver, infill = inputs["responses.parquet"], inputs["verification.csv"], inputs.get("infill.parquet")
    designs = pipeline_designs(responses, ver, DESIGN_COLUMNS, infill)
    surrogate = designs.iloc[verified_front(designs, OBJ, DESIGN_VARIABLES)].reset_index(drop=True)
    cmp = compare_fronts(surrogate[list(OBJ)].to_numpy(float), direct[list(OBJ)].to_numpy(float),
                         [rec["reference_point"][o] for o in OBJ])
    n_designs, n_runs = pipeline_cost(responses, ver, DESIGN_VARIABLES, infill)
    timings = manifest.get("timings", {})
    budget, batches = rec["budget"], rec.get("batches", {})
    # The wall time is the audit's last run: say so when that run loaded checkpointed batches.
    resumed = (f"; its last run loaded {batches['loaded']} of {batches['total']} batches"
               if batches.get("loaded") else "")
    rows = [(SURROGATE_LABEL, surrogate, cmp["hypervolume_surrogate"], n_designs, n_runs * rec["n_conditions"],
             sum(float(timings[s]) for s in SURROGATE_STAGES if s in timings)),
            (f"NSGA-II on the full model ({budget['pop_size']} x {budget['n_gen']}{resumed})", direct,
             cmp["hypervolume_direct"], rec["designs"], rec["simulations"],
             float(timings.get("audit", rec["wall_time_s"])))]
    table = pd.DataFrame([{"method": name, "front points": len(front), "hypervolume": hv,
                           f"best f1 [{objective('f1').unit}]": front["f1"].min() if len(front) else np.nan,
                           f"best f2 [{objective('f2').unit}]": front["f2"].min() if len(front) else np.nan,
                           "designs simulated": n, "simulations": sims, "wall time [s]": t}
                          for name, front, hv, n, sims, t in rows])
    return {**cmp, "surrogate": surrogate, "direct": direct, "table": table, "record": rec,
            "baseline": role(ver, "baseline"),
            "designs_share": n_designs / rec["designs"] if rec["designs"] else np.nan}


def table(audit):
    """The comparison as the templates show it."""
    ref = audit["reference_point"]
    caption = (f"Verified fronts on the full model: hypervolume up to the reference point (f1 {ref[0]:.4g}, "
               f"f2 {ref[1]:.5g} N), ratio surrogate / direct {audit['ratio']:.4f}")
    return table_view(audit["table"], caption, {"hypervolume": sig(5), "wall time [s]": sig(3)})


def _steps(ax, F, ref, color, label, marker):
    """A front as its attainment curve up to the reference point, with its points."""
    F = F[np.lexsort((F[:, 1], F[:, 0]))]
    inside = F[np.all(F < ref, axis=1)]  # non-dominated: f2 falls as f1 grows
    if len(inside):
        x = np.append(np.repeat(inside[:, 0], 2), ref[0])  # down at each point, then right to the next
        y = np.insert(np.repeat(inside[:, 1], 2), 0, ref[1])
        ax.plot(x, y, color=color, lw=1.0)
        ax.fill_between(x, y, ref[1], color=color, alpha=0.08)
    ax.scatter(F[:, 0], F[:, 1], s=24, marker=marker, color=color, label=label)


def fronts_figure(audit):
    """Both verified fronts (full-model values), the reference point and the baseline."""
    fig = Figure(figsize=(8, 5.5), layout="constrained")
    ax = fig.subplots()
    ref = np.asarray(audit["reference_point"], float)
    rec = audit["record"]
    for front, hv, color, marker, name in (
            (audit["surrogate"], audit["hypervolume_surrogate"], "tab:blue", "o", SURROGATE_LABEL),
            (audit["direct"], audit["hypervolume_direct"], "tab:red", "^",
             f"NSGA-II on the full model, {rec['designs']} designs")):
        F = front[list(OBJ)].to_numpy(float).reshape(-1, 2)
        _steps(ax, F, ref, color, f"{name}: {len(F)} points, hypervolume {hv:.5g}", marker)
    ax.scatter([ref[0]], [ref[1]], s=70, marker="+", color="black",
               label=f"reference point ({ref[0]:.3g}, {ref[1]:.4g} N)")
    base = audit["baseline"]
    if base is not None:
        ax.scatter([base["f1"]], [base["f2"]], s=90, marker="s", color="0.4", edgecolor="black", zorder=5,
                   label="baseline, full model")
    ax.set_xlabel(objective("f1").tex)
    ax.set_ylabel(objective("f2").tex)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    ax.set_title(f"Verified fronts on the full model: hypervolume ratio surrogate / direct {audit['ratio']:.4f}",
                 fontsize=11)
    return fig
