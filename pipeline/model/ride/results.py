"""Settings and results of the ride simulation, and its status codes.

A simulation ends with a status code (:class:`Status`): ``OK``, a code for the
state the trajectory reached that the model cannot represent, ``NO_PERIODIC``
or ``INVALID_DESIGN`` (rejected by :func:`~pipeline.model.ride.build_cases`
before any integration). The code is data: tables group failures by its
``reason`` (the code's lower-case name); the message is text for people and is
never parsed back.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from enum import IntEnum

import numpy as np


class Status(IntEnum):
    """Status code of a simulation.

    The values are stored (``status_code`` of ``simulations.parquet``): add
    codes at the end, never renumber.
    """

    OK = 0
    ARM_VERTICAL = 1
    ROD_OPEN = 2
    GAS_VOLUME = 3
    GAS_TABLE = 4
    NO_PERIODIC = 5
    INVALID_DESIGN = 6

    @property
    def reason(self):
        """The code's lower-case name, ``""`` for OK."""
        return "" if self is Status.OK else self.name.lower()


# Plain ints for the compiled kernel (numba freezes them as constants).
OK = int(Status.OK)
ARM_VERTICAL = int(Status.ARM_VERTICAL)
ROD_OPEN = int(Status.ROD_OPEN)
GAS_VOLUME = int(Status.GAS_VOLUME)
GAS_TABLE = int(Status.GAS_TABLE)
NO_PERIODIC = int(Status.NO_PERIODIC)
INVALID_DESIGN = int(Status.INVALID_DESIGN)

#: Messages of the codes the kernel and the driver set (build_cases writes its own).
STATUS_MESSAGES = {
    ARM_VERTICAL: "the trajectory takes the arm to the vertical (|x| >= L1), past the travel stops",
    ROD_OPEN: "the trajectory takes the crank where the connecting rod cannot close the loop (|h - L2 sin theta2| >= L3)",
    GAS_VOLUME: "the trajectory compresses the gas volume to zero",
    GAS_TABLE: "the gas leaves the reference equation of state's table",
    NO_PERIODIC: "no periodic steady state found",
}

STEP_ROUNDING = 1e-9  # Step counts are ceilings of ratios that may be a rounding error above an integer.

#: Reason of every code: ``REASONS[code]``.
REASONS = {int(s): s.reason for s in Status}


def reasons(codes):
    """Reason names (object array of str, ``""`` where OK) of an array of status codes."""
    return np.array([REASONS[int(c)] for c in np.ravel(codes)], dtype=object).reshape(np.shape(codes))


