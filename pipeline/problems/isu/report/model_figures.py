"""Figures of the baseline design on the full model: the paper's Figs. 7, 8, 10, 11 and 12.

Every function returns a :class:`matplotlib.figure.Figure` built without
pyplot's global state (so nothing needs closing and no display is touched).
They take the curves and trajectories of the ``trajectories`` stage, as
:func:`pipeline.problems.isu.trajectories.as_runs` returns them, and draw the
paper's numbers (:mod:`pipeline.problems.isu.paper`) next to ours.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .. import paper

TEMP_COLORS = {20.0: "tab:blue", 120.0: "tab:red"}  # the paper's two temperatures; others cycle below
OTHER_COLORS = ("tab:green", "tab:purple", "tab:brown", "tab:olive")
EOS_STYLE = {  # label, colour, line style of each equation of state in Fig. 7
    "ideal_isothermal": ("ideal gas, isothermal (K = 1.0)", "tab:gray", "--"),
    "ideal_adiabatic": ("ideal gas, adiabatic (K = 1.4)", "tab:orange", "-."),
    "bb": ("Beattie-Bridgeman (paper)", "tab:blue", "-"),
    "reference": ("reference EOS, Span 2000 (ours)", "black", ":"),
}
KN = 1e-3  # N -> kN
MPA = 1e-6  # Pa -> MPa


def _temp_label(T):
    return f"{T:g} °C"


def _color(T):
    return TEMP_COLORS.get(T) or OTHER_COLORS[int(T) % len(OTHER_COLORS)]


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
    temps = runs["temperatures"]
    fig = Figure(figsize=(5.5 * len(temps), 4.3), layout="constrained")
    axes = fig.subplots(1, len(temps), sharey=True, squeeze=False)[0]
    for ax, T in zip(axes, temps):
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
    temps = runs["temperatures"]
    for T in temps:
        c = runs["curves"][T]
        ax.plot(c["w"], c["wheel_force"] * KN, color=_color(T), lw=1.8, label=f"T = {_temp_label(T)}")
    ax.axhline(params.N * KN, color="0.3", lw=0.8, ls="--", label=f"static load N = {params.N * KN:.1f} kN")
    hot, cold = runs["curves"][temps[-1]], runs["curves"][temps[0]]
    j = np.argmin(np.abs(cold["w"] - params.L_JA))
    ax.annotate(f"at full jounce {_temp_label(temps[-1])} is "
                f"{100 * (hot['wheel_force'][j] / cold['wheel_force'][j] - 1):+.1f} % vs {_temp_label(temps[0])} "
                f"(paper: steeper at {_temp_label(paper.FIGURE_TEMPERATURES_C[-1])})\ncharge rule: '{params.charge}'",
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
    """Damping force at the piston and at the wheel vs wheel travel along the sinusoid (the first temperature)."""
    T = runs["temperatures"][0]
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
    for i, T in enumerate(runs["temperatures"]):
        run = runs["sweep"][T]
        if run["history"] is None:
            ax.plot([], [], color=_color(T), label=f"T = {_temp_label(T)}: failed ({run['message']})")
            continue
        h = run["history"]
        lw, ls = (2.4, "-") if i == 0 else (1.1, "--")  # the first drawn thick so the others show on top
        ax.plot(h["w"], h["side_force"] * KN, color=_color(T), lw=lw, ls=ls,
                label=f"T = {_temp_label(T)}: peak |$F_{{cs}}$| {run['max_side_force'] * KN:.1f} kN, "
                      f"{stop_note(run, params)}")
    for sign in (1, -1):
        ax.axhline(sign * paper.PEAK_SIDE_FORCE.value * KN, color="0.3", ls="-.", lw=0.9,
                   label=f"paper: peak {paper.PEAK_SIDE_FORCE.wording}" if sign == 1 else None)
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


def _paper_fig12(T):
    """The paper's RMS and peak acceleration at T for a title (Fig. 12), or ``""`` for another temperature."""
    if T not in paper.RMS_ACCELERATION:
        return ""
    return (f" (paper: RMS {paper.RMS_ACCELERATION[T].value:.3f}, peak ≈ {paper.PEAK_ACCELERATION.value:.0f} "
            "m/s$^2$)")


def fig12_acceleration(runs):
    """Body acceleration vs time with its RMS at each temperature (study amplitude, 3 Hz)."""
    temps = runs["temperatures"]
    fig = Figure(figsize=(5.5 * len(temps), 4.3), layout="constrained")
    axes = fig.subplots(1, len(temps), sharey=True, squeeze=False)[0]
    for ax, T in zip(axes, temps):
        run = runs["study"][T]
        if run["history"] is None:
            _failed(ax, run)
        else:
            h = run["history"]
            ax.plot(h["t"], h["acc"], color=_color(T), lw=1.2,
                    label=f"acceleration (peak {run['peak_acceleration']:.2f} m/s$^2$)")
            ax.axhline(run["rms_acceleration"], color="black", lw=1.5,
                       label=f"RMS = {run['rms_acceleration']:.3f} m/s$^2$")
            ax.axhline(-run["rms_acceleration"], color="black", lw=0.8, ls=":")
            lo, hi = np.min(h["acc"]), np.max(h["acc"])
            ax.set_ylim(lo - 0.05 * (hi - lo), hi + 0.4 * (hi - lo))
        ax.set_title(f"T = {_temp_label(T)}{_paper_fig12(T)}", fontsize=10)
        ax.set_xlabel("time t in the steady-state window [s]")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8.5, ncols=2)
    axes[0].set_ylabel("body acceleration $\\ddot{x}_s$ [m/s$^2$]")
    fig.suptitle(f"Fig. 12: body acceleration and its RMS, baseline, sinusoid {runs['study_amplitude']:g} m, "
                 f"{runs['study_frequency']:g} Hz")
    return fig


