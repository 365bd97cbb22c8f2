"""Figures of the surrogate study: the paper's Figs. 13-15 and the Pareto front.

Every function returns a :class:`matplotlib.figure.Figure` built without
pyplot's global state (so nothing needs closing and no display is touched);
the report stage saves it as PNG. Figure numbers are the paper's. Where the
paper reports a number (:mod:`pipeline.problems.isu.paper`), the figure shows it next to
ours. The baseline's figures (7-12) are in :mod:`.model_figures`.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .. import paper
from ....model.parameters import DESIGN_VARIABLES
from .tables import OBJECTIVES, objective, role

VARIABLE_LABELS = {"L1": "L1 [m]", "L3": "L3 [m]", "Dz": "Dz [mm]", "Dd": "Dd [mm]", "n": "n [-]", "L2": "L2 [m]"}
VARIABLE_SCALE = {"L1": 1.0, "L3": 1.0, "Dz": 1e3, "Dd": 1e3, "n": 1.0, "L2": 1.0}  # to the label's unit


# ---------------------------------------------------------------------------
# Figures of the surrogate study (Figs. 13-15, Pareto front).

def fig13_sobol(sobol):
    """Sobol shares (ours vs the paper's) and the indices with their confidence intervals."""
    variables = list(DESIGN_VARIABLES)
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    x = np.arange(len(variables))
    for col, resp in enumerate(paper.SOBOL_SHARES):
        d = sobol[sobol["response"] == resp].set_index("variable").reindex(variables)
        ax = axes[0, col]
        ours = d["share_percent"].to_numpy(float)
        theirs = np.array([paper.SOBOL_SHARES[resp][v] for v in variables])
        # Interval of the share: the total index's CI over the same sum of point estimates (the
        # sum's own uncertainty is left out).
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = ours / d["total"].to_numpy(float)
        s_err = np.nan_to_num(np.vstack([np.clip(d["total"] - d["total_low"], 0, None) * scale,
                                         np.clip(d["total_high"] - d["total"], 0, None) * scale]))
        ax.bar(x - 0.2, ours, 0.4, color="tab:blue", label="ours (error bar: CI of $S_{Ti}$, scaled)")
        ax.errorbar(x - 0.2, ours, yerr=s_err, fmt="none", ecolor="black", capsize=3, lw=1)
        b2 = ax.bar(x + 0.2, theirs, 0.4, color="0.7", label=f"paper ({paper.SOBOL_SOURCE})")
        for xi, v, top in zip(x - 0.2, ours, np.nan_to_num(ours) + s_err[1]):
            ax.annotate(fmt_share(v), (xi, top), xytext=(0, 2), textcoords="offset points", ha="center",
                        va="bottom", fontsize=8)
        ax.bar_label(b2, fmt="%.1f", fontsize=8)
        ax.set_ylabel("share of sensitivity [%]")
        ax.set_title(f"{resp}: shares", fontsize=10)
        ax.set_ylim(0, max(np.nanmax(np.nan_to_num(ours) + s_err[1]), theirs.max()) * 1.2)
        ax.legend(fontsize=8.5)
        ax.grid(axis="y", alpha=0.3)

        ax = axes[1, col]
        for off, key, color, label in ((-0.2, "first", "tab:green", "first order $S_i$"),
                                       (0.2, "total", "tab:purple", "total $S_{Ti}$")):
            val = d["first_order" if key == "first" else "total"].to_numpy(float)
            lo, hi = d[f"{key}_low"].to_numpy(float), d[f"{key}_high"].to_numpy(float)
            err = np.vstack([np.clip(val - lo, 0, None), np.clip(hi - val, 0, None)])
            ax.bar(x + off, val, 0.4, color=color, alpha=0.8, label=label)
            ax.errorbar(x + off, val, yerr=np.nan_to_num(err), fmt="none", ecolor="black", capsize=3, lw=1)
        weak = [i for i, v in enumerate(variables) if not bool(d.loc[v, "distinguishable"])]
        if weak:
            ax.scatter(x[weak], np.full(len(weak), 0.0), marker="x", s=60, color="tab:red", zorder=5,
                       label="not distinguishable from 0")
        ax.axhline(0.0, color="0.4", lw=0.6)
        ax.set_ylabel("Sobol index [-] (error bar: CI)")
        ax.set_title(f"{resp}: indices on the metamodel", fontsize=10)
        ax.legend(fontsize=8.5)
        ax.grid(axis="y", alpha=0.3)
        ax.set_xticks(x, variables)
        ax.set_xlabel("design variable")
    fig.suptitle("Fig. 13: Sobol sensitivity of f1 (acceleration robustness) and f2 (peak side force)\n"
                 f"paper: {paper.shares_text()}")
    return fig


def fmt_share(v):
    """A share in percent for a bar label."""
    return "n/a" if not np.isfinite(v) else f"{v:.1f}"


def selected_models(validation):
    """Selected metamodel name per response (from the validation table)."""
    sel = validation[validation["selected"].astype(bool)]
    return sel.groupby("response")["model"].first().to_dict()


def fig14_metamodel(validation, predictions):
    """Predicted vs actual objective values of the selected metamodel on the test points."""
    chosen = selected_models(validation)
    fig = Figure(figsize=(11, 4.8), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, resp in zip(axes, (o.name for o in OBJECTIVES)):
        model = chosen.get(resp)
        p = predictions[(predictions["response"] == resp) & (predictions["model"] == model)]
        v = validation[(validation["response"] == resp) & (validation["model"] == model)
                       & (validation["split"] == "test")]
        train, test = p[p["split"] == "train"], p[p["split"] == "test"]
        r2 = float(v["r2"].iloc[0]) if len(v) else np.nan
        rmse = float(v["rmse"].iloc[0]) if len(v) else np.nan
        ax.scatter(train["actual"], train["predicted"], s=10, color="0.75", label=f"train ({len(train)})")
        ax.scatter(test["actual"], test["predicted"], s=26, color="tab:blue", edgecolor="black", lw=0.4,
                   label=f"test ({len(test)}): $R^2$ = {r2:.4f}, RMSE = {rmse:.4g}")
        both = np.concatenate([p["actual"].to_numpy(float), p["predicted"].to_numpy(float)])
        both = both[np.isfinite(both)]
        if len(both):
            lo, hi = both.min(), both.max()
            pad = 0.05 * (hi - lo or 1.0)
            ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color="black", lw=0.9, ls="--", label="y = x")
        ax.set_xlabel(f"actual (full model) {objective(resp).tex}")
        ax.set_ylabel("predicted (metamodel)")
        ax.set_title(f"{resp}: {model} (paper: {paper.METAMODEL_NAME}, $R^2$ = {paper.R2[resp].value})", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=8.5)
    fig.suptitle("Fig. 14: metamodel predicted vs actual on the held-out test points")
    return fig


def fig15_improvement(verification):
    """Baseline vs optimum objectives (full model, log axis) with the improvement in percent."""
    base, opt = role(verification, "baseline"), role(verification, "optimum")
    names = tuple(paper.IMPROVEMENT)  # the paper's two objectives
    fig = Figure(figsize=(8, 5), layout="constrained")
    ax = fig.subplots()
    x = np.arange(len(names))
    bv = np.array([base[r] for r in names], dtype=float)
    ov = np.array([opt[r] for r in names], dtype=float)
    b1 = ax.bar(x - 0.18, bv, 0.36, color="0.6", label="baseline (full model)")
    b2 = ax.bar(x + 0.18, ov, 0.36, color="tab:blue", label="optimum (full model)")
    ax.bar_label(b1, labels=[f"{v:.4g}" for v in bv], fontsize=9)
    ax.bar_label(b2, labels=[f"{v:.4g}" for v in ov], fontsize=9)
    ax.set_yscale("log")
    units = ", ".join(f"{r} [{objective(r).unit.replace('^2', '$^2$')}]" for r in names)
    ax.set_ylabel(f"objective value ({units}), log scale")
    ax.set_xticks(x, [objective(r).tex for r in names])
    ax.set_xlim(-0.6, len(names) - 0.4)
    positive = np.concatenate([bv, ov])
    positive = positive[np.isfinite(positive) & (positive > 0)]
    if len(positive):
        ax.set_ylim(positive.min() / 3, positive.max() * 6)
    ax2 = ax.twinx()
    # The verify stage's improvement is positive for better; the paper writes a reduction as negative.
    imp = -np.array([opt[f"improvement_{r}_percent"] for r in names], dtype=float)
    theirs = np.array([paper.IMPROVEMENT[r].value for r in names])
    theirs_text = " / ".join(f"{v:g}" for v in theirs)
    ax2.plot(x - 0.06, imp, "o", color="tab:red", ms=9, label="change, ours")
    ax2.plot(x + 0.06, theirs, "D", mfc="none", mec="black", ms=9, label=f"change, paper ({theirs_text} %)")
    for xi, v in zip(x, imp):
        if np.isfinite(v):
            ax2.annotate(f"{v:+.1f} %", (xi - 0.06, v), xytext=(-9, 0), textcoords="offset points", va="center",
                         ha="right", color="tab:red", fontsize=10, fontweight="bold")
    for xi, v in zip(x, theirs):
        ax2.annotate(f"{v:+.1f} % (paper)", (xi + 0.06, v), xytext=(9, 0), textcoords="offset points",
                     va="center", fontsize=9)
    ax2.axhline(0.0, color="tab:red", lw=0.6, ls=":")
    vals = np.concatenate([imp[np.isfinite(imp)], theirs, [0.0]])
    span = vals.max() - vals.min() or 1.0
    ax2.set_ylim(vals.min() - 0.15 * span, vals.max() + 0.25 * span)
    ax2.set_ylabel("change (optimum - baseline) / baseline [%]", color="tab:red")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=8.5)
    changes = ", ".join(f"{r} {paper.IMPROVEMENT[r].value:g} %" for r in names)
    ax.set_title(f"Fig. 15: baseline vs optimum on the full model (paper: {changes})", fontsize=10.5)
    return fig