@dataclass(frozen=True)
class RideSettings:
    """Numerical settings of the ride simulation, and the starts of each condition.

    The defaults are measured (``benchmarks/step_size.py``: RMS, peaks and
    side force of 75 steady states, 16 of them on a stop, against a 0.125 ms
    reference). RK4 at the old 1 ms (at least 200 steps per period) was far
    more accurate than needed away from the stops and not accurate enough on
    them (RMS up to 3e-3 off: the damping ramp acts over 1 mm of travel).
    Now the steps that touch the ramp or straddle a stop's contact are
    taken in substeps of at most ``contact_step`` = 0.5 ms (0.75 ms exceeds
    1e-4), those on a stop past its ramp or across a reversal of the
    damper's stroke (F_c = c v|v| changes its coefficient there) in
    substeps of at most ``stiff_step`` = 2.5 ms (5 ms on the stop: side
    force 1.3e-3; at a reversal 2.5 ms is as accurate as 0.5 ms, unrefined
    the peaks err 1.7e-3), and the step is the
    largest that keeps every RMS within 1e-4 of the reference: 10 ms (RMS
    within 6e-5, peak acceleration 7e-4, side force 3e-4; 12 ms exceeds
    1e-4). The window is 2 orbits: its figures agree with 5 orbits' to
    4e-11 (one orbit misses the refinement of its first sample's peak).
    ``min_steps_per_period`` is only a floor for frequencies above 3 Hz.

    Attributes
    ----------
    max_step : float
        Largest RK4 step [s]; the step is the forcing period divided by
        ``max(min_steps_per_period, ceil(period / max_step))``.
    min_steps_per_period : int
        Fewest steps per forcing period.
    max_time : float
        Cap on the simulated time of the start from rest [s] (either reading).
    max_orbit : int
        Longest orbit searched, in forcing periods.
    window_orbits : int
        Whole orbits in the reporting window.
    rms_rtol : float
        Relative tolerance of the per-period RMS repeating with period k.
    state_tol : float
        Tolerance on the (extrapolated) distance of the phase-0 state from the
        periodic one, scaled by A and A 2 pi f.
    shooting : bool
        Use Newton shooting to land on the periodic state the trajectory approaches.
    shooting_trigger : float
        Scaled k-periodic residual below which shooting is tried.
    min_periods : int
        Periods integrated before any convergence check.
    contact_step : float
        Largest substep [s] of an RK4 step that touches a stop's damping ramp
        or straddles a stop's contact (:mod:`.stepping`); a value of at
        least the step turns this refinement off.
    stiff_step : float
        Largest substep [s] of an RK4 step that touches a stop past its ramp
        or straddles a reversal of the damper's stroke.
    start_travel : tuple of float
        Wheel travel of the starts at phase 0 (MODEL.md section 6.1), as
        fractions of the travel to the stop on that side, in -1..1: -1 is full
        rebound (w0 = L_RE), 0.5 half-way to full jounce (w0 = L_JA / 2).
        Must contain 0 (the start from rest).
    start_velocity : tuple of float
        Body velocity x_s'(0) of the starts [m/s]; must contain 0. Every
        travel is combined with every velocity; x_s(0) = -w0.
    start_max_time : float
        Cap on the simulated time of every start but the start from rest [s].
    early_assignment : bool
        Let a start that comes near an orbit already found for its condition
        stop and be assigned to it (:mod:`.assignment`). Off by default: it
        saves about 7 % of the worst reading's work, and on the first 200
        designs of the paper's sample it changed the orbits or basin shares
        of 2 of the 1,800 conditions (chaotic starts near a period-doubling
        cascade, assigned to a period-8 orbit they pass near, which without
        it stay non-periodic to their cap or find its neighbour); on the
        tests' designs the orbits and basin shares are the same.
    law_table : bool
        Read the linkage's part of the force law (gas spring, motion ratio,
        force ratios: functions of the travel alone) from a cubic spline per
        design and temperature, exact to 1e-9 (:mod:`.law_table`), instead of
        evaluating it at every RK4 stage. A smooth step takes 0.18 us
        instead of 0.30 us (0.52 us with the exact law as a call, its form
        off the table); periodic orbits agree with the exact law's to 1e-7
        (tests/unit/test_law_table.py).
    """

    max_step: float = 1e-2
    min_steps_per_period: int = 32
    max_time: float = 300.0
    max_orbit: int = 8
    window_orbits: int = 2
    rms_rtol: float = 1e-4
    state_tol: float = 1e-6
    shooting: bool = True
    shooting_trigger: float = 2e-2
    min_periods: int = 4
    contact_step: float = 5e-4
    stiff_step: float = 2.5e-3
    start_travel: tuple = (-1.0, -0.5, 0.0, 0.25, 0.5)
    start_velocity: tuple = (-0.5, 0.0, 0.5)
    start_max_time: float = 150.0
    early_assignment: bool = False
    law_table: bool = True

    def __post_init__(self):
        object.__setattr__(self, "start_travel", tuple(float(x) for x in self.start_travel))
        object.__setattr__(self, "start_velocity", tuple(float(x) for x in self.start_velocity))
        checks = {
            "max_step": self.max_step > 0,
            "min_steps_per_period": self.min_steps_per_period >= 8,
            "max_time": self.max_time > 0,
            "max_orbit": 1 <= self.max_orbit <= 32,
            "window_orbits": self.window_orbits >= 1,
            "rms_rtol": 0 < self.rms_rtol < 1,
            "state_tol": 0 < self.state_tol < 1,
            "shooting_trigger": self.shooting_trigger > 0,
            "min_periods": self.min_periods >= 2,
            "start_max_time": self.start_max_time > 0,
            "contact_step": self.contact_step > 0,
            "stiff_step": self.stiff_step > 0,
        }
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"ride setting {name}={getattr(self, name)!r} is out of range")
        for name, allowed in (("start_travel", "fractions in -1..1"), ("start_velocity", "finite velocities [m/s]")):
            v = getattr(self, name)
            if (0.0 not in v or len(set(v)) != len(v) or not all(np.isfinite(v))
                    or (name == "start_travel" and not all(-1.0 <= x <= 1.0 for x in v))):
                raise ValueError(f"ride setting {name}={v!r}: must be distinct {allowed}, 0 among them "
                                 f"(the start from rest)")

    def substeps_per_step(self, frequency, substep=None):
        """Substeps of a refined step at ``frequency`` [Hz] (int array, 1: no refinement).

        ``substep`` is the largest substep [s], default ``contact_step``.
        """
        step = 1.0 / (np.asarray(frequency, dtype=float) * self.steps_per_period(frequency))
        h = self.contact_step if substep is None else substep
        return np.maximum(np.ceil(step / h - STEP_ROUNDING), 1).astype(np.int64)

    def start_states(self, L_JA, L_RE):
        """The grid of starts: (w0 [m], x_s'(0) [m/s]) arrays, travel-major, and the index of the start from rest.

        Parameters
        ----------
        L_JA, L_RE : float
            Travel to full jounce (> 0) and full rebound (< 0) [m].
        """
        frac = np.array(self.start_travel)
        w0 = np.where(frac < 0, -frac * L_RE, frac * L_JA)
        W, V = np.meshgrid(w0, np.array(self.start_velocity), indexing="ij")
        rest = int(np.flatnonzero((W.ravel() == 0.0) & (V.ravel() == 0.0))[0])
        return W.ravel(), V.ravel(), rest

    def steps_per_period(self, frequency):
        """RK4 steps per forcing period at ``frequency`` [Hz] (int array)."""
        f = np.asarray(frequency, dtype=float)
        per_step = np.ceil(1.0 / (f * self.max_step) - STEP_ROUNDING)  # 1 Hz at 10 ms: 100 steps, not 101
        return np.maximum(self.min_steps_per_period, per_step).astype(np.int64)


