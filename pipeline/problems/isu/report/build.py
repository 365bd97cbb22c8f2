"""The report of one run: its figures, tables and documents from the run's artifacts (the report stage's work).

Reproduces the paper's Figs. 7-15 and Tables 1-2 from the run's artifacts
(the baseline's trajectories come from the ``trajectories`` stage) and
compares every number the paper reports (:mod:`pipeline.problems.isu.paper`) with ours,
with a one-line reason where they differ. The report reads and renders; it
runs no model. The documents are rendered by :mod:`.render`.
"""
from __future__ import annotations


import pandas as pd

from ....model.parameters import DESIGN_VARIABLES
from ....moo import pipeline_designs, verified_front
from ..companion import display_table, missing_note
from ..trajectories import as_runs
from . import audit as ra
from . import figures as sf
from . import model_figures as mf
from . import tables as rt
from .compare import comparison_display, comparison_table
from ....report.format import pct, seconds, sig, table_view
from ....report.common import figure_png, timings_table
from .render import document, render


def _verified(inputs):
    """The verified front's rows (f1, f2) among every design the run simulated (samples, infill, verify)."""
    designs = pipeline_designs(inputs["responses.parquet"], inputs["verification.csv"], ra.DESIGN_COLUMNS,
                               inputs.get("infill.parquet"))
    return designs.iloc[verified_front(designs, ra.OBJ, DESIGN_VARIABLES)]


def draw_figures(inputs, runs, ctx):
    """Every figure of the report: file name -> :class:`matplotlib.figure.Figure`."""
    params, verification, optimum = ctx.params, inputs["verification.csv"], inputs["optimum.json"]
    return {
        "fig07_gas_pressure.png": mf.fig07_gas_pressure(runs, params),
        "fig08_wheel_force.png": mf.fig08_wheel_force(runs, params),
        "fig10_damping_force.png": mf.fig10_damping_force(runs, params),
        "fig11_side_force.png": mf.fig11_side_force(runs, params),
        "fig12_acceleration.png": mf.fig12_acceleration(runs),
        "fig13_sobol.png": sf.fig13_sobol(inputs["sobol.csv"]),
        "fig14_metamodel.png": sf.fig14_metamodel(inputs["validation.csv"], inputs["predictions.csv"]),
        "fig15_improvement.png": sf.fig15_improvement(verification),
        "pareto_front.png": sf.pareto_front(inputs["pareto.csv"], verification, optimum, _verified(inputs)),
        "basins.png": mf.basins_figure(inputs["basins.parquet"], params),
        "pareto_designs.png": sf.pareto_designs(inputs["pareto.csv"], optimum, ctx.lower, ctx.upper,
                                                (ctx.study.L2_min, ctx.study.L2_max)),
    }


def _decision_view(optimum):
    """The recommendation's decision set as a table (None without one)."""
    rec = optimum.get("recommendation") or {}
    rows = rec.get("decision_set") or []
    if not rows:
        return None
    table = pd.DataFrame([{"sample": r["sample_id"], "origin": r["origin"], **r["design"],
                           **{o.name: r[o.name] for o in rt.OBJECTIVES}, "chosen": "yes" if r["chosen"] else ""}
                          for r in rows])
    return table_view(table, f"The decision set: verified-front designs within {rec['decision_share']:.0%} of the "
                             "front's range of the recommendation in every objective", {o.name: sig(5)
                                                                                      for o in rt.OBJECTIVES})