def pareto_front(pareto, verification, optimum, verified=None):
    """The predicted Pareto front, its verification on the full model, the verified front the recommendation is
    chosen on (``verified``: its designs' f1, f2) and its decision set, the baseline, the metamodels' last
    proposal and the recommendation. The axes hold the fronts and the baseline; a reference beyond them
    (the paper's optimum) is named in the legend with its values."""
    fig = Figure(figsize=(8, 5.5), layout="constrained")
    ax = fig.subplots()
    if verified is not None and len(verified):
        v = verified.sort_values("f1")
        ax.step(v["f1"], v["f2"], where="post", color="0.35", lw=1.0, zorder=3,
                label=f"verified front, full model ({len(v)} designs of every one simulated)")
    close = (optimum.get("recommendation") or {}).get("decision_set") or []
    if len(close) > 1:
        ax.scatter([d["f1"] for d in close], [d["f2"] for d in close], s=70, facecolor="none", edgecolor="black",
                   lw=1.0, zorder=6, label=f"decision set ({len(close)} designs within "
                                           f"{optimum['recommendation']['decision_share']:.0%} of the recommendation)")
    p = pareto.sort_values("f1_pred")
    feas = p["feasible_pred"].astype(bool)
    ax.plot(p["f1_pred"], p["f2_pred"], color="tab:blue", lw=0.8, alpha=0.6)
    ax.scatter(p.loc[feas, "f1_pred"], p.loc[feas, "f2_pred"], s=22, color="tab:blue",
               label=f"front, metamodel ({len(p)} points)")
    if (~feas).any():
        ax.scatter(p.loc[~feas, "f1_pred"], p.loc[~feas, "f2_pred"], s=22, facecolor="none", edgecolor="tab:blue",
                   label="front, metamodel, predicted infeasible")
    ver = verification[verification["role"] == "pareto"]
    if len(ver):
        ok = ver["feasible"].astype(bool)
        ax.scatter(ver.loc[ok, "f1"], ver.loc[ok, "f2"], s=30, marker="x", color="tab:green",
                   label=f"front verified, full model, feasible ({int(ok.sum())})")
        if (~ok).any():
            ax.scatter(ver.loc[~ok, "f1"], ver.loc[~ok, "f2"], s=30, marker="x", color="tab:red",
                       label=f"front verified, full model, infeasible ({int((~ok).sum())})")
    base, opt, pap = (role(verification, r) for r in ("baseline", "optimum", "paper_optimum"))
    if base is not None:
        ax.scatter([base["f1"]], [base["f2"]], s=110, marker="s", color="0.4", edgecolor="black", zorder=5,
                   label=f"baseline, full model ({base['f1']:.3g}, {base['f2']:.4g} N)")
    proposal = optimum.get("proposal") or optimum
    ax.scatter([proposal["f1_pred"]], [proposal["f2_pred"]], s=120, marker="P", facecolor="none",
               edgecolor="tab:brown", lw=1.2, zorder=6, label="the metamodels' last proposal, predicted")
    prop = role(verification, "proposal") if (verification["role"] == "proposal").any() else None
    if prop is not None:
        ax.scatter([prop["f1"]], [prop["f2"]], s=120, marker="P", color="tab:brown", edgecolor="black", zorder=6,
                   label=f"the proposal, full model ({prop['f1']:.3g}, {prop['f2']:.4g} N)")
    if opt is not None:
        ax.scatter([opt["f1"]], [opt["f2"]], s=180, marker="*", color="tab:orange", edgecolor="black", zorder=7,
                   label=f"recommendation, full model ({opt['f1']:.3g}, {opt['f2']:.4g} N)")
    if pap is not None and np.isfinite(pap["f1"]):
        ax.scatter([pap["f1"]], [pap["f2"]], s=80, marker="D", color="tab:purple", edgecolor="black", zorder=5,
                   label=f"paper's optimum on our model ({pap['f1']:.3g}, {pap['f2']:.4g} N)")
    F = np.vstack([p[["f1_pred", "f2_pred"]].to_numpy(float)]
                  + ([verified[["f1", "f2"]].to_numpy(float)] if verified is not None and len(verified) else [])
                  + ([[base["f1"], base["f2"]]] if base is not None else []))
    F = F[np.all(np.isfinite(F), axis=1)]
    if len(F):
        lo, hi = F.min(axis=0), F.max(axis=0)
        pad = 0.05 * np.where(hi > lo, hi - lo, 1.0)
        ax.set_xlim(lo[0] - pad[0], hi[0] + pad[0])
        ax.set_ylim(lo[1] - pad[1], hi[1] + pad[1])
    ax.set_xlabel(objective("f1").tex)
    ax.set_ylabel(objective("f2").tex)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5, loc="best")
    ax.set_title(f"Pareto front of f1 and f2 (selection: {optimum.get('selection', '?')})", fontsize=11)
    return fig


