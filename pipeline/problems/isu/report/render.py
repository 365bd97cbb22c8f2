"""The report's documents: the figure captions, what the templates render, and the rendering.

``report.html`` and ``report.md`` are rendered by Jinja2 from
``pipeline/templates/``: one document body (``report_body.j2``) with its
blocks written once per format (``blocks.html.j2``, autoescaped, and
``blocks.md.j2``). The HTML is self-contained: the figures are embedded as
base64 PNG data URIs, the CSS is inline, nothing is loaded from elsewhere.
"""
from __future__ import annotations

import base64

import yaml

from .. import paper
from . import tables as rt
from ....report.common import environment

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



def render(context):
    """``report.md`` and ``report.html`` from the templates."""
    md = environment(html=False).get_template("report.md.j2").render(context)
    return {"report.md": md.rstrip("\n") + "\n",
            "report.html": environment(html=True).get_template("report.html.j2").render(context)}

