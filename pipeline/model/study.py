"""The paper's robust bi-objective study for a batch of designs (Section 4).

For designs v = [L1, L3, Dz, Dd, n] and the configured conditions
(temperature x frequency at one amplitude):

- f1 = mu_RMS + lambda sigma_RMS over the conditions (lambda = 3; sigma the
  population deviation by default);
- f2 = max |F_cs| over the conditions' steady-state windows;
- constraints: a_RMS(v, T, f) <= 25 m/s^2 for every condition, and
  0.13 m <= L2(v) <= 0.19 m;
- feasible when every condition ran and every constraint holds.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from .kinematics import Geometry
from .parameters import DESIGN_VARIABLES, ISUParameters
from .ride import RideResult, RideSettings, build_cases, reasons, simulate_cases


@dataclass(frozen=True)
class Condition:
    """One operating condition: ambient temperature [degC], road frequency [Hz], amplitude [m]."""

    temperature_C: float
    frequency_Hz: float
    amplitude_m: float


@dataclass(frozen=True)
class StudySettings:
    """Objectives and constraints of the study (paper Section 4.1).

    Attributes
    ----------
    conditions : tuple of Condition
    robustness_weight : float
        lambda in f1 = mu + lambda sigma.
    deviation : {"population", "sample"}
        Which standard deviation sigma is.
    rms_limit : float
        Upper limit of every condition's RMS acceleration [m/s^2].
    L2_min, L2_max : float
        Installation limits of the crank length [m].
    """

    conditions: tuple
    robustness_weight: float = 3.0
    deviation: str = "population"
    rms_limit: float = 25.0
    L2_min: float = 0.13
    L2_max: float = 0.19

    @classmethod
    def grid(cls, temperatures_C, frequencies_Hz, amplitude_m, **kw):
        """Settings over the full grid temperatures x frequencies (the paper's nine)."""
        conds = tuple(Condition(float(T), float(f), float(amplitude_m))
                      for T in temperatures_C for f in frequencies_Hz)
        return cls(conditions=conds, **kw)


@dataclass
class StudyResult:
    """Objectives of a batch of designs.

    Attributes
    ----------
    designs : ndarray, shape (n, 5)
    L2 : ndarray, shape (n,)
        Derived crank length [m] (NaN where the arm is too short).
    rides : RideResult
        One entry per design x condition, design-major (index i * n_cond + j).
    rms : ndarray, shape (n, n_cond)
        RMS acceleration per condition [m/s^2] (NaN where failed).
    f1, f2 : ndarray, shape (n,)
        Objectives (NaN where any condition failed).
    max_rms : ndarray, shape (n,)
        Largest per-condition RMS [m/s^2], the binding RMS constraint.
    status, message : ndarray of str, shape (n,)
        ``"ok"`` or ``"failed"`` per design, with the first failed condition's message.
    status_code : ndarray of int, shape (n,)
        The first failed condition's status code (:class:`~pipeline.model.ride.Status`; 0 when ok);
        ``reason`` is its name.
    feasible : ndarray of bool, shape (n,)
    """

    designs: np.ndarray
    conditions: tuple
    L2: np.ndarray
    rides: RideResult
    rms: np.ndarray
    f1: np.ndarray
    f2: np.ndarray
    max_rms: np.ndarray
    status: np.ndarray
    message: np.ndarray
    status_code: np.ndarray
    feasible: np.ndarray

    @property
    def reason(self):
        """Reason of each design's first failed condition (object array of str, ``""`` when ok)."""
        return reasons(self.status_code)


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


@dataclass(frozen=True)
class Objective:
    """A per-design response of the study, computed from the design's conditions.

    Attributes
    ----------
    name : str
        Column and metamodel name (``f1``); predictions are ``<name>_pred``.
    unit : str
        Plain-text unit (``m/s^2``).
    label : str
        Plain-text definition, without the unit (``f1 = mu_RMS + lambda sigma_RMS``).
    tex : str
        Matplotlib axis label, with the unit.
    description : str
        One sentence for tables and docs.
    compute : callable
        ``compute(rms, side_force, settings) -> ndarray (n,)``: ``rms`` the RMS
        body acceleration [m/s^2] and ``side_force`` the largest side force
        [N] per design and condition, both shape (n, n_cond).
    """

    name: str
    unit: str
    label: str
    tex: str
    description: str
    compute: Callable[[np.ndarray, np.ndarray, StudySettings], np.ndarray]


def _robust_rms(rms, side, settings):
    ddof = 0 if settings.deviation == "population" else 1
    return rms.mean(axis=1) + settings.robustness_weight * rms.std(axis=1, ddof=ddof)  # Section 4.1, f1


def _peak_side_force(rms, side, settings):
    return side.max(axis=1)  # Section 4.1, f2


def _max_rms(rms, side, settings):
    return rms.max(axis=1)  # the RMS constraint holds for every condition when it holds for the largest


#: The study's objectives, minimised (paper Section 4.1), in the order of the optimiser's F columns.
OBJECTIVES = (
    Objective("f1", "m/s^2", "f1 = mu_RMS + lambda sigma_RMS", r"$f_1 = \mu_{RMS} + \lambda\,\sigma_{RMS}$ [m/s$^2$]",
              "robust ride comfort: mean plus lambda deviations of the RMS body acceleration over the conditions",
              _robust_rms),
    Objective("f2", "N", "f2 = max |F_cs|", r"$f_2 = \max|F_{cs}|$ [N]",
              "largest side force on the cylinder wall over the conditions' steady-state windows",
              _peak_side_force),
)
#: The response the RMS constraint is checked on (max_rms <= rms_limit).
CONSTRAINT_RESPONSE = Objective("max_rms", "m/s^2", "max_rms = max a_RMS", r"$\max\, a_{RMS}$ [m/s$^2$]",
                                "largest per-condition RMS body acceleration (constraint: <= the RMS limit)",
                                _max_rms)
#: Every per-design response a metamodel is fitted to: the objectives, then the constraint response.
RESPONSES = OBJECTIVES + (CONSTRAINT_RESPONSE,)


def objectives(rms, side, settings: StudySettings):
    """The :data:`OBJECTIVES` per row (f1 = mean + lambda std of the RMS values, f2 = max side force).

    Returns
    -------
    tuple of ndarray, shape (n,)
        One array per objective, in :data:`OBJECTIVES` order.
    """
    return tuple(o.compute(rms, side, settings) for o in OBJECTIVES)


def evaluate_designs(designs, settings: StudySettings, params: ISUParameters, eos="bb",
                     ride_settings: RideSettings = RideSettings()) -> StudyResult:
    """Simulate every design under every condition and compute the study's objectives."""
    d = as_design_array(designs)
    n, nc = len(d), len(settings.conditions)
    T = np.array([c.temperature_C for c in settings.conditions])
    f = np.array([c.frequency_Hz for c in settings.conditions])
    A = np.array([c.amplitude_m for c in settings.conditions])
    rep = lambda col: np.repeat(d[:, col], nc)
    cases = build_cases(rep(0), rep(1), rep(2), rep(3), rep(4), np.tile(T, n), np.tile(f, n), np.tile(A, n),
                        params, eos=eos)
    rides = simulate_cases(cases, ride_settings)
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
    with np.errstate(invalid="ignore"):
        feasible = (all_ok & (max_rms <= settings.rms_limit)
                    & (L2 >= settings.L2_min) & (L2 <= settings.L2_max))
    return StudyResult(designs=d, conditions=settings.conditions, L2=L2, rides=rides, rms=rms, f1=f1, f2=f2,
                       max_rms=max_rms, status=status, message=message, status_code=status_code, feasible=feasible)
