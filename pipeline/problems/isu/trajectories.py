"""The ISU's figure runs (the trajectories stage): the baseline's static curves and steady-state trajectories (paper Figs. 7-12), and the chosen
optimum's basins of attraction (MODEL.md section 6.1).

The report draws these; computing them here, before it, lets the report only
read and render. Two runs of the full model per temperature:

- ``sweep``: the sinusoid of Figs. 10-11 (the section's ``amplitude_m`` and
  ``frequency_Hz``, the paper's 0.2 m and 3 Hz);
- ``study``: Fig. 12, the study amplitude at the paper's 3 Hz
  (:data:`pipeline.problems.isu.paper.SINUSOID_FREQUENCY`).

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
    temperature, amplitude, frequency, status, message and scalar figures;
    ``basins``: the optimum's design and the basins' condition.
``basins.parquet``
    Which steady state each start of a grid finer than the study's
    (:data:`BASIN_TRAVEL` x :data:`BASIN_VELOCITY`) reaches, for the chosen
    optimum (``optimum.json``) at :data:`BASIN_FREQUENCY`, the study's first
    temperature and its amplitude: one row per start (:data:`BASIN_COLUMNS`),
    ``orbit`` the index of the orbit it reached (largest RMS first, -1 failed)
    with that orbit's figures.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from . import paper
from ...errors import StageError
from ...jsonable import jsonable
from ...model.characteristics import static_curves
from ...model.parameters import BASELINE_DESIGN, DESIGN_VARIABLES, EOS_CHOICES
from ...model.ride import basins, reasons, steady_trajectory

HISTORY_COLUMNS = ("t", "x_s", "v_s", "w", "acc", "side_force", "spring_force", "damper_force", "motion_ratio")
CURVE_COLUMNS = ("w", "piston_travel", "rod_angle", "motion_ratio", "wheel_force", "side_force", "reach")
GAS_PREFIX = "gas_pressure_"
RUNS = ("sweep", "study")
# The basins figure (issue 8, point 6): the optimum at 1 Hz, where the soft designs' calm orbit and their
# rebound-stop orbit coexist, on a grid that holds the study's 5 x 3 starts (MODEL.md 6.1) and refines it.
BASIN_FREQUENCY = 1.0  # [Hz]
BASIN_TRAVEL = tuple(np.linspace(-1.0, 1.0, 9))  # fractions of the travel to the stop on that side
BASIN_VELOCITY = tuple(np.linspace(-0.75, 0.75, 7))  # body velocity x_s'(0) [m/s]
ORBIT_FIGURES = ("rms_acceleration", "peak_acceleration", "max_side_force", "travel_min", "travel_max",
                 "stop_penetration", "stop_force_peak", "orbit_periods", "basin_share", "from_rest", "settle_time")
BASIN_COLUMNS = ("temperature_C", "frequency_Hz", "amplitude_m", "travel_fraction", "w0", "v0", "orbit",
                 "status_code", "reason", *ORBIT_FIGURES)


def _curves_frame(curves, temperature_C):
    frame = pd.DataFrame({"temperature_C": float(temperature_C), **{c: curves[c] for c in CURVE_COLUMNS}})
    for eos in EOS_CHOICES:
        frame[GAS_PREFIX + eos] = curves["gas_pressure"][eos]
    return frame


def basins_frame(design, temperature_C, frequency_Hz, amplitude_m, problem, travel=BASIN_TRAVEL,
                 velocity=BASIN_VELOCITY):
    """The basins of one design and condition as a table, one row per start (:data:`BASIN_COLUMNS`).

    Parameters
    ----------
    design : dict
        L1, L3, Dz, Dd [m], n.
    temperature_C, frequency_Hz, amplitude_m : float
        The condition [degC], [Hz], [m].
    problem : IsuSine
        ``params``, ``eos``, ``ride``.
    travel, velocity : sequence of float
        The grid: start travel as fractions of the travel to the stop on that side, body velocity [m/s].

    Returns
    -------
    DataFrame
        ``travel_fraction``, ``w0`` [m], ``v0`` [m/s], ``orbit`` (-1: failed), ``status_code``, ``reason``
        and the reached orbit's figures (NaN for a failed start; ``basin_share`` is the orbit's share of
        the grid, ``from_rest`` whether the start from rest reached it).
    """
    b = basins(design, temperature_C, frequency_Hz, amplitude_m, problem.params, problem.eos, problem.ride,
               travel_grid=np.asarray(travel, dtype=float), velocity_grid=np.asarray(velocity, dtype=float))
    nt, nv = len(travel), len(velocity)
    orbit = np.asarray(b["orbit"]).reshape(-1)
    frame = pd.DataFrame({"temperature_C": float(temperature_C), "frequency_Hz": float(frequency_Hz),
                          "amplitude_m": float(amplitude_m), "travel_fraction": np.repeat(np.asarray(travel), nv),
                          "w0": np.repeat(b["w0"], nv), "v0": np.tile(b["v0"], nt), "orbit": orbit.astype(np.int64),
                          "status_code": np.asarray(b["status_code"]).reshape(-1).astype(np.int64)})
    frame["reason"] = reasons(frame["status_code"].to_numpy()).astype(str)
    figures = pd.DataFrame(b["orbits"], columns=list(ORBIT_FIGURES)) if b["orbits"] else None
    for name in ORBIT_FIGURES:
        values = figures[name].to_numpy() if figures is not None else np.zeros(0)
        picked = values[np.maximum(orbit, 0)] if len(values) else np.full(len(orbit), np.nan)
        frame[name] = np.where(orbit >= 0, picked.astype(float), np.nan)
    frame["orbit_periods"] = frame["orbit_periods"].fillna(0).astype(np.int64)
    frame["from_rest"] = frame["from_rest"].fillna(0).astype(bool)
    return frame[list(BASIN_COLUMNS)]


def optimum_design(optimum, where="optimum.json"):
    """The ``design`` of an ``optimum.json`` (n an integer); StageError naming ``where`` when it is incomplete."""
    try:
        d = {k: float(optimum["design"][k]) for k in DESIGN_VARIABLES}
    except (KeyError, TypeError, ValueError):
        raise StageError(f"{where} has no complete 'design' (L1, L3, Dz, Dd, n): rerun `make optimize` "
                         "for that run") from None
    return {**d, "n": int(round(d["n"]))}


def figure_runs(inputs, section, problem):
    """Static curves and steady trajectories of the baseline design, and the basins of the chosen optimum.

    Parameters
    ----------
    inputs : dict
        ``optimum.json`` (the chosen optimum's ``design``).
    section : TrajectoriesSection
        ``amplitude_m`` [m] and ``frequency_Hz`` [Hz] of the sinusoid of
        Figs. 10-11, ``temperatures_C`` [degC] of the figures.
    problem : IsuSine
        ``params``, ``eos``, ``ride``; ``config.study.amplitude_m`` is Fig. 12's.

    Returns
    -------
    dict
        ``trajectories.parquet``, ``static_curves.parquet`` and ``basins.parquet``
        (DataFrames), ``trajectories.json`` (dict); see the module docstring.
    """
    settings = {"sweep": (float(section.amplitude_m), float(section.frequency_Hz)),
                "study": (float(problem.config.study.amplitude_m), float(paper.SINUSOID_FREQUENCY.value))}
    curves, histories, summary = [], [], []
    for T in (float(t) for t in section.temperatures_C):
        curves.append(_curves_frame(static_curves(BASELINE_DESIGN, T, problem.params, eos=problem.eos), T))
        for name in RUNS:
            A, f = settings[name]
            result = steady_trajectory(BASELINE_DESIGN, T, f, A, problem.params, problem.eos, problem.ride)
            history = result.pop("history")
            summary.append({"run": name, "temperature_C": T, "amplitude_m": A, "frequency_Hz": f, **result})
            if history is not None:
                histories.append(pd.DataFrame({"run": name, "temperature_C": T,
                                               **{c: history[c] for c in HISTORY_COLUMNS}}))
    empty = pd.DataFrame({"run": pd.Series(dtype=str), "temperature_C": pd.Series(dtype=float),
                          **{c: pd.Series(dtype=float) for c in HISTORY_COLUMNS}})
    optimum = optimum_design(inputs["optimum.json"])
    where = {"temperature_C": float(problem.study.conditions[0].temperature_C), "frequency_Hz": BASIN_FREQUENCY,
             "amplitude_m": float(problem.config.study.amplitude_m)}
    basin_table = basins_frame(optimum, where["temperature_C"], where["frequency_Hz"], where["amplitude_m"], problem)
    return {
        "trajectories.parquet": pd.concat(histories, ignore_index=True) if histories else empty,
        "static_curves.parquet": pd.concat(curves, ignore_index=True),
        "trajectories.json": jsonable({"design": dict(BASELINE_DESIGN), "eos": problem.eos,
                                        "temperatures_C": [float(t) for t in section.temperatures_C],
                                        "runs": summary, "basins": {"design": optimum, **where}}),
        "basins.parquet": basin_table,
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