def pareto_designs(pareto, optimum, lower, upper, L2_limits):
    """The design variables (and the derived L2) along the Pareto front, against f1_pred."""
    names = [*DESIGN_VARIABLES, "L2"]
    fig = Figure(figsize=(11, 6), layout="constrained")
    axes = fig.subplots(2, 3, sharex=True).ravel()
    p = pareto.sort_values("f1_pred")
    design = dict(optimum["design"], L2=optimum["L2"])
    for ax, name in zip(axes, names):
        s = VARIABLE_SCALE[name]
        ax.plot(p["f1_pred"], p[name] * s, "o-", ms=3.5, lw=0.8, color="tab:blue")
        ax.axhline(design[name] * s, color="tab:orange", lw=1.2, ls="--", label="recommendation")
        if name in DESIGN_VARIABLES:
            j = DESIGN_VARIABLES.index(name)
            for b in (lower[j], upper[j]):
                ax.axhline(b * s, color="0.5", lw=0.8, ls=":")
            pad = 0.05 * (upper[j] - lower[j]) * s
            ax.set_ylim(lower[j] * s - pad, upper[j] * s + pad)
        else:  # the crank length's installation limits (a constraint, not a bound)
            for b in L2_limits:
                ax.axhline(b, color="tab:red", lw=0.8, ls=":")
        if name == "n":
            ax.yaxis.get_major_locator().set_params(integer=True)
        ax.set_ylabel(VARIABLE_LABELS[name])
        ax.grid(alpha=0.3)
    for ax in axes[3:]:
        ax.set_xlabel(r"predicted $f_1$ [m/s$^2$]")
    axes[0].legend(fontsize=8)
    fig.suptitle("Design variables along the Pareto front (dotted: bounds of the design space; red: L2 limits)")
    return fig
