"""The report of a problem other than the paper's study: what every run has, nothing of the ISU.

:mod:`pipeline.stages.report` draws the paper's figures and compares the run
with the paper; a problem without those parts (any but ``isu-sine``) gets this
report instead, from the protocol alone (:class:`pipeline.problem.Problem`):
the run, the metamodels, the Sobol indices, the recommendation, refine, the
verification and the fronts of the first two objectives: predicted, verified
(every design the run simulated on the full model) and, when the problem
gives it (``known_front(n)`` -> (F, X) and ``known_hypervolume(ref)``), its
known front with the verified front's hypervolume ratio to it. Same
templates' blocks, same files (``report.html``, ``report.md``, PNGs, CSVs).
"""
from __future__ import annotations

import base64

import numpy as np
import pandas as pd
import yaml

from ..moo import verified_front
from ..moo.designs import design_columns, pipeline_designs
from ..moo.hypervolume import hypervolume, reference_from
from ..problem import objective_names
from .common import environment, figure_png, timings_table
from .format import seconds, sig, table_view


def verified_designs(inputs, problem):
    """The rows of the verified front among every design the run simulated (sample, infill, verify)."""
    designs = pipeline_designs(inputs["responses.parquet"], inputs["verification.csv"], design_columns(problem),
                               inputs.get("infill.parquet"))
    return designs.iloc[verified_front(designs, objective_names(problem), problem.space.names)]


def fronts(inputs, problem, verified):
    """The hypervolumes: the reference point by the audit section's rule (the baseline's objectives from
    ``verification.csv``), the verified front's, and the known front's and the ratio when the problem has one."""
    ver, names = inputs["verification.csv"], list(objective_names(problem))
    base = ver.loc[ver["role"] == "baseline", names].to_numpy(float)[0]
    ref, rule, _ = reference_from(problem.config.audit, lambda: base)
    out = {"reference_point": [float(v) for v in ref], "rule": rule,
           "verified": hypervolume(verified[names].to_numpy(float), ref), "n_verified": len(verified)}
    if hasattr(problem, "known_hypervolume"):
        out["known"] = float(problem.known_hypervolume(ref))
        out["ratio"] = out["verified"] / out["known"] if out["known"] > 0 else float("nan")
    return out


def pareto_figure(inputs, problem, verified):
    """The first two objectives: the predicted front, the verified one, the known one, baseline and optimum."""
    import matplotlib.pyplot as plt

    a, b = objective_names(problem)[:2]
    ver, pareto, opt = inputs["verification.csv"], inputs["pareto.csv"], inputs["optimum.json"]
    fig, ax = plt.subplots(figsize=(7, 4.6))
    if hasattr(problem, "known_front"):
        F, _ = problem.known_front(400)
        gaps = np.flatnonzero(np.diff(F[:, 1]) > 0) + 1  # draw each piece of a disconnected front as its own line
        for i, piece in enumerate(np.split(F, gaps)):
            ax.plot(piece[:, 0], piece[:, 1], "-", color="0.6", lw=4, alpha=0.6, label="known front" if not i else None)
    ax.plot(pareto[f"{a}_pred"], pareto[f"{b}_pred"], ".", color="tab:blue", ms=5, label="predicted front")
    ax.plot(verified[a], verified[b], "o", mfc="none", mec="tab:green", ms=6, label="verified front (full model)")
    base = ver[ver["role"] == "baseline"]
    ax.plot(base[a], base[b], "s", color="black", label="baseline")
    ax.plot([opt[a]], [opt[b]], "*", color="tab:red", ms=14, label="recommendation")
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def metamodel_figure(validation, predictions, problem):
    """Predicted against actual values of each objective's selected metamodel on the held-out designs."""
    import matplotlib.pyplot as plt

    names = objective_names(problem)
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.8), squeeze=False)
    selected = validation[validation["selected"].astype(bool)].drop_duplicates("response").set_index("response")
    for ax, name in zip(axes[0], names):
        model = selected.loc[name, "model"] if name in selected.index else None
        p = predictions[(predictions["response"] == name) & (predictions["model"] == model)]
        for split, style in (("train", dict(color="0.7", ms=3)), ("test", dict(color="tab:blue", ms=5))):
            q = p[p["split"] == split]
            ax.plot(q["actual"], q["predicted"], "o", label=split, **style)
        if len(p):
            lo, hi = float(p[["actual", "predicted"]].min().min()), float(p[["actual", "predicted"]].max().max())
            ax.plot([lo, hi], [lo, hi], "k-", lw=0.8)
        ax.set_title(f"{name}: {model}", fontsize=10)
        ax.set_xlabel("full model")
        ax.set_ylabel("metamodel")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def tables(inputs, manifest, problem):
    """The report's tables as :class:`TableView`: timings, validation, Sobol, refine, verification."""
    names, objectives = list(problem.space.names), list(objective_names(problem))
    ver, hist = inputs["verification.csv"], inputs["refine_history.csv"]
    vt = inputs["validation.csv"][["response", "model", "split", "r2", "rmse", "fit_time_s", "n_train", "n_eval",
                                   "selected"]]
    st = inputs["sobol.csv"][["response", "variable", "first_order", "total", "total_low", "total_high",
                              "share_percent", "distinguishable"]]
    roles = ver[ver["role"] != "pareto"][["role", *names, *problem.derived_names,
                                          *(f"{o}_pred" for o in objectives), *objectives, "feasible"]]
    refine = hist[["round", "designs_added", "designs_simulated", *(f"rel_error_{o}" for o in objectives),
                   "hypervolume", "status"]] if len(hist) else None
    six = sig(6)
    return {
        "timings": table_view(timings_table(manifest), "Timings", {"wall time [s]": seconds}),
        "validation": table_view(vt, "Validation of the metamodel candidates (test: held-out designs; cv: "
                                     "cross-validation)", {"r2": sig(5), "fit_time_s": sig(3)}),
        "sobol": table_view(st, "Sobol indices on the final metamodels", {c: sig(3) for c in st.columns[2:7]}),
        "roles": table_view(roles, "The recommendation, the last proposal and the reference designs on the full "
                                   "model (*_pred: the final metamodels)", {c: six for c in roles.columns[1:]}),
        "refine": table_view(refine, "Refinement rounds (errors at the chosen point, predicted before it was "
                                     "simulated)") if refine is not None else None,
    }


