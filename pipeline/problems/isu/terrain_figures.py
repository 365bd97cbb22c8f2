"""The terrain study's own figures (MODEL.md section 9): the runs they draw and the figures.

- :func:`figure_runs` (the trajectories stage, which may simulate): a_w against
  speed of the baseline, the paper's optimum and the recommendation, at the
  ride-limit temperature on the study's class and on the ride-limit class, on
  the ride-limit grid of speeds, pooled over the study's roads; and each one's
  ride-limiting speed.
- :func:`report_figures` (the report, which only reads): the displacement PSD
  of a generated road against its ISO 8608 class line, the ISO 2631-1 Wk
  weighting against the standard's table, and a_w against speed with the
  ISO 2631-1 comfort bands. The road and Wk are closed forms of the settings
  (a sum of cosines and a transfer function), not runs of the model.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

#: ISO 2631-1's reading of a_w [m/s^2] (MODEL.md section 9): (lower, upper, words); the bands overlap.
COMFORT_BANDS = ((0.0, 0.315, "not uncomfortable"), (0.315, 0.63, "a little uncomfortable"),
                 (0.5, 1.0, "fairly uncomfortable"), (0.8, 1.6, "uncomfortable"), (1.25, 2.5, "very uncomfortable"),
                 (2.0, np.inf, "extremely uncomfortable"))
#: Columns of the speed sweeps (``trajectories.parquet`` of a terrain run).
SWEEP_COLUMNS = ["role", "road_class", "temperature_C", "speed_m_s", "aw", "aw_stderr", "status", "message"]
ROLES = ("baseline", "paper_optimum", "optimum")  # drawn, in this order
ROAD_LENGTH = 2000.0  # Road generated for the PSD figure [m].
ROAD_SPACING = 0.1  # Its sampling [m]: Nyquist 5 cycles/m, above the highest line n_hi = 2.83.
WELCH_SEGMENT = 4096  # Welch segment [points]: 410 m, resolution 0.0024 cycles/m.


def _designs(inputs, problem):
    """Role -> design dict: the references and the recommendation (optimum.json)."""
    designs = {role: dict(problem.references[role]) for role in ROLES if role in problem.references}
    design = (inputs.get("optimum.json") or {}).get("design")
    if design:
        designs["optimum"] = problem.space.record(design)
    return designs


def figure_runs(inputs, problem):
    """The trajectories stage of the terrain problem: ``optimum.json`` -> the speed sweeps (``trajectories.parquet``),
    empty ``static_curves.parquet`` and ``basins.parquet``, and ``trajectories.json`` (the ride-limiting speeds)."""
    from dataclasses import replace

    from ...model.terrain import ride_limit

    s = problem.settings
    designs = _designs(inputs, problem)
    X = problem.space.array(pd.DataFrame(list(designs.values())))
    classes = list(dict.fromkeys([s.road_class, s.limit_class]))
    rows, limits = [], {}
    for cls in classes:
        lim = ride_limit(X, replace(s, limit_class=cls), problem.params, terrain=problem.numerics, eos=problem.eos)
        nv = len(lim.speeds)
        se = lim.figures.weighted_rms_stderr.reshape(len(X), nv)
        st = lim.figures.status.reshape(len(X), nv)
        msg = lim.figures.message.reshape(len(X), nv)
        for i, role in enumerate(designs):
            for k, v in enumerate(lim.speeds):
                rows.append({"role": role, "road_class": cls, "temperature_C": s.limit_temperature_C,
                             "speed_m_s": float(v), "aw": float(lim.weighted_rms[i, k]), "aw_stderr": float(se[i, k]),
                             "status": str(st[i, k]), "message": str(msg[i, k])})
            limits.setdefault(role, {})[cls] = {"speed_m_s": lim.speed_limit[i], "note": lim.note[i]}
    record = {"runs": [{"role": r, "design": d} for r, d in designs.items()], "ride_limits": limits,
              "limit_m_s2": s.limit, "temperature_C": s.limit_temperature_C, "seeds": list(s.seeds),
              "note": "a_w against speed (MODEL.md 9), pooled over the study's roads"}
    empty = pd.DataFrame()
    return {"trajectories.parquet": pd.DataFrame(rows, columns=SWEEP_COLUMNS), "static_curves.parquet": empty,
            "basins.parquet": empty, "trajectories.json": record}


def road_psd_figure(road_class, seed):
    """The Welch PSD of a generated road (class, seed) against the class's ISO 8608 line, log-log."""
    import matplotlib.pyplot as plt
    from scipy import signal

    from ...model.terrain.road import CLASSES, N_HI, N_LO, profile, psd

    x = np.arange(0.0, ROAD_LENGTH, ROAD_SPACING)
    z, _ = profile(x, road_class, seed)
    n, G = signal.welch(z, fs=1.0 / ROAD_SPACING, nperseg=WELCH_SEGMENT)
    keep = (n >= N_LO) & (n <= N_HI)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.loglog(n[keep], G[keep], lw=0.8, color="C0", label=f"generated road: class {road_class}, seed {seed} "
                                                           f"({ROAD_LENGTH:g} m, Welch)")
    grid = np.geomspace(N_LO, N_HI, 50)
    for c in CLASSES:
        ax.loglog(grid, psd(grid, c), lw=1.6 if c == road_class else 0.5, color="k" if c == road_class else "0.6",
                  ls="-" if c == road_class else ":")
        ax.text(N_HI * 1.05, psd(N_HI, c), c, fontsize=7, va="center", color="0.3")
    ax.plot([], [], color="k", lw=1.6, label=f"ISO 8608 class {road_class}: Gd(n0) (n/n0)^-2")
    ax.set_xlabel("spatial frequency n [cycles/m]")
    ax.set_ylabel("displacement PSD Gd [m$^3$]")
    ax.set_title("Road profile against its ISO 8608 class")
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(True, which="both", lw=0.3)
    return fig


