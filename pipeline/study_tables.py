"""The study's result tables: a :class:`~pipeline.model.study.StudyResult` as the rows of
``simulations.parquet`` (one per design x condition x steady state) and ``responses.parquet`` (one per design).

The simulate stage's batches build them (for the sample, and for the audit's generations), the verify
stage for the designs it checks: one definition of the tables the later stages read back.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .model.parameters import DESIGN_VARIABLES
from .model.ride import RESULT_FIELDS

#: Columns of ``simulations.parquet``: one row per design x condition x distinct steady state (orbit).
SIM_COLUMNS = ["sample_id", "condition_id", "temperature_C", "frequency_Hz", "amplitude_m", "orbit_id",
               *RESULT_FIELDS, "orbit_periods", "basin_share", "from_rest", "settle_time", "rms_spread", "n_windows",
               "status", "status_code", "reason", "message"]
#: Per-condition columns of ``responses.parquet`` (prefix + the condition's label, e.g. ``rms_T20_f1``).
CONDITION_PREFIXES = ("rms_", "side_", "stop_", "n_orbits_")


def _orbit_rows(result, sample_ids):
    """The ``simulations.parquet`` rows of the orbits (:data:`SIM_COLUMNS`), worst first per condition."""
    o, conds = result.orbits, result.conditions
    j = o.condition.astype(np.int64)
    first = np.r_[True, (np.diff(o.design) != 0) | (np.diff(o.condition) != 0)] if len(o) else np.zeros(0, bool)
    group_start = np.maximum.accumulate(np.where(first, np.arange(len(o)), 0))
    return pd.DataFrame({
        "sample_id": np.asarray(sample_ids, dtype=np.int64)[o.design],
        "condition_id": j,
        "temperature_C": np.array([c.temperature_C for c in conds], dtype=float)[j],
        "frequency_Hz": np.array([c.frequency_Hz for c in conds], dtype=float)[j],
        "amplitude_m": np.array([c.amplitude_m for c in conds], dtype=float)[j],
        "orbit_id": (np.arange(len(o)) - group_start).astype(np.int64),  # rank by RMS, 0 = the worst
        **{name: getattr(o, name).astype(float) for name in RESULT_FIELDS},
        "orbit_periods": o.orbit_periods.astype(np.int64),
        "basin_share": o.basin_share.astype(float),
        "from_rest": o.from_rest.astype(bool),
        "settle_time": o.settle_time.astype(float),
        "rms_spread": o.rms_spread.astype(float),
        "n_windows": o.n_windows.astype(np.int64),
        "status": "ok", "status_code": np.zeros(len(o), dtype=np.int64), "reason": "", "message": "",
    }, columns=SIM_COLUMNS)


def _failed_rows(result, sample_ids):
    """One ``simulations.parquet`` row per condition whose every start failed (orbit_id -1, no figures)."""
    nc = len(result.conditions)
    r = result.rides
    k = np.flatnonzero(r.status != "ok")
    i, j = k // nc, k % nc
    return pd.DataFrame({
        "sample_id": np.asarray(sample_ids, dtype=np.int64)[i], "condition_id": j.astype(np.int64),
        "temperature_C": np.array([c.temperature_C for c in result.conditions], dtype=float)[j],
        "frequency_Hz": np.array([c.frequency_Hz for c in result.conditions], dtype=float)[j],
        "amplitude_m": np.array([c.amplitude_m for c in result.conditions], dtype=float)[j],
        "orbit_id": np.full(len(k), -1, dtype=np.int64),
        **{name: np.full(len(k), np.nan) for name in RESULT_FIELDS},
        "orbit_periods": np.zeros(len(k), dtype=np.int64), "basin_share": np.full(len(k), np.nan),
        "from_rest": np.zeros(len(k), dtype=bool), "settle_time": np.full(len(k), np.nan),
        "rms_spread": np.full(len(k), np.nan), "n_windows": np.zeros(len(k), dtype=np.int64),
        "status": r.status[k].astype(str), "status_code": r.status_code[k].astype(np.int64),
        "reason": r.reason[k].astype(str), "message": r.message[k].astype(str),
    }, columns=SIM_COLUMNS)


def worst_stop(result):
    """Whether each design x condition's worst orbit rides a travel stop: bool array (n, n_cond)."""
    n, nc = len(result.designs), len(result.conditions)
    o = result.orbits
    out = np.zeros(n * nc, dtype=bool)
    key = o.design * nc + o.condition
    _, first = np.unique(key, return_index=True)  # the worst orbit is its condition's first entry
    out[key[first]] = o.stop_penetration[first] > 0
    return out.reshape(n, nc)