class PerSimulation:
    """What a dataclass of per-simulation arrays with ``status`` and ``status_code`` fields has: its
    length, the reason of each code and a selection of its entries (RideResult, the terrain's RoadRuns)."""

    def __len__(self):
        return len(self.status)

    @property
    def reason(self):
        """Reason of each simulation (object array of str): the code's lower-case name, ``""`` when ok."""
        return reasons(self.status_code)

    def take(self, idx):
        """The entries ``idx`` (int or bool array) as a new result of the same class."""
        return type(self)(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})


RESULT_FIELDS = ("rms_acceleration", "peak_acceleration", "max_side_force", "travel_min",
                 "travel_max", "stop_penetration", "stop_force_peak")


@dataclass
class RideResult(PerSimulation):
    """Result of a batch of ride simulations (one entry per simulation).

    Numbers are NaN where ``status`` is ``"failed"``; ``status_code`` says why
    (:class:`Status`, ``reason`` its name) and ``message`` says it in words.

    Attributes
    ----------
    status, message : ndarray of str
    status_code : ndarray of int
        :class:`Status` code (0 when ok).
    rms_acceleration, peak_acceleration : ndarray
        RMS (Eq. 37) and peak |x_s''| over the window [m/s^2].
    max_side_force : ndarray
        Peak |F_cs| over the window [N].
    travel_min, travel_max : ndarray
        Extremes of the wheel travel w [m].
    stop_penetration, stop_force_peak : ndarray
        Largest travel past a stop [m] and peak stop force [N].
    orbit_periods : ndarray of int
        Orbit length k in forcing periods (0 for a non-periodic steady state
        and when failed).
    settle_time : ndarray
        Simulated time before the window starts [s] (a non-periodic run's
        length; an early-assigned start's time of assignment).
    method : ndarray of str
        How the steady state was found: ``"forward"``, ``"shooting"``,
        ``"assigned"`` (early assignment to an orbit another start found) or
        ``"non_periodic"`` (none within the cap: figures over the last periods).
    periodic_state : ndarray, shape (n, 2)
        State (x_s [m], x_s' [m/s]) at phase 0 at the start of the window
        (of the last periods read, when non-periodic).
    """

    status: np.ndarray
    status_code: np.ndarray
    message: np.ndarray
    rms_acceleration: np.ndarray
    peak_acceleration: np.ndarray
    max_side_force: np.ndarray
    travel_min: np.ndarray
    travel_max: np.ndarray
    stop_penetration: np.ndarray
    stop_force_peak: np.ndarray
    orbit_periods: np.ndarray
    settle_time: np.ndarray
    method: np.ndarray
    periodic_state: np.ndarray

    def to_dict(self, i):
        """Entry i as a dict of plain Python values (with its ``reason``)."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)[i]
            out[f.name] = v.tolist() if isinstance(v, np.ndarray) else (v.item() if hasattr(v, "item") else v)
        out["reason"] = REASONS[out["status_code"]]
        return out
