"""The report of a run of a problem with its own figures and no paper to compare with (the terrain study).

The paper's report (:mod:`.report`) compares every number with the paper's
sinusoid study; a terrain run has none of those, so it gets this shorter
document: the run's timings, the metamodels' validation, the Pareto front and
its verification on the full model, the recommendation and the reference
designs, the Sobol indices, and the problem's own section: its figures
(``problem.report_figures(inputs)``: file name -> matplotlib Figure, with
captions in ``problem.report_captions``, optional) and its per-condition
values. Markdown and a self-contained HTML (figures as base64 PNG). It reads
and renders; it runs no model (the terrain problem's speed sweeps come from
the trajectories stage).
"""
from __future__ import annotations

import base64
import html

import numpy as np
import pandas as pd

from ....moo import verified_front
from ....moo.designs import design_columns, pipeline_designs
from ....problem import objective_names
from ....report.common import figure_png
from ..companion import display_table, missing_note

ROLE_ORDER = ("optimum", "proposal", "baseline", "paper_optimum")


def _cell(v):
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return "" if not np.isfinite(v) else f"{v:.5g}"
    return str(v).replace("|", "\\|").replace("\n", " ")


def markdown_table(df):
    """A DataFrame as a Markdown table (values to 5 significant digits)."""
    cols = [str(c) for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    lines += ["| " + " | ".join(_cell(v) for v in row) + " |" for row in df.itertuples(index=False)]
    return "\n".join(lines)


def html_table(df):
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(_cell(v))}</td>" for v in row) + "</tr>"
                   for row in df.itertuples(index=False))
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def pareto_figure(pareto, verification, verified, objectives, labels):
    """The predicted front, the verified front points, the verified front of every simulated design, the roles."""
    import matplotlib.pyplot as plt

    a, b = objectives
    fig, ax = plt.subplots(figsize=(7.5, 5.2))
    if len(verified):
        v = verified.sort_values(a)
        ax.step(v[a], v[b], where="post", color="0.35", lw=1.0, label=f"verified front ({len(v)} designs)")
    p = pareto.sort_values(f"{a}_pred")
    ax.plot(p[f"{a}_pred"], p[f"{b}_pred"], ".-", color="tab:blue", lw=0.7, ms=4,
            label=f"front, metamodels ({len(p)} points)")
    ver = verification[verification["role"] == "pareto"]
    if len(ver):
        ax.scatter(ver[a], ver[b], marker="x", color="tab:green", s=28, label=f"front verified, full model ({len(ver)})")
    marks = {"optimum": ("*", "tab:orange", 180), "proposal": ("P", "tab:brown", 110), "baseline": ("s", "0.4", 90),
             "paper_optimum": ("D", "tab:purple", 70)}
    for role, (m, c, s) in marks.items():
        r = verification[verification["role"] == role]
        if len(r) and np.all(np.isfinite(r[[a, b]].to_numpy(float))):
            r = r.iloc[0]
            ax.scatter([r[a]], [r[b]], marker=m, color=c, s=s, edgecolor="black", zorder=6,
                       label=f"{labels.get(role, role)}, full model ({r[a]:.3g}, {r[b]:.4g})")
    ax.set_xlabel(a)
    ax.set_ylabel(b)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5)
    ax.set_title("Pareto front: metamodels and full model")
    return fig


