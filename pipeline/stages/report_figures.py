"""Figures of the report stage: the paper's Figs. 7-15 and the Pareto front.

Every function returns a :class:`matplotlib.figure.Figure` built without
pyplot's global state (so nothing needs closing and no display is touched);
the runner saves it as PNG. Figure numbers are the paper's. Where the paper
reports a number, the figure shows it next to ours.

The model figures (7, 8, 10, 11, 12) take precomputed curves and trajectories
(see :func:`model_runs`), so the report runs each trajectory once.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..model.characteristics import static_curves
from ..model.parameters import BASELINE_DESIGN, DESIGN_VARIABLES
from ..model.ride import steady_trajectory

# Paper values shown in the figures (MODEL.md section 8).
PAPER_RMS_3HZ = {20.0: 36.981, 120.0: 38.856}  # Fig. 12 [m/s^2]
PAPER_PEAK_ACC = 76.0  # Fig. 12, "approximately 76" [m/s^2]
PAPER_PEAK_SIDE_FORCE = 40e3  # Fig. 11, "approached 40 kN" [N]
PAPER_SHARES = {  # Fig. 13, sensitivity shares [%] for f1 / f2
    "f1": {"L1": 31.8, "Dz": 25.8, "n": 21.2, "Dd": 10.7, "L3": 10.4},
    "f2": {"L1": 43.1, "Dz": 13.9, "n": 11.7, "Dd": 1.3, "L3": 30.0},
}
PAPER_IMPROVEMENT = {"f1": -53.3, "f2": -81.4}  # Fig. 15 [%]
PAPER_R2 = {"f1": 0.9429, "f2": 0.9998}  # Fig. 14 (RBF)

FIG_TEMPERATURES_C = (20.0, 120.0)  # the two temperatures of the paper's Figs. 7, 8, 11, 12
FIG_FREQUENCY_HZ = 3.0  # Fig. 12's road frequency
TEMP_COLORS = {20.0: "tab:blue", 120.0: "tab:red"}
EOS_STYLE = {  # label, colour, line style of each equation of state in Fig. 7
    "ideal_isothermal": ("ideal gas, isothermal (K = 1.0)", "tab:gray", "--"),
    "ideal_adiabatic": ("ideal gas, adiabatic (K = 1.4)", "tab:orange", "-."),
    "bb": ("Beattie-Bridgeman (paper)", "tab:blue", "-"),
    "reference": ("reference EOS, Span 2000 (ours)", "black", ":"),
}
OBJECTIVE_LABELS = {"f1": r"$f_1 = \mu_{RMS} + 3\sigma_{RMS}$ [m/s$^2$]", "f2": r"$f_2 = \max|F_{cs}|$ [N]"}
VARIABLE_LABELS = {"L1": "L1 [m]", "L3": "L3 [m]", "Dz": "Dz [mm]", "Dd": "Dd [mm]", "n": "n [-]", "L2": "L2 [m]"}
VARIABLE_SCALE = {"L1": 1.0, "L3": 1.0, "Dz": 1e3, "Dd": 1e3, "n": 1.0, "L2": 1.0}  # to the label's unit
KN = 1e-3  # N -> kN
MPA = 1e-6  # Pa -> MPa


def _temp_label(T):
    return f"{T:g} °C"


def model_runs(cfg, ctx):
    """Static curves and steady-state trajectories of the baseline for Figs. 7-12.

    Returns
    -------
    dict
        ``curves[T]`` (static_curves), ``sweep[T]`` (steady_trajectory at the
        report's trajectory amplitude and frequency, Figs. 10-11) and
        ``study[T]`` (at the study amplitude and 3 Hz, Fig. 12), for T in
        :data:`FIG_TEMPERATURES_C`.
    """
    rep = cfg.report
    runs = {"curves": {}, "sweep": {}, "study": {},
            "sweep_amplitude": rep.trajectory_amplitude_m, "sweep_frequency": rep.trajectory_frequency_Hz,
            "study_amplitude": cfg.study.amplitude_m, "study_frequency": FIG_FREQUENCY_HZ}
    for T in FIG_TEMPERATURES_C:
        runs["curves"][T] = static_curves(BASELINE_DESIGN, T, ctx.params, eos=ctx.eos)
        runs["sweep"][T] = steady_trajectory(BASELINE_DESIGN, T, rep.trajectory_frequency_Hz,
                                             rep.trajectory_amplitude_m, ctx.params, ctx.eos, ctx.ride)
        runs["study"][T] = steady_trajectory(BASELINE_DESIGN, T, FIG_FREQUENCY_HZ, cfg.study.amplitude_m,
                                             ctx.params, ctx.eos, ctx.ride)
    return runs


def _failed(ax, run):
    ax.text(0.5, 0.5, f"simulation failed:\n{run['message']}", transform=ax.transAxes, ha="center", va="center",
            wrap=True, color="tab:red")


def _travel_limits(ax, params):
    """Dotted vertical lines at full rebound and full jounce (one legend entry)."""
    ax.axvline(params.L_RE, color="0.55", lw=0.9, ls=":",
               label=f"travel limits ({params.L_RE:g} / +{params.L_JA:g} m)")
    ax.axvline(params.L_JA, color="0.55", lw=0.9, ls=":")


# ---------------------------------------------------------------------------
# Model figures (Figs. 7, 8, 10, 11, 12).

def fig07_gas_pressure(runs, params):
    """Gas pressure vs wheel travel for the four equations of state, at 20 and 120 degC."""
    fig = Figure(figsize=(11, 4.3), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, T in zip(axes, FIG_TEMPERATURES_C):
        c = runs["curves"][T]
        for eos, (label, color, ls) in EOS_STYLE.items():
            ax.plot(c["w"], c["gas_pressure"][eos] * MPA, color=color, ls=ls, lw=1.6, label=label)
        j = np.argmin(np.abs(c["w"] - params.L_JA))
        bb, ref = c["gas_pressure"]["bb"][j], c["gas_pressure"]["reference"][j]
        _travel_limits(ax, params)
        ax.set_title(f"T = {_temp_label(T)}: at full jounce Beattie-Bridgeman is {100 * (bb - ref) / ref:+.1f} % "
                     "off the reference", fontsize=10)
        ax.set_xlabel("wheel travel w from static [m] (jounce +)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("gas pressure [MPa]")
    axes[0].legend(loc="upper left", fontsize=8.5)
    fig.suptitle("Fig. 7: gas-chamber pressure vs wheel travel by equation of state (baseline design)")
    return fig


def fig08_wheel_force(runs, params):
    """Static wheel spring force vs wheel travel at 20 and 120 degC."""
    fig = Figure(figsize=(7.5, 4.6), layout="constrained")
    ax = fig.subplots()
    for T in FIG_TEMPERATURES_C:
        c = runs["curves"][T]
        ax.plot(c["w"], c["wheel_force"] * KN, color=TEMP_COLORS[T], lw=1.8, label=f"T = {_temp_label(T)}")
    ax.axhline(params.N * KN, color="0.3", lw=0.8, ls="--", label=f"static load N = {params.N * KN:.1f} kN")
    hot, cold = runs["curves"][FIG_TEMPERATURES_C[1]], runs["curves"][FIG_TEMPERATURES_C[0]]
    j = np.argmin(np.abs(cold["w"] - params.L_JA))
    ax.annotate(f"at full jounce {_temp_label(FIG_TEMPERATURES_C[1])} is "
                f"{100 * (hot['wheel_force'][j] / cold['wheel_force'][j] - 1):+.1f} % vs "
                f"{_temp_label(FIG_TEMPERATURES_C[0])} (paper: steeper at 120 °C)\ncharge rule: '{params.charge}'",
                (0.03, 0.55), xycoords="axes fraction", fontsize=9)
    _travel_limits(ax, params)
    ax.set_xlabel("wheel travel w from static [m] (jounce +)")
    ax.set_ylabel("static wheel spring force $F_{wk}$ [kN]")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left")
    ax.set_title("Fig. 8: static wheel force vs travel, Beattie-Bridgeman gas (baseline)", fontsize=11)
    return fig


def stop_note(run, params):
    """'rides the jounce stop by 33 mm' or 'stays inside its travel' for a ride result."""
    pen = run.get("stop_penetration") or 0.0
    if not pen > 0:
        return "stays inside its travel"
    stops = [name for name, hit in (("jounce", run["travel_max"] > params.L_JA),
                                    ("rebound", run["travel_min"] < params.L_RE)) if hit]
    return f"rides the {' and '.join(stops)} stop{'s' if len(stops) > 1 else ''} by up to {pen * 1e3:.0f} mm"


def fig10_damping_force(runs, params):
    """Damping force at the piston and at the wheel vs wheel travel along the sinusoid (20 degC)."""
    T = FIG_TEMPERATURES_C[0]
    run = runs["sweep"][T]
    fig = Figure(figsize=(7.5, 4.8), layout="constrained")
    ax = fig.subplots()
    if run["history"] is None:
        _failed(ax, run)
    else:
        h = run["history"]
        F_c = h["damper_force"]
        F_wc = F_c * h["motion_ratio"]
        ax.plot(h["w"], F_c * KN, color="tab:blue", lw=1.4,
                label=f"$F_c$ at the piston (peak {np.max(np.abs(F_c)) * KN:.1f} kN)")
        ax.plot(h["w"], F_wc * KN, color="tab:orange", lw=1.4,
                label=f"$F_{{wc}} = F_c G$ at the wheel (peak {np.max(np.abs(F_wc)) * KN:.1f} kN)")
        ax.annotate("compression (check valve open): $F_c$ > 0\nrebound (orifices only): $F_c$ < 0\n"
                    f"baseline {stop_note(run, params)}", (0.02, 0.03), xycoords="axes fraction", fontsize=8.5)
    ax.axhline(0.0, color="0.5", lw=0.6)
    _travel_limits(ax, params)
    ax.legend(loc="upper left", fontsize=9)
    ax.set_xlabel("wheel travel w from static [m] (jounce +)")
    ax.set_ylabel("damping force [kN]")
    ax.grid(alpha=0.3)
    ax.set_title(f"Fig. 10: damping force vs travel, sinusoid {runs['sweep_amplitude']:g} m, "
                 f"{runs['sweep_frequency']:g} Hz, {_temp_label(T)} (baseline)", fontsize=10.5)
    return fig


def fig11_side_force(runs, params):
    """Side force on the cylinder wall vs wheel travel along the sinusoid at 20 and 120 degC."""
    fig = Figure(figsize=(7.5, 4.8), layout="constrained")
    ax = fig.subplots()
    for T, lw, ls in zip(FIG_TEMPERATURES_C, (2.4, 1.1), ("-", "--")):
        run = runs["sweep"][T]
        if run["history"] is None:
            ax.plot([], [], color=TEMP_COLORS[T], label=f"T = {_temp_label(T)}: failed ({run['message']})")
            continue
        h = run["history"]
        ax.plot(h["w"], h["side_force"] * KN, color=TEMP_COLORS[T], lw=lw, ls=ls,
                label=f"T = {_temp_label(T)}: peak |$F_{{cs}}$| {run['max_side_force'] * KN:.1f} kN, "
                      f"{stop_note(run, params)}")
    for sign in (1, -1):
        ax.axhline(sign * PAPER_PEAK_SIDE_FORCE * KN, color="0.3", ls="-.", lw=0.9,
                   label="paper: peak approaching 40 kN" if sign == 1 else None)
    ax.axhline(0.0, color="0.5", lw=0.6)
    _travel_limits(ax, params)
    ax.set_xlabel("wheel travel w from static [m] (jounce +)")
    ax.set_ylabel("side force $F_{cs}$ [kN]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower center", fontsize=8.5)
    ymax = max(abs(v) for v in ax.get_ylim())
    ax.set_ylim(-1.55 * ymax, 1.1 * ymax)
    ax.set_title(f"Fig. 11: side force vs travel, sinusoid {runs['sweep_amplitude']:g} m, "
                 f"{runs['sweep_frequency']:g} Hz (baseline)", fontsize=11)
    return fig


def fig12_acceleration(runs):
    """Body acceleration vs time with its RMS at 20 and 120 degC (study amplitude, 3 Hz)."""
    fig = Figure(figsize=(11, 4.3), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    for ax, T in zip(axes, FIG_TEMPERATURES_C):
        run = runs["study"][T]
        if run["history"] is None:
            _failed(ax, run)
        else:
            h = run["history"]
            ax.plot(h["t"], h["acc"], color=TEMP_COLORS[T], lw=1.2,
                    label=f"acceleration (peak {run['peak_acceleration']:.2f} m/s$^2$)")
            ax.axhline(run["rms_acceleration"], color="black", lw=1.5,
                       label=f"RMS = {run['rms_acceleration']:.3f} m/s$^2$")
            ax.axhline(-run["rms_acceleration"], color="black", lw=0.8, ls=":")
            lo, hi = np.min(h["acc"]), np.max(h["acc"])
            ax.set_ylim(lo - 0.05 * (hi - lo), hi + 0.4 * (hi - lo))
        ax.set_title(f"T = {_temp_label(T)} (paper: RMS {PAPER_RMS_3HZ[T]:.3f}, peak ≈ {PAPER_PEAK_ACC:.0f} m/s$^2$)",
                     fontsize=10)
        ax.set_xlabel("time t in the steady-state window [s]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8.5, ncols=2)
    axes[0].set_ylabel("body acceleration $\\ddot{x}_s$ [m/s$^2$]")
    fig.suptitle(f"Fig. 12: body acceleration and its RMS, baseline, sinusoid {runs['study_amplitude']:g} m, "
                 f"{runs['study_frequency']:g} Hz")
    return fig


# ---------------------------------------------------------------------------
# Figures of the surrogate study (Figs. 13-15, Pareto front).

def fig13_sobol(sobol):
    """Sobol shares (ours vs the paper's) and the indices with their confidence intervals."""
    variables = list(DESIGN_VARIABLES)
    fig = Figure(figsize=(11, 7.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    x = np.arange(len(variables))
    for col, resp in enumerate(("f1", "f2")):
        d = sobol[sobol["response"] == resp].set_index("variable").reindex(variables)
        ax = axes[0, col]
        ours = d["share_percent"].to_numpy(float)
        paper = np.array([PAPER_SHARES[resp][v] for v in variables])
        # Interval of the share: the total index's CI over the same sum of point estimates (the
        # sum's own uncertainty is left out).
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = ours / d["total"].to_numpy(float)
        s_err = np.nan_to_num(np.vstack([np.clip(d["total"] - d["total_low"], 0, None) * scale,
                                         np.clip(d["total_high"] - d["total"], 0, None) * scale]))
        ax.bar(x - 0.2, ours, 0.4, color="tab:blue", label="ours (error bar: CI of $S_{Ti}$, scaled)")
        ax.errorbar(x - 0.2, ours, yerr=s_err, fmt="none", ecolor="black", capsize=3, lw=1)
        b2 = ax.bar(x + 0.2, paper, 0.4, color="0.7", label="paper (Fig. 13)")
        for xi, v, top in zip(x - 0.2, ours, np.nan_to_num(ours) + s_err[1]):
            ax.annotate(fmt_share(v), (xi, top), xytext=(0, 2), textcoords="offset points", ha="center",
                        va="bottom", fontsize=8)
        ax.bar_label(b2, fmt="%.1f", fontsize=8)
        ax.set_ylabel("share of sensitivity [%]")
        ax.set_title(f"{resp}: shares", fontsize=10)
        ax.set_ylim(0, max(np.nanmax(np.nan_to_num(ours) + s_err[1]), paper.max()) * 1.2)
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
                 "paper: L1 31.8/43.1, Dz 25.8/13.9, n 21.2/11.7, Dd 10.7/1.3, L3 10.4/30.0 %")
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
    for ax, resp in zip(axes, ("f1", "f2")):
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
        ax.set_xlabel(f"actual (full model) {OBJECTIVE_LABELS[resp]}")
        ax.set_ylabel("predicted (metamodel)")
        ax.set_title(f"{resp}: {model} (paper: RBF, $R^2$ = {PAPER_R2[resp]})", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=8.5)
    fig.suptitle("Fig. 14: metamodel predicted vs actual on the held-out test points")
    return fig


def _role(verification, role):
    r = verification[verification["role"] == role]
    return r.iloc[0] if len(r) else None


def fig15_improvement(verification):
    """Baseline vs optimum objectives (full model, log axis) with the improvement in percent."""
    base, opt = _role(verification, "baseline"), _role(verification, "optimum")
    fig = Figure(figsize=(8, 5), layout="constrained")
    ax = fig.subplots()
    x = np.arange(2)
    bv = np.array([base["f1"], base["f2"]], dtype=float)
    ov = np.array([opt["f1"], opt["f2"]], dtype=float)
    b1 = ax.bar(x - 0.18, bv, 0.36, color="0.6", label="baseline (full model)")
    b2 = ax.bar(x + 0.18, ov, 0.36, color="tab:blue", label="optimum (full model)")
    ax.bar_label(b1, labels=[f"{v:.4g}" for v in bv], fontsize=9)
    ax.bar_label(b2, labels=[f"{v:.4g}" for v in ov], fontsize=9)
    ax.set_yscale("log")
    ax.set_ylabel("objective value (f1 [m/s$^2$], f2 [N]), log scale")
    ax.set_xticks(x, [r"$f_1 = \mu_{RMS} + 3\sigma_{RMS}$", r"$f_2 = \max|F_{cs}|$"])
    ax.set_xlim(-0.6, 1.6)
    finite = np.concatenate([bv, ov])
    finite = finite[np.isfinite(finite) & (finite > 0)]
    if len(finite):
        ax.set_ylim(finite.min() / 3, finite.max() * 6)
    ax2 = ax.twinx()
    # The verify stage's improvement is positive for better; the paper writes a reduction as negative.
    imp = -np.array([opt["improvement_f1_percent"], opt["improvement_f2_percent"]], dtype=float)
    paper = np.array([PAPER_IMPROVEMENT["f1"], PAPER_IMPROVEMENT["f2"]])
    ax2.plot(x - 0.06, imp, "o", color="tab:red", ms=9, label="change, ours")
    ax2.plot(x + 0.06, paper, "D", mfc="none", mec="black", ms=9, label="change, paper (-53.3 / -81.4 %)")
    for xi, v in zip(x, imp):
        if np.isfinite(v):
            ax2.annotate(f"{v:+.1f} %", (xi - 0.06, v), xytext=(-9, 0), textcoords="offset points", va="center",
                         ha="right", color="tab:red", fontsize=10, fontweight="bold")
    for xi, v in zip(x, paper):
        ax2.annotate(f"{v:+.1f} % (paper)", (xi + 0.06, v), xytext=(9, 0), textcoords="offset points",
                     va="center", fontsize=9)
    ax2.axhline(0.0, color="tab:red", lw=0.6, ls=":")
    vals = np.concatenate([imp[np.isfinite(imp)], paper, [0.0]])
    span = vals.max() - vals.min() or 1.0
    ax2.set_ylim(vals.min() - 0.15 * span, vals.max() + 0.25 * span)
    ax2.set_ylabel("change (optimum - baseline) / baseline [%]", color="tab:red")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=8.5)
    ax.set_title("Fig. 15: baseline vs optimum on the full model (paper: f1 -53.3 %, f2 -81.4 %)", fontsize=10.5)
    return fig


def pareto_front(pareto, verification, optimum):
    """The predicted Pareto front, its verification on the full model, the baseline and the optimum."""
    fig = Figure(figsize=(8, 5.5), layout="constrained")
    ax = fig.subplots()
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
    base, opt, pap = (_role(verification, r) for r in ("baseline", "optimum", "paper_optimum"))
    if base is not None:
        ax.scatter([base["f1"]], [base["f2"]], s=110, marker="s", color="0.4", edgecolor="black", zorder=5,
                   label=f"baseline, full model ({base['f1']:.3g}, {base['f2']:.4g} N)")
    ax.scatter([optimum["f1_pred"]], [optimum["f2_pred"]], s=160, marker="*", facecolor="none",
               edgecolor="tab:orange", lw=1.5, zorder=6, label="chosen optimum, metamodel")
    if opt is not None:
        ax.scatter([opt["f1"]], [opt["f2"]], s=160, marker="*", color="tab:orange", edgecolor="black", zorder=6,
                   label=f"chosen optimum, full model ({opt['f1']:.3g}, {opt['f2']:.4g} N)")
    if pap is not None and np.isfinite(pap["f1"]):
        ax.scatter([pap["f1"]], [pap["f2"]], s=80, marker="D", color="tab:purple", edgecolor="black", zorder=5,
                   label=f"paper's optimum on our model ({pap['f1']:.3g}, {pap['f2']:.4g} N)")
    ax.set_xlabel(OBJECTIVE_LABELS["f1"])
    ax.set_ylabel(OBJECTIVE_LABELS["f2"])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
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
        ax.axhline(design[name] * s, color="tab:orange", lw=1.2, ls="--", label="chosen optimum")
        ax.axvline(optimum["f1_pred"], color="tab:orange", lw=0.6, ls=":")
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