def build_generic_report(inputs, manifest, problem, figure_dpi):
    """The report of any problem from the protocol alone (same inputs and outputs as
    :func:`pipeline.problems.isu.report.build_report`, the paper's ISU report)."""
    cfg = problem.config
    verified = verified_designs(inputs, problem)
    hv = fronts(inputs, problem, verified)
    images = {"pareto_front.png": figure_png(pareto_figure(inputs, problem, verified), figure_dpi),
              "metamodels.png": figure_png(metamodel_figure(inputs["validation.csv"], inputs["predictions.csv"],
                                                            problem), figure_dpi)}
    captions = {"pareto_front.png": "The predicted front, the verified front (every design the run simulated on the "
                                    "full model, non-dominated and feasible), the problem's known front when it has "
                                    "one, the baseline and the recommendation.",
                "metamodels.png": "Predicted against full-model values of the selected metamodels (blue: held-out "
                                  "designs; grey: training designs)."}
    figures = {name: {"name": name, "caption": captions[name],
                      "uri": "data:image/png;base64," + base64.b64encode(png).decode("ascii")}
               for name, png in images.items()}
    responses = inputs["responses.parquet"]
    opt = inputs["optimum.json"]
    context = {
        "title": f"Problem '{problem.name}': run '{cfg.run.name}'", "cfg": cfg, "problem": problem,
        "doc": (type(problem).__doc__ or "").strip().splitlines()[0] if type(problem).__doc__ else "",
        "tables": tables(inputs, manifest, problem), "figures": figures, "hv": hv,
        "digest": manifest.get("config_digest", cfg.digest()), "versions": manifest.get("versions", {}),
        "config_yaml": yaml.safe_dump(cfg.model_dump(mode="json"), sort_keys=False, default_flow_style=None),
        "n_samples": len(inputs["samples.parquet"]), "n_failed": int((responses["status"] != "ok").sum()),
        "n_feasible": int(responses["feasible"].astype(bool).sum()),
        "optimum": opt, "recommendation": opt.get("recommendation") or {},
        "objectives": list(objective_names(problem)), "limits": [lim.text() for lim in problem.limits],
    }
    documents = {}
    for name, html in (("report.md", False), ("report.html", True)):
        env = environment(html=html)
        documents[name] = env.get_template(f"report_generic.{name.split('.')[1]}.j2").render(context)
    documents["report.md"] = documents["report.md"].rstrip("\n") + "\n"
    frames = {"timings.csv": timings_table(manifest), "verified_front.csv": verified,
              "hypervolume.csv": pd.DataFrame([{k: v for k, v in hv.items() if k != "reference_point"}])}
    return {**images, **documents, **frames}
