"""Stage: the report of one run (figures, tables, Markdown and HTML).

Reproduces the paper's Figs. 7-15 and Tables 1-2 from the run's artifacts
(the baseline's trajectories come from the ``trajectories`` stage) and
compares every number the paper reports (:mod:`pipeline.paper`) with ours,
with a one-line reason where they differ. The report reads and renders; it
runs no model.

``report.html`` and ``report.md`` are rendered by Jinja2 from
``pipeline/templates/``: one document body (``report_body.j2``) with its
blocks written once per format (``blocks.html.j2``, autoescaped, and
``blocks.md.j2``). The HTML is self-contained: the figures are embedded as
base64 PNG data URIs, the CSS is inline, nothing is loaded from elsewhere.
"""
from __future__ import annotations

import base64
import io
import re

import pandas as pd
import yaml
from jinja2 import Environment, PackageLoader, StrictUndefined
from markupsafe import Markup

from .. import paper
from ..model.parameters import DESIGN_VARIABLES
from ..moo import verified_front
from . import report_audit as ra
from . import report_figures as sf
from . import report_model_figures as mf
from . import report_tables as rt
from .report_compare import comparison_display, comparison_table
from .report_format import fmt, md_cell, pct, seconds, sig, table_view
from ..problems.isu.trajectories import as_runs

FIGURE_CAPTIONS = {
    "fig07_gas_pressure.png": "Paper Fig. 7. Gas pressure of the baseline against wheel travel for the ideal gas "
                              "(isothermal, adiabatic), Beattie-Bridgeman (the paper's real gas) and the reference "
                              "equation of state of nitrogen (ours, beyond the paper), at {temps} degC.",
    "fig08_wheel_force.png": "Paper Fig. 8. Static wheel spring force of the baseline against wheel travel at {temps} "
                             "degC (the run's equation of state and charge rule).",
    "fig10_damping_force.png": "Paper Fig. 10. Damping force at the piston (F_c) and at the wheel (F_wc = F_c G) "
                               "along the steady-state sinusoid {sweep}, baseline, {first} degC.",
    "fig11_side_force.png": "Paper Fig. 11. Side force on the cylinder wall along the same sinusoid at {temps} "
                            "degC (paper: peak {p.PEAK_SIDE_FORCE.wording}).",
    "fig12_acceleration.png": "Paper Fig. 12. Body acceleration of the baseline over the steady-state window and "
                              "its RMS, {study} (paper: RMS {rms}, peak {p.PEAK_ACCELERATION.wording} m/s^2).",
    "fig13_sobol.png": "Paper Fig. 13. Sobol sensitivity of the two objectives, computed on the final (refined) "
                       "metamodels: shares "
                       "next to the paper's (top), first-order and total indices with their bootstrap confidence "
                       "intervals (bottom).",
    "fig14_metamodel.png": "Paper Fig. 14. Predicted against actual objective values of the selected metamodels "
                           "on the held-out test designs (grey: training designs).",
    "fig15_improvement.png": "Paper Fig. 15. Baseline and optimum objectives on the full model (log axis) and the "
                             "change in percent (right axis), next to the paper's {changes}.",
    "pareto_front.png": "The Pareto front predicted by the metamodels and its verification on the full model; the "
                        "verified front of every design the run simulated, on which the recommendation is chosen, "
                        "with its decision set; the baseline, the metamodels' last proposal and the paper's "
                        "optimum (on our model; named in the legend when it lies beyond the axes).",
    "basins.png": "The chosen optimum's basins of attraction (MODEL.md section 6.1): which steady state each start "
                  "of a grid finer than the study's reaches, in the plane of the initial wheel travel and body "
                  "velocity at phase 0 of the road; the legend gives each orbit's RMS, stop penetration, orbit "
                  "length (k periods; non-periodic: none found) and share of the starts.",
    "pareto_designs.png": "The design variables and the derived crank length L2 along the Pareto front, against "
                          "the predicted f1; dotted lines are the bounds of the design space, red ones the L2 limits.",
    "audit_fronts.png": "The surrogate pipeline's verified front (the non-dominated feasible designs among every "
                        "design it ran on the full model) and the front of NSGA-II run directly on the full model "
                        "(the audit), both on full-model values; the shaded areas up to the reference point are "
                        "their hypervolumes.",
}
MODEL_FIGURES = ("fig07_gas_pressure.png", "fig08_wheel_force.png", "fig10_damping_force.png",
                 "fig11_side_force.png", "fig12_acceleration.png")
SPACES = re.compile(r"\s+")