# ---------------------------------------------------------------------------
# Every steady state (MODEL.md section 6.1): the chosen optimum's basins.

ORBIT_COLORS = ("tab:red", "tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:olive", "tab:cyan")
FAILED_COLOR = "0.55"


def _orbit_label(o, params):
    """'orbit 1: RMS 7.73 m/s^2, 11 mm into the rebound stop, k = 1, 38 of 63 starts'."""
    kind = f"k = {int(o['orbit_periods'])}" if o["orbit_periods"] else "non-periodic"
    stops = [name for name, hit in (("jounce", o["travel_max"] > params.L_JA),
                                    ("rebound", o["travel_min"] < params.L_RE)) if hit]
    where = (f"{o['stop_penetration'] * 1e3:.0f} mm into the {' and '.join(stops)} stop{'s' if len(stops) > 1 else ''}"
             if o["stop_penetration"] > 0 and stops else "inside its travel")
    return (f"orbit {int(o['orbit']) + 1}: RMS {o['rms_acceleration']:.3g} m/s$^2$, {where}, {kind}, "
            f"{int(o['starts'])} of {int(o['n_starts'])} starts")


def basins_figure(basins, params):
    """Which start reaches which steady state: the chosen optimum's basins in the plane of the starts.

    Parameters
    ----------
    basins : DataFrame
        ``basins.parquet`` of the trajectories stage: one row per start, ``w0`` [m], ``v0`` [m/s],
        ``orbit`` (index of the orbit it reached, largest RMS first; -1 failed), ``reason``, the orbit's
        ``rms_acceleration``, ``stop_penetration``, ``travel_min``, ``travel_max``, ``orbit_periods``, and
        the condition (``temperature_C``, ``frequency_Hz``, ``amplitude_m``).
    params : ISUParameters
        For the stops' names (``L_RE``, ``L_JA``).

    The starts are drawn as the cells of their grid (equal cells, the axes labelled with the starts'
    values: the grid is finer on the rebound side, whose stop is nearer).
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    fig = Figure(figsize=(8.5, 5.6), layout="constrained")
    ax = fig.subplots()
    n = len(basins)
    w0, v0 = np.sort(basins["w0"].unique()), np.sort(basins["v0"].unique())
    orbits = sorted(int(k) for k in basins.loc[basins["orbit"] >= 0, "orbit"].unique())
    colors = [ORBIT_COLORS[k % len(ORBIT_COLORS)] for k in orbits]
    slot = {k: i + 1 for i, k in enumerate(orbits)}  # 0: failed
    grid = np.zeros((len(v0), len(w0)))
    for w, v, k in zip(basins["w0"], basins["v0"], basins["orbit"]):
        grid[np.searchsorted(v0, v), np.searchsorted(w0, w)] = slot.get(int(k), 0)
    ax.imshow(grid, origin="lower", cmap=ListedColormap([FAILED_COLOR, *colors]), vmin=-0.5,
              vmax=len(orbits) + 0.5, aspect="auto")
    handles = []
    for k, color in zip(orbits, colors):
        rows = basins[basins["orbit"] == k]
        handles.append(Patch(color=color, label=_orbit_label({**rows.iloc[0].to_dict(), "starts": len(rows),
                                                              "n_starts": n}, params)))
    for reason, rows in basins[basins["orbit"] < 0].groupby("reason"):
        handles.append(Patch(color=FAILED_COLOR, label=f"failed ({reason}): {len(rows)} of {n} starts"))
    rest = np.flatnonzero((w0 == 0.0))
    if len(rest) and (v0 == 0.0).any():
        handles.append(ax.plot(rest, np.flatnonzero(v0 == 0.0), marker="o", ms=9, mfc="white", mec="black",
                               ls="none", label="the start from rest")[0])
    ax.set_xticks(np.arange(len(w0) - 1) + 0.5, minor=True)
    ax.set_yticks(np.arange(len(v0) - 1) + 0.5, minor=True)
    ax.grid(which="minor", color="white", lw=1.5)
    ax.tick_params(which="minor", length=0)
    ax.set_xticks(np.arange(len(w0)), [f"{w:.3f}" for w in w0])
    ax.set_yticks(np.arange(len(v0)), [f"{v:.2f}" for v in v0])
    ax.set_xlabel("initial wheel travel $w_0$ [m] (jounce +; the body starts at $x_s = -w_0$)")
    ax.set_ylabel("initial body velocity $\\dot{x}_s(0)$ [m/s]")
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=8.5)
    c = basins.iloc[0]
    ax.set_title(f"Basins of the chosen optimum at {c['temperature_C']:g} °C, {c['frequency_Hz']:g} Hz, "
                 f"A = {c['amplitude_m']:g} m: which start reaches which steady state", fontsize=10)
    return fig