def metamodel_figure(validation, predictions, responses):
    """Predicted against actual of the selected metamodel per response, on the held-out designs."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(responses), figsize=(4.6 * len(responses), 4.2), squeeze=False)
    for ax, r in zip(axes[0], responses):
        sel = validation[(validation["response"] == r) & validation["selected"].astype(bool)]
        model = sel["model"].iloc[0] if len(sel) else "?"
        d = predictions[(predictions["response"] == r) & (predictions["model"] == model)]
        for split, c in (("train", "0.75"), ("test", "tab:blue")):
            s = d[d["split"] == split]
            ax.scatter(s["actual"], s["predicted"], s=8, color=c, label=split)
        lim = [np.nanmin(d[["actual", "predicted"]].to_numpy(float)), np.nanmax(d[["actual", "predicted"]].to_numpy(float))]
        ax.plot(lim, lim, "k-", lw=0.7)
        r2 = sel[sel["split"] == "test"]["r2"]
        ax.set_title(f"{r}: {model} (test R$^2$ {float(r2.iloc[0]) if len(r2) else float('nan'):.4f})", fontsize=10)
        ax.set_xlabel("full model")
        ax.set_ylabel("metamodel")
        ax.legend(fontsize=8)
    return fig


def _roles_table(ver, problem):
    names, objs = list(problem.space.names), list(objective_names(problem))
    extra = [c for c in getattr(problem, "verify_columns", ()) if c in ver]
    cols = ["role", *names, *problem.derived_names, *(f"{o}_pred" for o in objs), *objs,
            *(f"rel_error_{o}" for o in objs), *(f"improvement_{o}_percent" for o in objs), "feasible", "status", *extra]
    rows = ver[ver["role"].isin(ROLE_ORDER)].copy()
    rows["_order"] = rows["role"].map({r: i for i, r in enumerate(ROLE_ORDER)})
    return rows.sort_values("_order")[[c for c in cols if c in rows]].reset_index(drop=True)


def _conditions_table(ver, problem):
    """Per role the per-condition values of the responses table (the terrain's a_w, side force, stop)."""
    suffixes = problem.condition_suffixes() if hasattr(problem, "condition_suffixes") else []
    prefix = problem.condition_labels()[0][:-len(suffixes[0])] if suffixes else ""
    rows = []
    for role in ROLE_ORDER[:1] + ROLE_ORDER[2:]:
        r = ver[ver["role"] == role]
        if not len(r):
            continue
        r = r.iloc[0]
        for s in suffixes:
            rows.append({"role": role, "condition": s,
                         **{p.rstrip("_"): r.get(p + s) for p in (prefix, f"{prefix}stderr_", "side_", "stop_")
                            if p + s in ver}})
    return pd.DataFrame(rows)


def document(inputs, manifest, problem, images, captions):
    """The report's sections: list of (heading, [paragraph str | ("table", DataFrame) | ("figure", name)])."""
    cfg, ver = problem.config, inputs["verification.csv"]
    objs = list(objective_names(problem))
    optimum = inputs["optimum.json"]
    rec = optimum.get("recommendation") or {}
    opt = ver[ver["role"] == "optimum"].iloc[0]
    resp = inputs["responses.parquet"]
    timings = pd.DataFrame([{"stage": k, "wall time [s]": v} for k, v in (manifest.get("timings") or {}).items()])
    val = inputs["validation.csv"][["response", "model", "split", "r2", "rmse", "fit_time_s", "n_train", "n_eval",
                                    "selected"]]
    sob = inputs["sobol.csv"]
    sob = sob[[c for c in ("response", "variable", "first_order", "total", "total_low", "total_high", "share_percent",
                           "distinguishable") if c in sob]]
    design = ", ".join(f"{k} = {_cell(opt[k])}" for k in problem.space.names)
    errors = ", ".join(f"{o} {100 * float(opt[f'rel_error_{o}']):+.2f} %" for o in objs if f"rel_error_{o}" in opt)
    s = getattr(problem, "settings", None)
    conditions = (f"ISO 8608 class {s.road_class}, speeds {', '.join(f'{v:g}' for v in s.speeds)} m/s x "
                  f"temperatures {', '.join(f'{t:g}' for t in s.temperatures_C)} degC, roads of seeds "
                  f"{', '.join(map(str, s.seeds))}" if s is not None and hasattr(s, "road_class") else
                  f"{len(problem.condition_labels())} conditions")
    sections = [
        ("Run", [f"Problem `{problem.name}`, run `{cfg.run.name}`, config digest `{cfg.digest()}`. Conditions: "
                 f"{conditions}. {len(inputs['samples.parquet'])} sampled designs, "
                 f"{int((resp['status'] != 'ok').sum())} failed, {int(resp['feasible'].astype(bool).sum())} feasible.",
                 ("table", timings)]),
        ("Recommendation", [f"Selection `{optimum.get('selection', '?')}` on the verified front: {design}; on the "
                            f"full model " + ", ".join(f"{o} = {float(opt[o]):.6g}" for o in objs)
                            + f" (feasible: {bool(opt['feasible'])}); the metamodels' prediction of it: "
                            + ", ".join(f"{o} = {float(opt[f'{o}_pred']):.6g}" for o in objs if f"{o}_pred" in opt)
                            + (f" (errors {errors})" if errors else "") + "."
                            + (f" Chosen from {len(rec.get('decision_set') or [])} designs of its decision set."
                               if rec.get("decision_set") else ""),
                            ("table", _roles_table(ver, problem))]),
        ("Pareto front", [("figure", "pareto_front.png")]),
        ("Metamodels", [("table", val), ("figure", "metamodel.png")]),
        ("Sensitivity", [("table", sob)]),
    ]
    own = [("figure", name) for name in images if name not in ("pareto_front.png", "metamodel.png")]
    cond = _conditions_table(ver, problem)
    sections.append(("The problem's own figures and values", own + ([("table", cond)] if len(cond) else [])))
    companion = inputs.get("companion.csv")
    if companion is not None and len(companion):
        note = missing_note(problem, companion)
        sections.append(("Both studies: the terrain (this one) and the sinusoid (paper Section 4)", [
            "The designs of both studies on the full model in both: this terrain study, and the sinusoid study "
            "(f1 = mean + 3 sigma of the RMS body acceleration over nine sinusoids, its worst steady state; f2 the "
            "peak side force) with this config's study section or its defaults." + (f" {note}" if note else ""),
            ("table", display_table(companion))]))
    return sections


def render(title, sections, images, captions):
    md, body = [f"# {title}", ""], [f"<h1>{html.escape(title)}</h1>"]
    for heading, items in sections:
        md += [f"## {heading}", ""]
        body.append(f"<h2>{html.escape(heading)}</h2>")
        for item in items:
            if isinstance(item, str):
                md += [item, ""]
                body.append(f"<p>{html.escape(item)}</p>")
            elif item[0] == "table":
                md += [markdown_table(item[1]), ""]
                body.append(html_table(item[1]))
            elif item[0] == "figure" and item[1] in images:
                name, cap = item[1], captions.get(item[1], "")
                md += [f"![{name}]({name})", "", f"*{cap}*" if cap else "", ""]
                uri = "data:image/png;base64," + base64.b64encode(images[name]).decode("ascii")
                body.append(f'<figure><img src="{uri}" alt="{html.escape(name)}"><figcaption>{html.escape(cap)}'
                            "</figcaption></figure>")
    style = ("body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse;font-size:12px}"
             "td,th{border:1px solid #ccc;padding:2px 6px}img{max-width:100%}")
    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title><style>{style}"
            f"</style></head><body>{''.join(body)}</body></html>\n")
    return {"report.md": "\n".join(md).rstrip("\n") + "\n", "report.html": page}


