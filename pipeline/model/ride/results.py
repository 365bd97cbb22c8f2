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

#: Reason of every code: ``REASONS[code]``.
REASONS = {int(s): s.reason for s in Status}


def reasons(codes):
    """Reason names (object array of str, ``""`` where OK) of an array of status codes."""
    return np.array([REASONS[int(c)] for c in np.ravel(codes)], dtype=object).reshape(np.shape(codes))


@dataclass(frozen=True)
class RideSettings:
    """Numerical settings of the ride simulation.

    Attributes
    ----------
    max_step : float
        Largest RK4 step [s]; the step is the forcing period divided by
        ``max(min_steps_per_period, ceil(period / max_step))``.
    min_steps_per_period : int
        Fewest steps per forcing period.
    max_time : float
        Cap on the simulated time before a simulation is ``failed`` [s].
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
    """

    max_step: float = 1e-3
    min_steps_per_period: int = 200
    max_time: float = 300.0
    max_orbit: int = 8
    window_orbits: int = 5
    rms_rtol: float = 1e-4
    state_tol: float = 1e-6
    shooting: bool = True
    shooting_trigger: float = 2e-2
    min_periods: int = 4

    def __post_init__(self):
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
        }
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"ride setting {name}={getattr(self, name)!r} is out of range")

    def steps_per_period(self, frequency):
        """RK4 steps per forcing period at ``frequency`` [Hz] (int array)."""
        f = np.asarray(frequency, dtype=float)
        return np.maximum(self.min_steps_per_period, np.ceil(1.0 / (f * self.max_step))).astype(np.int64)


RESULT_FIELDS = ("rms_acceleration", "peak_acceleration", "max_side_force", "travel_min",
                 "travel_max", "stop_penetration", "stop_force_peak")


@dataclass
class RideResult:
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
        Orbit length k in forcing periods (0 when failed).
    settle_time : ndarray
        Simulated time before the window starts [s].
    method : ndarray of str
        ``"forward"`` or ``"shooting"``: how the periodic state was found.
    periodic_state : ndarray, shape (n, 2)
        State (x_s [m], x_s' [m/s]) at phase 0 at the start of the window.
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

    def __len__(self):
        return len(self.status)

    @property
    def reason(self):
        """Reason of each simulation (object array of str): the code's lower-case name, ``""`` when ok."""
        return reasons(self.status_code)

    def to_dict(self, i):
        """Entry i as a dict of plain Python values (with its ``reason``)."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)[i]
            out[f.name] = v.tolist() if isinstance(v, np.ndarray) else (v.item() if hasattr(v, "item") else v)
        out["reason"] = REASONS[out["status_code"]]
        return out
