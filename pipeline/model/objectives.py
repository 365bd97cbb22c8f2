"""The study's conditions, objectives and constraints, and the readings of its results (paper Section 4.1,
MODEL.md section 7).

:class:`StudySettings` holds the conditions (temperature x frequency at one
amplitude), the reading of a condition's steady states (:data:`ORBIT_CHOICES`)
and the constraints' limits; :data:`OBJECTIVES` the study's objectives, minimised:

- f1 = mu_RMS + lambda sigma_RMS over the conditions (lambda = 3; sigma the
  population deviation by default), of the worst orbit's RMS per condition;
- f2 = max |F_cs| over the conditions' steady-state windows, every orbit found;

and :data:`CONSTRAINT_RESPONSE` the largest per-condition RMS, on which the
constraint a_RMS(v, T, f) <= 25 m/s^2 is checked (with 0.13 m <= L2(v) <= 0.19 m).
:class:`StudyResult` holds a batch's objectives and steady states, and reads
them again: on the orbit the start from rest reached
(:meth:`~StudyResult.from_rest_reading`), per non-periodic entry, per violated
constraint. :func:`~.study.evaluate_designs` computes it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .ride import OrbitTable, RideResult, StartTable, reasons

#: The readings of a condition's steady states (MODEL.md section 7).
ORBIT_CHOICES = ("worst", "from_rest")
WORST_DIFFERS_RTOL = 1e-3  # The worst orbit's RMS differs from the rest start's by more than this, relative.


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
    orbit : {"worst", "from_rest"}
        Which steady state a condition is read on (:data:`ORBIT_CHOICES`):
        the envelope over every orbit the grid of starts reaches, or the one
        the start from rest reaches.
    """

    conditions: tuple
    robustness_weight: float = 3.0
    deviation: str = "population"
    rms_limit: float = 25.0
    L2_min: float = 0.13
    L2_max: float = 0.19
    orbit: str = "worst"

    def __post_init__(self):
        if self.orbit not in ORBIT_CHOICES:
            raise ValueError(f"study setting orbit={self.orbit!r}: allowed {', '.join(ORBIT_CHOICES)}")
        if self.deviation not in ("population", "sample"):
            raise ValueError(f"study setting deviation={self.deviation!r}: allowed population, sample")

    @classmethod
    def grid(cls, temperatures_C, frequencies_Hz, amplitude_m, **kw):
        """Settings over the full grid temperatures x frequencies (the paper's nine)."""
        conds = tuple(Condition(float(T), float(f), float(amplitude_m))
                      for T in temperatures_C for f in frequencies_Hz)
        return cls(conditions=conds, **kw)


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


