"""Runs of the ride model on ISO 8608 roads: settings, one run per design x condition x road (MODEL.md section 9).

:func:`simulate_roads` packs the runs into the sinusoid study's parameter rows
(:func:`~..ride.build_cases`, with ``AMP = OMEGA = 1`` so the force law reads
the road's q and q', :mod:`.kernel`), builds one road table per class and
seed (:func:`~.road.road_table`), runs the compiled kernel and returns a
:class:`RoadRuns` with a status and a message per run, as
:class:`~..ride.RideResult` does: a failed run is data, never a silent NaN
(its numbers are NaN and its status says why).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..parameters import ISUParameters
from ..ride.cases import build_cases
from ..ride.columns import C_AMP, C_OMEGA
from ..ride.results import INVALID_DESIGN, OK, STATUS_MESSAGES, PerSimulation
from . import kernel as _k
from .road import check_class, road_table
from .weighting import MIN_RATE, wk_sos

ROAD_MARGIN = 1.0  # Road [m] tabulated past the farthest point a run reaches.
ROAD_CACHE = 16  # Road tables kept per process (~13 MB each at 1,050 m): a batch's roads are the next batch's.
#: Starts of a run, at rest at t = 0: the static position on the road (x_s = z(0), w = 0; MODEL.md 9) or
#: over level ground (x_s = 0, w = z(0)).
STARTS = ("static", "level")
MAX_STEP = 2.5e-3  # Largest RK4 step [s]: RideSettings.stiff_step, accurate on a stop past its ramp.


@dataclass(frozen=True)
class TerrainSettings:
    """Numerical settings of a run on a road (MODEL.md section 9).

    The Wk filter samples x_s'' at ``sample_rate`` (at least 2 kHz,
    :data:`~.weighting.MIN_RATE`); the RK4 step is ``samples_per_step``
    sampling intervals (default 4: 2 ms, 12 steps a cycle of the road's
    highest frequency n_hi v = 42 Hz at 15 m/s), the samples inside a step
    read off the step's cubic Hermite interpolant (:mod:`.kernel`). Against
    solve_ivp (RK45, rtol 1e-9, exact sum of cosines, 1 s + 3 s runs of the
    baseline and the paper's optimum on D at 15 m/s and E at 10 m/s): RMS of
    x_s'' within 5e-6, a_w within 2e-5 off the stops (1 ms: 1e-6, 7e-7); on a
    stop 1.0e-4 and 1.9e-4, as at 0.5 ms (the contact's substeps set it).
    Twice the work at 1 ms, four times at 0.5 ms. A step
    that touches a stop's damping ramp or straddles a stop's contact is redone
    in its sampling intervals (at most 0.5 ms, the substep the sinusoid study
    measured as accurate there: RideSettings.contact_step); the step stays
    within the 2.5 ms that study measured on a stop past its ramp and across a
    reversal of the damper's stroke (RideSettings.stiff_step). Measured
    against solve_ivp (RK45, rtol 1e-9) on the exact sum of cosines: README,
    "Ride on terrain".

    Attributes
    ----------
    sample_rate : float
        Sampling rate of the Wk filter [Hz], at least MIN_RATE.
    samples_per_step : int
        Samples per RK4 step; the step is samples_per_step / sample_rate <= MAX_STEP [s].
    t_settle, t_window : float
        Settling time and reporting window [s].
    law_table : bool
        Read the linkage's part of the law from its spline table (:mod:`..ride.law_table`).
    start : {"static", "level"}
        :data:`STARTS`: MODEL.md's static position on the road, or x_s(0) = 0. A calm design's figures
        hardly depend on it; a design that rides its stops reads differently (a chaotic window).
    """

    sample_rate: float = MIN_RATE
    samples_per_step: int = 4
    t_settle: float = 10.0
    t_window: float = 60.0
    law_table: bool = True
    start: str = "static"

    def __post_init__(self):
        if self.start not in STARTS:
            raise ValueError(f"terrain setting start={self.start!r}: allowed {', '.join(STARTS)}")
        checks = {"sample_rate": self.sample_rate >= MIN_RATE,
                  "samples_per_step": (self.samples_per_step == int(self.samples_per_step) and self.samples_per_step >= 1
                                       and self.samples_per_step / self.sample_rate <= MAX_STEP * (1 + 1e-9)),
                  "t_settle": self.t_settle >= 0, "t_window": self.t_window > 0}
        hints = {"sample_rate": f" (at least {MIN_RATE:g} Hz)",
                 "samples_per_step": f" (an integer >= 1, the step samples_per_step / sample_rate <= {MAX_STEP:g} s)"}
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"terrain setting {name}={getattr(self, name)!r} is out of range{hints.get(name, '')}")

    @property
    def step(self):
        """RK4 step [s]."""
        return self.samples_per_step / self.sample_rate

    @property
    def steps(self):
        """(settling steps, window steps)."""
        return int(round(self.t_settle / self.step)), max(int(round(self.t_window / self.step)), 1)


#: Figures of a run and of a pooled condition, in the order of ``isu evaluate --road``'s output.
FIGURE_NAMES = ("rms_acceleration", "weighted_rms_acceleration", "vdv", "peak_acceleration", "max_side_force",
                "travel_min", "travel_max", "stop_penetration", "stop_time_share")


@dataclass
class RoadRuns(PerSimulation):
    """Runs on roads, one entry per run.

    Attributes
    ----------
    status, message : ndarray of str
        ``"ok"`` or ``"failed"``, and why.
    status_code : ndarray of int
        :class:`~..ride.Status` code (0 when ok).
    rms_acceleration, weighted_rms_acceleration : ndarray
        RMS of x_s'' and a_w (ISO 2631-1 Wk) over the window [m/s^2].
    vdv : ndarray
        Vibration dose value of a_w over the window [m/s^1.75].
    peak_acceleration, max_side_force : ndarray
        Peak |x_s''| [m/s^2] and |F_cs| [N] over the window.
    travel_min, travel_max, stop_penetration : ndarray
        Wheel-travel extremes and the largest travel past a stop [m].
    stop_time_share : ndarray
        Share of the window on a stop [-].
    """

    status: np.ndarray
    status_code: np.ndarray
    message: np.ndarray
    rms_acceleration: np.ndarray
    weighted_rms_acceleration: np.ndarray
    vdv: np.ndarray
    peak_acceleration: np.ndarray
    max_side_force: np.ndarray
    travel_min: np.ndarray
    travel_max: np.ndarray
    stop_penetration: np.ndarray
    stop_time_share: np.ndarray


def terrain_cases(L1, L3, Dz, Dd, n, temperature_C, params, eos="bb", law_table=True):
    """The sinusoid study's parameter rows with ``AMP = OMEGA = 1``: the force law then reads (q [m], q' [m/s])."""
    cases = build_cases(L1, L3, Dz, Dd, n, temperature_C, 1.0, 1.0, params, eos=eos, law_table=law_table)
    cases.P[:, C_AMP] = 1.0
    cases.P[:, C_OMEGA] = 1.0
    return cases


def simulate_roads(L1, L3, Dz, Dd, n, temperature_C, speed, road_class, seed, params: ISUParameters,
                   settings: TerrainSettings = TerrainSettings(), eos="bb", integrator=None) -> RoadRuns:
    """One run per element (all arguments broadcast): the ride on road ``(road_class, seed)`` at ``speed``.

    Parameters
    ----------
    L1, L3, Dz, Dd, n : array_like
        Design [m, m, m, m, count].
    temperature_C, speed : array_like
        Ambient temperature [degC] and vehicle speed [m/s] (> 0).
    road_class, seed : array_like of str, int
        ISO 8608 class and the road's seed (:func:`~.road.phases`).
    params : ISUParameters
    settings : TerrainSettings
    eos : str
    integrator : TerrainIntegrator, optional
        The kernels (default the ISU's, :data:`~.kernel.ISU_TERRAIN`).
    """
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (L1, L3, Dz, Dd, n, temperature_C, speed)),
                                 np.asarray(road_class, dtype=object), np.asarray(seed))
    L1, L3, Dz, Dd, n, T, v, cls, sd = (a.ravel() for a in arrays)
    cases = terrain_cases(L1, L3, Dz, Dd, n, T, params, eos=eos, law_table=settings.law_table)
    return run_cases(cases, v, cls, sd, settings, integrator)


def run_cases(cases, speed, road_class, seed, settings: TerrainSettings = TerrainSettings(), integrator=None) -> RoadRuns:
    """The runs of parameter rows already built (:func:`terrain_cases`, or a test's own law's rows).

    Parameters
    ----------
    cases : Cases
        One row per run, ``AMP = OMEGA = 1``.
    speed, road_class, seed : array_like, shape (m,)
        Speed [m/s] (> 0), ISO 8608 class and road seed of each run.
    settings : TerrainSettings
    integrator : TerrainIntegrator, optional
        The kernels (default the ISU's, :data:`~.kernel.ISU_TERRAIN`).
    """
    m = len(cases.P)
    v = np.broadcast_to(np.asarray(speed, dtype=float), (m,))
    cls = np.array([check_class(c) for c in np.broadcast_to(np.asarray(road_class, dtype=object), (m,))], dtype=object)
    sd = np.broadcast_to(np.asarray(seed), (m,)).astype(int)
    if np.any(~(v > 0)):
        raise ValueError(f"speed must be > 0 m/s, got {v[~(v > 0)][0]!r}")
    n_settle, n_window = settings.steps
    t_end = (n_settle + n_window + 1) * settings.step
    keys = sorted(set(zip(cls, sd)))
    tabs = [_road_table(c, int(s), float(v[(cls == c) & (sd == s)].max() * t_end + ROAD_MARGIN)) for c, s in keys]
    roads = np.zeros((len(tabs), max(len(t.values) for t in tabs), 3))
    for r, t in enumerate(tabs):
        roads[r, :len(t.values)] = t.values
    road_of = np.array([keys.index((c, s)) for c, s in zip(cls, sd)], dtype=np.int64)
    status = np.where(cases.status == "ok", OK, INVALID_DESIGN).astype(np.int64)
    fig = np.full((m, _k.N_FIG), np.nan)
    kern = integrator or _k.ISU_TERRAIN
    kern.run(cases.P, cases.tables, roads, road_of, v, tabs[0].spacing, settings.step, int(settings.samples_per_step),
             n_settle, n_window, wk_sos(settings.sample_rate), settings.start == "level", fig, status)
    return _runs(fig, status, cases.message)


@lru_cache(maxsize=ROAD_CACHE)
def _road_table(road_class, seed, length):
    """:func:`~.road.road_table`, kept: building one costs about 0.1 s, a tenth of a batch's runs' time."""
    return road_table(road_class, seed, length)


def _runs(fig, status, design_message):
    """RoadRuns from the kernel's figures and codes (NaN and the code's message where a run failed)."""
    ok = status == OK
    fig[~ok] = np.nan
    message = np.array([design_message[i] if c == INVALID_DESIGN else STATUS_MESSAGES.get(int(c), "")
                        for i, c in enumerate(status)], dtype=object)
    message[ok] = ""
    with np.errstate(invalid="ignore"):
        cols = {"rms_acceleration": np.sqrt(fig[:, _k.G_MEANSQ]), "weighted_rms_acceleration": np.sqrt(fig[:, _k.G_AW2]),
                "vdv": fig[:, _k.G_VDV4] ** 0.25, "peak_acceleration": fig[:, _k.G_PEAK],
                "max_side_force": fig[:, _k.G_SIDE], "travel_min": fig[:, _k.G_WMIN], "travel_max": fig[:, _k.G_WMAX],
                "stop_penetration": fig[:, _k.G_PEN], "stop_time_share": fig[:, _k.G_ONSTOP]}
    return RoadRuns(status=np.where(ok, "ok", "failed").astype(object), status_code=status, message=message, **cols)