def wk_figure():
    """|Wk| of ISO 2631-1 (the analog weighting) against the standard's table."""
    import matplotlib.pyplot as plt

    from ...model.terrain.weighting import ISO_TABLE, wk_magnitude

    f = np.geomspace(0.1, 100.0, 400)
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.loglog(f, wk_magnitude(f), color="C0", label="Wk (band limit x transition x upward step)")
    ax.loglog(list(ISO_TABLE), list(ISO_TABLE.values()), "ko", ms=4, label="ISO 2631-1 table")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("|Wk| [-]")
    ax.set_title("ISO 2631-1 weighting Wk (vertical, seated)")
    ax.set_ylim(0.01, 2.0)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", lw=0.3)
    return fig


def speed_figure(sweeps, record, labels):
    """a_w against speed per role, one panel per road class, with the ISO 2631-1 comfort bands."""
    import matplotlib.pyplot as plt

    classes = list(dict.fromkeys(sweeps["road_class"]))
    fig, axes = plt.subplots(1, len(classes), figsize=(6.0 * len(classes), 4.4), squeeze=False, sharey=True)
    finite = sweeps["aw"].to_numpy(float)
    finite = finite[np.isfinite(finite)]
    top = max(3.0, 1.3 * finite.max()) if finite.size else 3.0
    bottom = min(0.1, 0.8 * finite.min()) if finite.size else 0.1
    for ax, cls in zip(axes[0], classes):
        for b, (lo, hi, words) in enumerate(COMFORT_BANDS):
            ax.axhspan(max(lo, bottom), min(hi, top), color=f"C{b % 2 + 8}", alpha=0.10, lw=0)
            mid = np.sqrt(max(lo, bottom) * min(hi, top))
            ax.text(0.99, mid, words, transform=ax.get_yaxis_transform(), ha="right", va="center", fontsize=7,
                    color="0.35")
        ax.axhline(record.get("limit_m_s2", 1.0), color="r", lw=0.8, ls="--", label="ride limit")
        for i, role in enumerate(ROLES):
            d = sweeps[(sweeps["road_class"] == cls) & (sweeps["role"] == role)]
            if not len(d):
                continue
            ax.errorbar(d["speed_m_s"], d["aw"], yerr=d["aw_stderr"].fillna(0.0), marker="o", ms=3, lw=1.2,
                        capsize=2, color=f"C{i}", label=labels.get(role, role))
        ax.set_yscale("log")
        ax.set_ylim(bottom, top)
        ax.set_xlabel("speed [m/s]")
        ax.set_title(f"ISO 8608 class {cls}, {record.get('temperature_C', 20):g} degC")
        ax.grid(True, which="both", lw=0.3)
    axes[0][0].set_ylabel("a_w (ISO 2631-1 Wk) [m/s$^2$]")
    axes[0][0].legend(fontsize=8, loc="upper left")
    return fig


def report_figures(inputs, problem):
    """The report's terrain figures: file name -> matplotlib Figure.

    Parameters
    ----------
    inputs : dict
        The run's artifacts: ``trajectories.parquet`` (the speed sweeps of
        :func:`figure_runs`) and ``trajectories.json``.
    problem : IsuTerrain
    """
    s = problem.settings
    labels = {**problem.reference_labels, "optimum": "the recommendation"}
    figures = {"terrain_road_psd.png": road_psd_figure(s.road_class, s.seeds[0]), "terrain_wk.png": wk_figure()}
    sweeps = inputs.get("trajectories.parquet")
    if sweeps is not None and len(sweeps) and "aw" in sweeps:
        figures["terrain_aw_speed.png"] = speed_figure(sweeps, inputs.get("trajectories.json") or {}, labels)
    return figures


#: Captions of :func:`report_figures`'s figures.
CAPTIONS = {
    "terrain_road_psd.png": "Displacement PSD of the study's first road (a sum of 2000 cosines with seeded phases, "
                            "MODEL.md 9) against its ISO 8608 class line (the other classes dotted).",
    "terrain_wk.png": "The ISO 2631-1 Wk weighting the a_w of the study is filtered with, against the standard's "
                      "table (MODEL.md 9: to 1 %).",
    "terrain_aw_speed.png": "a_w against speed for the baseline, the paper's optimum and the recommendation "
                            "(pooled over the study's roads; bars: standard error across the roads), with "
                            "ISO 2631-1's comfort bands (they overlap) and the ride limit of the ride-limiting "
                            "speed (dashed).",
}