def build_terrain_report(inputs, manifest, problem, figure_dpi):
    """The terrain study's report (see the module docstring): file name -> bytes | str | DataFrame, as
    :func:`pipeline.report.build_generic_report`."""
    ver, objs = inputs["verification.csv"], list(objective_names(problem))
    designs = pipeline_designs(inputs["responses.parquet"], ver, design_columns(problem), inputs.get("infill.parquet"))
    verified = designs.iloc[verified_front(designs, objs, problem.space.names)]
    labels = {**getattr(problem, "reference_labels", {}), "optimum": "recommendation", "proposal": "last proposal"}
    figures = {"pareto_front.png": pareto_figure(inputs["pareto.csv"], ver, verified, objs, labels),
               "metamodel.png": metamodel_figure(inputs["validation.csv"], inputs["predictions.csv"],
                                                 sorted(set(inputs["validation.csv"]["response"]), key=str)),
               **problem.report_figures(inputs)}
    images = {name: figure_png(fig, figure_dpi) for name, fig in figures.items()}
    captions = {"pareto_front.png": "The Pareto front predicted by the metamodels, its points verified on the full "
                                    "model, the verified front of every design the run simulated (the recommendation "
                                    "is chosen on it) and the reference designs on the full model.",
                "metamodel.png": "Predicted against actual values of the selected metamodels (blue: held-out test "
                                 "designs, grey: training designs).",
                **getattr(problem, "report_captions", {})}
    sections = document(inputs, manifest, problem, images, captions)
    docs = render(f"Robust design study: run '{problem.config.run.name}' ({problem.name})", sections, images, captions)
    return {**images, **docs, "roles.csv": _roles_table(ver, problem)}