def _verified(inputs):
    """The verified front's rows (f1, f2) among every design the run simulated (samples, infill, verify)."""
    designs = ra.pipeline_designs(inputs["responses.parquet"], inputs["verification.csv"], ra._COLUMNS,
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


def figure_png(fig, dpi):
    """PNG bytes of a figure."""
    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png", bbox_inches="tight")
    return buf.getvalue()


def captions(runs):
    """The figure captions, with the run's settings and the paper's numbers filled in."""
    temps = runs["temperatures"]
    values = {
        "p": paper, "temps": " and ".join(f"{t:g}" for t in temps), "first": f"{temps[0]:g}",
        "sweep": f"{runs['sweep_amplitude']:g} m, {runs['sweep_frequency']:g} Hz",
        "study": f"at the study amplitude {runs['study_amplitude']:g} m and {runs['study_frequency']:g} Hz",
        "rms": " / ".join(f"{r.value:g}" for r in paper.RMS_ACCELERATION.values()) + " m/s^2",
        "changes": " and ".join(f"{v.value:g} %" for v in paper.IMPROVEMENT.values()),
    }
    return {name: text.format(**values) for name, text in FIGURE_CAPTIONS.items()}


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
    timings = rt.timings_table(manifest)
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
    frames = {"comparison.csv": comparison, "optimum_table.csv": t1, "verification_table.csv": t2,
              "timings.csv": timings}
    return views, frames


def document(inputs, manifest, ctx, runs, tables, images):
    """What the templates render: the run's numbers, tables and figures."""
    cfg, ver = ctx.config, inputs["verification.csv"]
    responses, sims = inputs["responses.parquet"], inputs["simulations.parquet"]
    caps = captions(runs)
    figures = {name: {"name": name, "caption": caps[name],
                      "uri": "data:image/png;base64," + base64.b64encode(png).decode("ascii")}
               for name, png in images.items()}
    front = ver[ver["role"] == "pareto"]
    proposal = inputs["optimum.json"].get("proposal") or inputs["optimum.json"]
    return {
        "title": f"ISU robust design study: run '{cfg.run.name}'",
        "paper": paper, "cfg": cfg, "ctx": ctx, "runs": runs, "tables": tables, "figures": figures,
        "model_figures": MODEL_FIGURES, "manifest": manifest, "versions": manifest.get("versions", {}),
        "digest": manifest.get("config_digest", cfg.digest()),
        "config_yaml": yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False, default_flow_style=None),
        "conditions": rt.conditions_note(ctx.study.conditions),
        "n_samples": len(inputs["samples.parquet"]),
        "n_simulations": len(sims[["sample_id", "condition_id"]].drop_duplicates()),  # a row per orbit
        "reading": cfg.study.orbit, "n_starts": len(cfg.model.ride.start_travel) * len(cfg.model.ride.start_velocity),
        "hidden": rt.hidden_orbits(inputs["verification_conditions.csv"], "optimum", ctx.params),
        "n_failed": int((responses["status"] != "ok").sum()),
        "n_failed_simulations": int((sims["status"] != "ok").sum()),
        "n_feasible": int(responses["feasible"].astype(bool).sum()),
        "optimum": inputs["optimum.json"], "opt": rt.role(ver, "optimum").to_dict(),
        "base": rt.role(ver, "baseline").to_dict(), "obj": {o.name: o for o in rt.OBJECTIVES},
        "recommendation": inputs["optimum.json"].get("recommendation") or {},
        "proposal": proposal, "proposal_verified": proposal.get("verified"),
        "polish": proposal.get("polish") or {},
        "n_front": proposal.get("n_front", len(inputs["pareto.csv"])),
        "front": {"n": len(front), "f1_error": 100 * front["rel_error_f1"].abs().median(),
                  "f2_error": 100 * front["rel_error_f2"].abs().median(),
                  "n_feasible": int(front["feasible"].astype(bool).sum())} if len(front) else None,
    }


def _squash(text):
    """One line: runs of white space (the template's line breaks) to one space."""
    out = SPACES.sub(" ", str(text)).strip()
    return Markup(out) if isinstance(text, Markup) else out


def environment(html: bool) -> Environment:
    """The Jinja2 environment of the templates; autoescaping on for HTML."""
    env = Environment(loader=PackageLoader("pipeline", "templates"), autoescape=html, trim_blocks=True,
                      lstrip_blocks=True, keep_trailing_newline=True, undefined=StrictUndefined)
    env.filters.update(fmt=fmt, pct=pct, md_cell=md_cell, squash=_squash, g=lambda v: f"{v:g}")
    return env


def render(context):
    """``report.md`` and ``report.html`` from the templates."""
    md = environment(html=False).get_template("report.md.j2").render(context)
    return {"report.md": md.rstrip("\n") + "\n",
            "report.html": environment(html=True).get_template("report.html.j2").render(context)}


def run(inputs, section, ctx, manifest):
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
    section : ReportSection
        ``figure_dpi``.
    ctx : ModelContext
        ``params``, ``study``, bounds; ``config`` the whole effective config.
    manifest : dict
        The run's manifest (``timings`` per stage [s], ``versions``, ...).

    Returns
    -------
    dict
        ``{"report": {file name: bytes (PNG) | str (Markdown, HTML) | DataFrame (CSV)}}``.
    """
    if hasattr(ctx, "report_figures"):  # a problem with its own figures and no paper to compare (the terrain study)
        from .report_terrain import run as run_own

        return run_own(inputs, section, ctx, manifest)
    runs = as_runs(inputs["trajectories.parquet"], inputs["static_curves.parquet"], inputs["trajectories.json"])
    images = {name: figure_png(fig, section.figure_dpi) for name, fig in draw_figures(inputs, runs, ctx).items()}
    comparison = comparison_table(inputs, runs, ctx)
    views, frames = run_tables(inputs, manifest, ctx, comparison)
    views["refine"] = table_view(rt.refine_table(inputs["refine_history.csv"]), "Refinement rounds (errors at the "
                                 "chosen point: its prediction made before it was simulated vs the full model)",
                                 {"f1 error [%]": lambda v: pct(v, 2), "f2 error [%]": lambda v: pct(v, 2),
                                  "its change [%]": lambda v: pct(v, 2), "time [s]": seconds})
    audit = ra.comparison(inputs, manifest)  # None without a current audit (`make audit`)
    if audit is not None:
        images["audit_fronts.png"] = figure_png(ra.fronts_figure(audit), section.figure_dpi)
        views["audit"] = ra.table(audit)
        frames["audit_comparison.csv"] = audit["table"]
    context = document(inputs, manifest, ctx, runs, views, images)
    context["audit"] = audit
    documents = render(context)
    return {"report": {**images, **documents, **frames}}