def run_tables(inputs, manifest, ctx, comparison):
    """The report's tables, formatted for the templates: key -> :class:`TableView`; and the CSV frames."""
    validation, sobol, ver = inputs["validation.csv"], inputs["sobol.csv"], inputs["verification.csv"]
    timings = timings_table(manifest)
    t1, t2 = rt.optimum_table(inputs["optimum.json"], ctx.params), rt.verification_table(ver)
    by_cause = rt.failures_by_cause(inputs["simulations.parquet"])
    vt = validation[["response", "model", "split", "r2", "rmse", "fit_time_s", "n_train", "n_eval", "selected"]]
    st = sobol[["response", "variable", "first_order", "first_low", "first_high", "total", "total_low",
                "total_high", "share_percent", "distinguishable"]]
    six = sig(6)
    views = {
        "timings": table_view(timings, "Timings", {"wall time [s]": seconds}),
        "failures": table_view(by_cause, "Failed simulations by cause") if len(by_cause) else None,
        "conditions": table_view(rt.conditions_table(inputs["simulations.parquet"]), "Simulations per condition"),
        "validation": table_view(vt, "Validation of the metamodel candidates (test: held-out designs; cv: "
                                     "cross-validation)", {"r2": sig(5), "fit_time_s": sig(3)}),
        "sobol": table_view(st, "Sobol indices computed on the final (refined) metamodels "
                                f"({ctx.config.sensitivity.confidence:.0%} "
                                "bootstrap confidence intervals)", {c: sig(3) for c in st.columns[2:9]}),
        "decision": _decision_view(inputs["optimum.json"]),
        "optimum": table_view(t1, "Design variables: baseline, our recommendation, the paper's optimum",
                              {"change [%]": pct, "paper's change [%]": pct}),
        "verification": table_view(t2, "Objectives of the recommendation on the full model; the metamodels' last "
                                       "proposal, predicted before it was simulated, against the full model",
                                   {"relative error [%]": lambda v: pct(v, 2), "metamodel predicted": six,
                                    "recommendation (full model)": six,
                                    "verification (full model)": six, "paper predicted": six,
                                    "paper verified": six}),
        "readings": table_view(rt.readings_table(ver), "Both readings on our full model, from one run of every "
                                                       "start: from rest (the paper's) and the worst steady state",
                               {c: six for c in ("f1 from rest [m/s^2]", "f1 worst [m/s^2]", "f2 from rest [N]",
                                                 "f2 worst [N]")}),
        "roles": table_view(rt.roles_table(ver), "The optimum, the baseline and the paper's optimum on our full "
                                                 "model (change: vs the baseline, negative is better)",
                            {"f1 change [%]": pct, "f2 change [%]": pct}),
        "comparison": table_view(comparison_display(comparison), "Ours vs the paper",
                                 {"ours": sig(5), "paper": sig(5), "difference": sig(5), "difference [%]": pct}),
    }
    companion = inputs.get("companion.csv")
    if companion is not None and len(companion):
        views["both_studies"] = table_view(display_table(companion), "Each design in both studies (full model)",
                                           {c: sig(5) for c in ("sinusoid f1 [m/s^2]", "sinusoid f2 [N]",
                                                                "terrain f1 [m/s^2]", "terrain f2 [N]")})
    frames = {"comparison.csv": comparison, "optimum_table.csv": t1, "verification_table.csv": t2,
              "timings.csv": timings}
    return views, frames



def build_report(inputs, manifest, ctx, figure_dpi):
    """Figures, tables and the Markdown / HTML report of a finished run.

    Parameters
    ----------
    inputs : dict
        The run's artifacts by file name: DataFrames ``samples.parquet``,
        ``simulations.parquet``, ``responses.parquet``, ``validation.csv``,
        ``predictions.csv``, ``sobol.csv``, ``pareto.csv``, ``refine_history.csv``,
        ``verification.csv``, ``verification_conditions.csv``,
        ``trajectories.parquet``, ``static_curves.parquet``, ``basins.parquet``, and the dicts
        ``optimum.json`` and ``trajectories.json``; when current, the optional
        ``infill.parquet``, ``audit_front.csv`` and ``audit.json`` (then the
        report compares the verified front with the audit's).
    manifest : dict
        The run's manifest (``timings`` per stage [s], ``versions``, ...).
    ctx : ModelContext
        ``params``, ``study``, bounds; ``config`` the whole effective config.
    figure_dpi : int
        Resolution of the PNG figures.

    Returns
    -------
    dict
        File name -> bytes (PNG) | str (Markdown, HTML) | DataFrame (CSV).
    """
    runs = as_runs(inputs["trajectories.parquet"], inputs["static_curves.parquet"], inputs["trajectories.json"])
    images = {name: figure_png(fig, figure_dpi) for name, fig in draw_figures(inputs, runs, ctx).items()}
    comparison = comparison_table(inputs, runs, ctx)
    views, frames = run_tables(inputs, manifest, ctx, comparison)
    views["refine"] = table_view(rt.refine_table(inputs["refine_history.csv"]), "Refinement rounds (errors at the "
                                 "chosen point: its prediction made before it was simulated vs the full model)",
                                 {"f1 error [%]": lambda v: pct(v, 2), "f2 error [%]": lambda v: pct(v, 2),
                                  "its change [%]": lambda v: pct(v, 2), "time [s]": seconds})
    audit = ra.comparison(inputs, manifest)  # None without a current audit (`make audit`)
    if audit is not None:
        images["audit_fronts.png"] = figure_png(ra.fronts_figure(audit), figure_dpi)
        views["audit"] = ra.table(audit)
        frames["audit_comparison.csv"] = audit["table"]
    context = document(inputs, manifest, ctx, runs, views, images)
    context["audit"] = audit
    if "both_studies" in views:
        context["both_note"] = missing_note(ctx, inputs["companion.csv"])
    documents = render(context)
    return {**images, **documents, **frames}
