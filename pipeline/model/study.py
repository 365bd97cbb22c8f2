"""The paper's robust bi-objective study for a batch of designs (Section 4, MODEL.md section 7).

For designs v = [L1, L3, Dz, Dd, n] and the configured conditions
(temperature x frequency at one amplitude), each condition read on its worst
steady state (``orbit="worst"``, default: the envelope over the orbits that
the grid of starts of MODEL.md section 6.1 reaches) or on the one the start
from rest reaches (``orbit="from_rest"``, the paper's reading, one simulation
per condition):

- f1 = mu_RMS + lambda sigma_RMS over the conditions (lambda = 3; sigma the
  population deviation by default), of the worst orbit's RMS per condition;
- f2 = max |F_cs| over the conditions' steady-state windows, every orbit found;
- constraints: a_RMS(v, T, f) <= 25 m/s^2 for every condition and orbit, and
  0.13 m <= L2(v) <= 0.19 m;
- feasible when every condition ran, every constraint holds and (worst
  reading) no start failed: a bump can break the design.

This module runs a batch (:func:`evaluate_designs`); the settings, the
objectives and the result's readings are :mod:`.objectives`' (its names are
importable from here too).
"""
from __future__ import annotations

import numpy as np

from .kinematics import Geometry
from .objectives import (CONSTRAINT_RESPONSE, OBJECTIVES, ORBIT_CHOICES, RESPONSES, WORST_DIFFERS_RTOL, Condition,
                         Objective, StudyResult, StudySettings, objectives)
from .parameters import DESIGN_VARIABLES, ISUParameters
from .ride import RideSettings, build_cases, condition_orbits

__all__ = ["ORBIT_CHOICES", "WORST_DIFFERS_RTOL", "Condition", "StudySettings", "StudyResult", "Objective",
           "OBJECTIVES", "CONSTRAINT_RESPONSE", "RESPONSES", "objectives", "as_design_array", "crank_length_of",
           "evaluate_designs"]


def as_design_array(designs):
    """Designs as an (n, 5) float array from an array or a list of dicts."""
    if isinstance(designs, dict):
        designs = [designs]
    if len(designs) and isinstance(designs[0], dict):
        designs = [[d[k] for k in DESIGN_VARIABLES] for d in designs]
    arr = np.atleast_2d(np.asarray(designs, dtype=float))
    if arr.shape[1] != len(DESIGN_VARIABLES):
        raise ValueError(f"designs must have {len(DESIGN_VARIABLES)} columns {DESIGN_VARIABLES}, got shape {arr.shape}")
    return arr


def crank_length_of(designs, params: ISUParameters):
    """L2 [m] of each design (MODEL.md section 2); NaN where L1 cannot reach the travel.

    The reach rule is :class:`Geometry`'s, so a design is valid here exactly
    when the ride model can simulate it.
    """
    d = as_design_array(designs)
    return Geometry(d[:, 0], np.ones(len(d)), params).L2


def evaluate_designs(designs, settings: StudySettings, params: ISUParameters, eos="bb",
                     ride_settings: RideSettings = RideSettings()) -> StudyResult:
    """Simulate every design under every condition and compute the study's objectives.

    With ``settings.orbit == "worst"`` every condition runs the grid of
    starts of ``ride_settings`` (:meth:`RideSettings.start_states`), with
    ``"from_rest"`` the start from rest only.

    Parameters
    ----------
    designs : array_like, shape (n, 5), or list of dict
        Designs [L1, L3, Dz, Dd (m), n].
    settings : StudySettings
    params : ISUParameters
    eos : str
    ride_settings : RideSettings

    Returns
    -------
    StudyResult
    """
    d = as_design_array(designs)
    n, nc = len(d), len(settings.conditions)
    T = np.array([c.temperature_C for c in settings.conditions])
    f = np.array([c.frequency_Hz for c in settings.conditions])
    A = np.array([c.amplitude_m for c in settings.conditions])
    rep = lambda col: np.repeat(d[:, col], nc)
    cases = build_cases(rep(0), rep(1), rep(2), rep(3), rep(4), np.tile(T, n), np.tile(f, n), np.tile(A, n),
                        params, eos=eos, law_table=ride_settings.law_table)
    if settings.orbit == "worst":
        w0, v0, rest = ride_settings.start_states(params.L_JA, params.L_RE)
    else:
        w0, v0, rest = np.zeros(1), np.zeros(1), 0
    orb = condition_orbits(cases, ride_settings, w0, v0, rest, np.repeat(np.arange(n), nc), np.tile(np.arange(nc), n))
    rides = orb.envelope
    rms = rides.rms_acceleration.reshape(n, nc)
    side = rides.max_side_force.reshape(n, nc)
    ok = (rides.status.reshape(n, nc) == "ok")
    f1, f2 = objectives(rms, side, settings)
    all_ok = ok.all(axis=1)
    f1 = np.where(all_ok, f1, np.nan)
    f2 = np.where(all_ok, f2, np.nan)
    max_rms = np.where(all_ok, rms.max(axis=1), np.nan)
    L2 = crank_length_of(d, params)
    status = np.where(all_ok, "ok", "failed").astype(object)
    message = np.full(n, "", dtype=object)
    status_code = np.zeros(n, dtype=np.int64)
    msgs = rides.message.reshape(n, nc)
    codes = rides.status_code.reshape(n, nc)
    for i in np.flatnonzero(~all_ok):
        j = int(np.flatnonzero(~ok[i])[0])
        c = settings.conditions[j]
        message[i] = (f"{c.temperature_C:g} degC, {c.frequency_Hz:g} Hz, {c.amplitude_m:g} m: {msgs[i, j]}")
        status_code[i] = codes[i, j]
    n_failed = orb.n_failed_starts.reshape(n, nc)
    no_failed_start = (n_failed == 0).all(axis=1) | (settings.orbit == "from_rest")
    with np.errstate(invalid="ignore"):
        feasible = (all_ok & (max_rms <= settings.rms_limit) & no_failed_start
                    & (L2 >= settings.L2_min) & (L2 <= settings.L2_max))
    rest_rms = orb.rest.rms_acceleration.reshape(n, nc)
    with np.errstate(invalid="ignore"):
        differs = ok & ~(np.abs(rms - rest_rms) <= WORST_DIFFERS_RTOL * rms)
    return StudyResult(designs=d, conditions=settings.conditions, L2=L2, rides=rides, rms=rms, f1=f1, f2=f2,
                       max_rms=max_rms, status=status, message=message, status_code=status_code, feasible=feasible,
                       orbit=settings.orbit, n_orbits=orb.n_orbits.reshape(n, nc),
                       n_starts=orb.n_starts.reshape(n, nc), n_failed_starts=n_failed,
                       worst_differs=differs.any(axis=1), orbits=orb.orbits, starts=orb.starts,
                       rest_orbit=orb.rest_orbit.reshape(n, nc), rest_rms=rest_rms, settings=settings)