def study_frames(result, ctx, sample_ids):
    """Per-orbit and per-design tables of a :class:`StudyResult`.

    Returns
    -------
    sims : DataFrame
        One row per design x condition x distinct steady state (:data:`SIM_COLUMNS`): ``orbit_id`` its rank
        by RMS in the condition (0 the worst), the orbit's figures, ``orbit_periods`` (0: the non-periodic
        entry), ``basin_share`` (share of the condition's starts reaching it), ``from_rest`` (the start from
        rest reached it), ``settle_time``, ``rms_spread`` [m/s^2] and ``n_windows`` (the population deviation
        of the RMS over the windows the entry was read from and their number: the non-periodic entry's
        starts; 0.0 and 1 for a periodic orbit, and 0.0 for a non-periodic entry of one window, whose
        spread is not measured). A condition whose every start failed is one row with
        ``status`` "failed", ``orbit_id`` -1, its ``status_code`` (int64), ``reason`` (its name) and
        ``message``, and no figures (``rms_spread`` NaN, ``n_windows`` 0). Sorted by sample_id,
        condition_id, orbit_id.
    responses : DataFrame
        One row per design: design, L2, status, reason (the first failed condition's, "" when ok), message,
        f1, f2, max_rms (of the study's reading), per condition (labels as ``rms_T20_f1``) the RMS
        ``rms_*`` (the worst orbit's; from rest with ``orbit: from_rest``), the peak side force ``side_*`` [N]
        (over every orbit), ``stop_*`` (the worst orbit rides a travel stop) and ``n_orbits_*``; feasible,
        stop_contact (some orbit rides a stop in some condition), worst_differs (in some condition the worst
        orbit's RMS differs from the start from rest's), n_failed (failed conditions), n_failed_starts,
        f1_nonperiodic (some condition's RMS in f1, in the study's reading, is a non-periodic entry's, only
        defined to a few per cent) and f1_rms_spread_max (the largest rms_spread of those entries [m/s^2],
        0.0 when every one is a periodic orbit).
    """
    n, nc = len(result.designs), len(result.conditions)
    r = result.rides
    sims = pd.concat([_orbit_rows(result, sample_ids), _failed_rows(result, sample_ids)], ignore_index=True)
    sims = sims.sort_values(["sample_id", "condition_id", "orbit_id"], kind="stable").reset_index(drop=True)
    resp = pd.DataFrame(result.designs, columns=list(DESIGN_VARIABLES))
    resp["n"] = resp["n"].round().astype(np.int64)
    resp.insert(0, "sample_id", np.asarray(sample_ids, dtype=np.int64))
    resp["L2"] = result.L2
    resp["status"] = result.status.astype(str)
    resp["reason"] = result.reason.astype(str)
    resp["message"] = result.message.astype(str)
    resp["f1"] = result.f1
    resp["f2"] = result.f2
    resp["max_rms"] = result.max_rms
    per_condition = {"rms_": result.rms, "side_": r.max_side_force.reshape(n, nc), "stop_": worst_stop(result),
                     "n_orbits_": result.n_orbits.astype(np.int64)}
    labels = [label.removeprefix("rms_") for label in ctx.condition_labels()]
    for prefix in CONDITION_PREFIXES:
        for j, label in enumerate(labels):
            resp[prefix + label] = per_condition[prefix][:, j]
    resp["feasible"] = result.feasible.astype(bool)
    # The regime a metamodel may need: the design rides a travel stop in some condition.
    resp["stop_contact"] = (np.nan_to_num(r.stop_penetration.reshape(n, nc)) > 0).any(axis=1)
    resp["worst_differs"] = result.worst_differs.astype(bool)
    resp["n_failed"] = (r.status.reshape(n, nc) != "ok").sum(axis=1).astype(np.int64)
    resp["n_failed_starts"] = result.n_failed_starts.sum(axis=1).astype(np.int64)
    resp["f1_nonperiodic"], resp["f1_rms_spread_max"] = result.f1_nonperiodic()
    return sims, resp
