"""Stage: the baseline's static curves and steady-state trajectories (paper Figs. 7-12).

The report draws these; computing them here, before it, lets the report only
read and render. Two runs of the full model per temperature:

- ``sweep``: the sinusoid of Figs. 10-11 (the section's ``amplitude_m`` and
  ``frequency_Hz``, the paper's 0.2 m and 3 Hz);
- ``study``: Fig. 12, the study amplitude at the paper's 3 Hz
  (:data:`pipeline.paper.SINUSOID_FREQUENCY`).

Outputs (long format, one table per kind):

``trajectories.parquet``
    ``run`` ("sweep" / "study"), ``temperature_C``, then the history columns
    of :func:`pipeline.model.ride.steady_trajectory` (:data:`HISTORY_COLUMNS`),
    for the runs that succeeded.
``static_curves.parquet``
    ``temperature_C``, then the static characteristics of
    :func:`pipeline.model.characteristics.static_curves`, the gas pressure of
    each equation of state as ``gas_pressure_<eos>`` [Pa].
``trajectories.json``
    ``design``, ``eos``, ``temperatures_C`` and ``runs``: per run its name,
    temperature, amplitude, frequency, status, message and scalar figures.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .. import paper
from ..jsonable import jsonable
from ..model.characteristics import static_curves
from ..model.parameters import BASELINE_DESIGN, EOS_CHOICES
from ..model.ride import steady_trajectory

HISTORY_COLUMNS = ("t", "x_s", "v_s", "w", "acc", "side_force", "spring_force", "damper_force", "motion_ratio")
CURVE_COLUMNS = ("w", "piston_travel", "rod_angle", "motion_ratio", "wheel_force", "side_force", "reach")
GAS_PREFIX = "gas_pressure_"
RUNS = ("sweep", "study")


def _curves_frame(curves, temperature_C):
    frame = pd.DataFrame({"temperature_C": float(temperature_C), **{c: curves[c] for c in CURVE_COLUMNS}})
    for eos in EOS_CHOICES:
        frame[GAS_PREFIX + eos] = curves["gas_pressure"][eos]
    return frame


def run(inputs, section, ctx):
    """Static curves and steady trajectories of the baseline design.

    Parameters
    ----------
    inputs : dict
        Unused (the stage reads no artifact).
    section : TrajectoriesSection
        ``amplitude_m`` [m] and ``frequency_Hz`` [Hz] of the sinusoid of
        Figs. 10-11, ``temperatures_C`` [degC] of the figures.
    ctx : ModelContext
        ``params``, ``eos``, ``ride``; ``config.study.amplitude_m`` is Fig. 12's.

    Returns
    -------
    dict
        ``trajectories.parquet`` and ``static_curves.parquet`` (DataFrames),
        ``trajectories.json`` (dict); see the module docstring.
    """
    settings = {"sweep": (float(section.amplitude_m), float(section.frequency_Hz)),
                "study": (float(ctx.config.study.amplitude_m), float(paper.SINUSOID_FREQUENCY.value))}
    curves, histories, summary = [], [], []
    for T in (float(t) for t in section.temperatures_C):
        curves.append(_curves_frame(static_curves(BASELINE_DESIGN, T, ctx.params, eos=ctx.eos), T))
        for name in RUNS:
            A, f = settings[name]
            result = steady_trajectory(BASELINE_DESIGN, T, f, A, ctx.params, ctx.eos, ctx.ride)
            history = result.pop("history")
            summary.append({"run": name, "temperature_C": T, "amplitude_m": A, "frequency_Hz": f, **result})
            if history is not None:
                histories.append(pd.DataFrame({"run": name, "temperature_C": T,
                                               **{c: history[c] for c in HISTORY_COLUMNS}}))
    empty = pd.DataFrame({"run": pd.Series(dtype=str), "temperature_C": pd.Series(dtype=float),
                          **{c: pd.Series(dtype=float) for c in HISTORY_COLUMNS}})
    return {
        "trajectories.parquet": pd.concat(histories, ignore_index=True) if histories else empty,
        "static_curves.parquet": pd.concat(curves, ignore_index=True),
        "trajectories.json": jsonable({"design": dict(BASELINE_DESIGN), "eos": ctx.eos,
                                        "temperatures_C": [float(t) for t in section.temperatures_C],
                                        "runs": summary}),
    }


def as_runs(trajectories, curves, summary):
    """The stage's three outputs back as the figures' dict of runs.

    Returns
    -------
    dict
        ``temperatures`` (tuple of float), ``curves[T]`` (the dict of
        :func:`static_curves`), ``sweep[T]`` and ``study[T]`` (the dict of
        :func:`steady_trajectory`: status, message, scalar figures with
        missing values as NaN, ``history`` or None), ``sweep_amplitude``,
        ``sweep_frequency``, ``study_amplitude``, ``study_frequency``.
    """
    temps = tuple(float(t) for t in summary["temperatures_C"])
    out = {"temperatures": temps, "curves": {}, "sweep": {}, "study": {}}
    for T in temps:
        c = curves[curves["temperature_C"] == T]
        out["curves"][T] = {**{k: c[k].to_numpy() for k in CURVE_COLUMNS},
                            "gas_pressure": {e: c[GAS_PREFIX + e].to_numpy() for e in EOS_CHOICES}}
    for entry in summary["runs"]:
        r = {k: (np.nan if v is None else v) for k, v in entry.items()}
        T, name = float(r["temperature_C"]), r["run"]
        h = trajectories[(trajectories["run"] == name) & (trajectories["temperature_C"] == T)]
        r["history"] = {k: h[k].to_numpy() for k in HISTORY_COLUMNS} if r["status"] == "ok" and len(h) else None
        out[name][T] = r
        out[f"{name}_amplitude"], out[f"{name}_frequency"] = float(r["amplitude_m"]), float(r["frequency_Hz"])
    return out
