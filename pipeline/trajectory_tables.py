"""The trajectories stage's tables (:mod:`pipeline.stages.trajectories`): their columns, and the runs read
back from them for the report's figures.

The stage writes the baseline's steady-state histories and static curves
in long format by these columns; :func:`as_runs` turns the three files back
into the dict of runs the report draws (:mod:`pipeline.report`), so the
report needs no stage module.
"""
from __future__ import annotations

import numpy as np

from .model.parameters import EOS_CHOICES

#: Columns of ``trajectories.parquet`` after ``run`` and ``temperature_C``: a history of
#: :func:`pipeline.model.ride.steady_trajectory`.
HISTORY_COLUMNS = ("t", "x_s", "v_s", "w", "acc", "side_force", "spring_force", "damper_force", "motion_ratio")
#: Columns of ``static_curves.parquet`` after ``temperature_C`` (then ``gas_pressure_<eos>`` per equation of state).
CURVE_COLUMNS = ("w", "piston_travel", "rod_angle", "motion_ratio", "wheel_force", "side_force", "reach")
GAS_PREFIX = "gas_pressure_"


def as_runs(trajectories, curves, summary):
    """The stage's three outputs back as the figures' dict of runs.

    Returns
    -------
    dict
        ``temperatures`` (tuple of float), ``curves[T]`` (the dict of
        :func:`pipeline.model.characteristics.static_curves`), ``sweep[T]`` and ``study[T]`` (the dict of
        :func:`pipeline.model.ride.steady_trajectory`: status, message, scalar figures with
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