@dataclass
class StudyResult:
    """Objectives of a batch of designs.

    Attributes
    ----------
    designs : ndarray, shape (n, 5)
    L2 : ndarray, shape (n,)
        Derived crank length [m] (NaN where the arm is too short).
    rides : RideResult
        One entry per design x condition, design-major (index i * n_cond + j):
        with ``orbit="worst"`` the envelope over the condition's orbits
        (:data:`~pipeline.model.ride.ENVELOPE`; failed only when every start
        failed), with ``"from_rest"`` the start from rest's result.
    rms : ndarray, shape (n, n_cond)
        RMS acceleration per condition [m/s^2] (NaN where failed): the worst orbit's.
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
    orbit : str
        The reading (:data:`ORBIT_CHOICES`).
    n_orbits, n_starts, n_failed_starts : ndarray of int, shape (n, n_cond)
        Distinct steady states found per condition (a non-periodic entry
        counts as one), starts run, and starts that left the reach.
    worst_differs : ndarray of bool, shape (n,)
        In some condition the worst orbit's RMS differs from the start from
        rest's by more than :data:`WORST_DIFFERS_RTOL` (relative), or the
        start from rest failed where another start did not.
    orbits : OrbitTable
        Every distinct steady state of every design x condition, worst first per condition.
    starts : StartTable
        Every start, with the index into ``orbits`` of the orbit it reached.
    rest_orbit : ndarray of int, shape (n, n_cond)
        Index into ``orbits`` of the orbit the start from rest reached (-1 when it failed).
    rest_rms : ndarray, shape (n, n_cond)
        RMS of the start from rest's steady state [m/s^2] (NaN when it failed).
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
    orbit: str
    n_orbits: np.ndarray
    n_starts: np.ndarray
    n_failed_starts: np.ndarray
    worst_differs: np.ndarray
    orbits: OrbitTable
    starts: StartTable
    rest_orbit: np.ndarray
    rest_rms: np.ndarray
    settings: StudySettings

    @property
    def reason(self):
        """Reason of each design's first failed condition (object array of str, ``""`` when ok)."""
        return reasons(self.status_code)

    def from_rest_reading(self):
        """The paper's reading of a worst-reading result: each condition read on the orbit the start from rest
        reached (the start from rest is one of the grid's, run with the same cap as in a from-rest study).

        Returns
        -------
        dict of ndarray
            ``rms`` [m/s^2], ``side`` [N] (n, n_cond), NaN where the start from rest failed; ``stop`` (the
            orbit rides a travel stop) and ``ok`` (n, n_cond) bool; ``f1``, ``f2``, ``max_rms`` (n,), NaN
            where it failed in some condition; ``feasible`` (n,).
        """
        settings = self.settings
        o, k = self.orbits, self.rest_orbit
        ok = k >= 0
        pick = lambda a: np.where(ok, a[np.maximum(k, 0)], np.nan) if len(a) else np.full(k.shape, np.nan)
        rms, side, stop = pick(o.rms_acceleration), pick(o.max_side_force), pick(o.stop_penetration) > 0
        all_ok = ok.all(axis=1)
        f1, f2 = (np.where(all_ok, v, np.nan) for v in objectives(rms, side, settings))
        max_rms = np.where(all_ok, rms.max(axis=1), np.nan)
        L2 = self.L2
        with np.errstate(invalid="ignore"):
            feasible = all_ok & (max_rms <= settings.rms_limit) & (L2 >= settings.L2_min) & (L2 <= settings.L2_max)
        return {"rms": rms, "side": side, "stop": stop, "ok": ok, "f1": f1, "f2": f2, "max_rms": max_rms,
                "feasible": feasible}

    def reading_orbits(self, orbit=None):
        """Index into ``orbits`` of the entry each condition's RMS is read from, (n, n_cond) int, -1 where none.

        ``orbit`` (default: this result's reading) ``"worst"``: the worst orbit (the condition's first entry);
        ``"from_rest"``: the one the start from rest reached (:attr:`rest_orbit`).
        """
        orbit = self.orbit if orbit is None else orbit
        if orbit == "from_rest":
            return self.rest_orbit
        n, nc = len(self.designs), len(self.conditions)
        o = self.orbits
        out = np.full(n * nc, -1, dtype=np.int64)
        key = o.design * nc + o.condition
        _, first = np.unique(key, return_index=True)
        out[key[first]] = first
        return out.reshape(n, nc)

    def f1_nonperiodic(self, orbit=None):
        """Whether f1 of each design rests on a non-periodic entry, and how loosely (MODEL.md 6.1: a chaotic
        window's RMS is only defined to a few per cent).

        Returns
        -------
        nonperiodic : ndarray of bool, shape (n,)
            Some condition's RMS, in the reading ``orbit`` (default: this result's), comes from a
            non-periodic entry (orbit length 0) (of the conditions that ran, also where f1 is NaN).
        rms_spread_max : ndarray, shape (n,)
            The largest ``rms_spread`` of the conditions' reading entries [m/s^2] (0.0 when every one is a
            periodic orbit; NaN when no condition ran).
        """
        k = self.reading_orbits(orbit)
        ok = k >= 0
        o = self.orbits
        periods = np.where(ok, o.orbit_periods[np.maximum(k, 0)], -1) if len(o) else np.full(k.shape, -1)
        spread = np.where(ok, o.rms_spread[np.maximum(k, 0)], np.nan) if len(o) else np.full(k.shape, np.nan)
        spread_max = np.where(ok.any(axis=1), np.where(ok, spread, -np.inf).max(axis=1), np.nan)
        return (periods == 0).any(axis=1), spread_max

    def failed_start_reasons(self, i, j):
        """Reasons of the failed starts of design i at condition j, most common first (e.g. ``["arm_vertical"]``)."""
        from .ride import reasons

        s = self.starts
        codes = s.status_code[(s.design == i) & (s.condition == j) & (s.orbit < 0)]
        names, counts = np.unique(reasons(codes).astype(str), return_counts=True)
        return [str(n) for n in names[np.argsort(-counts, kind="stable")]]

    def violations(self, i):
        """Why design i is infeasible: one entry per failed constraint (empty when feasible).

        Returns
        -------
        list of dict
            ``constraint`` (``L2_min``, ``L2_max``, ``rms_limit``, ``failed_start``,
            ``condition_failed``), ``value``, ``limit``, ``message``; the per-condition ones also
            the condition's ``temperature_C``, ``frequency_Hz``, ``amplitude_m`` and, for
            ``rms_limit``, ``orbit`` (its index in the condition's orbits, 0 = the largest RMS).
            ``isu evaluate --json`` reports exactly this list.
        """
        st, out = self.settings, []
        L2 = float(self.L2[i])
        if L2 == L2 and L2 < st.L2_min:
            out.append({"constraint": "L2_min", "value": L2, "limit": st.L2_min,
                        "message": f"L2 = {L2:.5f} m < {st.L2_min:g} m"})
        if L2 == L2 and L2 > st.L2_max:
            out.append({"constraint": "L2_max", "value": L2, "limit": st.L2_max,
                        "message": f"L2 = {L2:.5f} m > {st.L2_max:g} m"})
        nc = len(self.conditions)
        for j, c in enumerate(self.conditions):
            where = {"temperature_C": c.temperature_C, "frequency_Hz": c.frequency_Hz, "amplitude_m": c.amplitude_m}
            at = f"{c.temperature_C:g} degC, {c.frequency_Hz:g} Hz, {c.amplitude_m:g} m"
            k = i * nc + j
            if self.rides.status[k] != "ok":
                out.append({"constraint": "condition_failed", "value": None, "limit": None, **where,
                            "message": f"{at}: failed: {self.rides.message[k]}"})
                continue
            rms = self.orbits.rms_acceleration[self.orbits.of(i, j)]
            for o, value in enumerate(rms):
                if value > st.rms_limit:
                    of = f" (orbit {o + 1} of {len(rms)})" if len(rms) > 1 else ""
                    out.append({"constraint": "rms_limit", "value": float(value), "limit": st.rms_limit, **where,
                                "orbit": o, "message": f"RMS = {value:.4g} m/s^2 > {st.rms_limit:g} m/s^2 at {at}{of}"})
            failed = int(self.n_failed_starts[i, j])
            if self.orbit == "worst" and failed:
                why = ", ".join(self.failed_start_reasons(i, j))
                out.append({"constraint": "failed_start", "value": failed, "limit": 0, **where,
                            "message": f"{failed} of {int(self.n_starts[i, j])} starts failed at {at} ({why})"})
        return out
