"""The terrain study's figures and objectives for a batch of designs, and the ride-limiting speed (MODEL.md section 9).

For designs v = [L1, L3, Dz, Dd, n] and the conditions T0 x v on one ISO 8608
class (default class D, 20/70/120 degC x 5/10/15 m/s), each condition run on S
roads (default seeds 1, 2, 3) and its figures pooled over them
(:func:`pool_roads`):

- f1 = mu + lambda sigma of a_w (ISO 2631-1 weighted RMS) over the conditions
  (lambda = 3, sigma the population deviation by default, as the sinusoid study);
- f2 = the peak |F_cs| over every condition and road;
- feasible when 0.13 <= L2 <= 0.19 m and no run failed.

Beside it, not optimised: the ride-limiting speed (:func:`ride_limit`), the
highest speed on a class (default E) at which a_w stays at or below a limit
(default 1.0 m/s^2), on a grid of speeds with linear interpolation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..parameters import ISUParameters
from ..study import as_design_array, crank_length_of
from .road import check_class
from .runs import FIGURE_NAMES, RoadRuns, TerrainSettings, simulate_roads

DEVIATIONS = ("population", "sample")
#: How each figure pools over the roads of a condition (MODEL.md section 9).
POOLING = {"rms_acceleration": "rms", "weighted_rms_acceleration": "rms", "vdv": "fourth", "peak_acceleration": "max",
           "max_side_force": "max", "travel_min": "min", "travel_max": "max", "stop_penetration": "max",
           "stop_time_share": "mean"}


@dataclass(frozen=True)
class TerrainCondition:
    """One condition of the terrain study: ambient temperature [degC], speed [m/s], ISO 8608 class."""

    temperature_C: float
    speed_m_s: float
    road_class: str


@dataclass(frozen=True)
class TerrainStudySettings:
    """Conditions, objectives, constraints and the ride-limit rule of the terrain study (MODEL.md section 9).

    Attributes
    ----------
    road_class : str
        ISO 8608 class of the study's conditions.
    speeds, temperatures_C : tuple of float
        Speeds [m/s] and ambient temperatures [degC]; the conditions are every pair (temperature-major).
    seeds : tuple of int
        One road per seed (:func:`~.road.phases`).
    robustness_weight : float
        lambda in f1 = mu + lambda sigma.
    deviation : {"population", "sample"}
    L2_min, L2_max : float
        Installation limits of the crank length [m].
    limit_class : str
        ISO 8608 class of the ride-limiting speed.
    limit : float
        a_w limit of the ride-limiting speed [m/s^2].
    limit_speeds : tuple of float
        Grid of speeds of the ride-limiting speed [m/s], increasing.
    limit_temperature_C : float
        Ambient temperature of the ride-limiting speed [degC].
    """

    road_class: str = "D"
    speeds: tuple = (5.0, 10.0, 15.0)
    temperatures_C: tuple = (20.0, 70.0, 120.0)
    seeds: tuple = (1, 2, 3)
    robustness_weight: float = 3.0
    deviation: str = "population"
    L2_min: float = 0.13
    L2_max: float = 0.19
    limit_class: str = "E"
    limit: float = 1.0
    limit_speeds: tuple = tuple(float(v) for v in range(2, 21, 2))
    limit_temperature_C: float = 20.0

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)
        set_("road_class", check_class(self.road_class))
        set_("limit_class", check_class(self.limit_class))
        for name in ("speeds", "temperatures_C", "limit_speeds"):
            set_(name, tuple(float(x) for x in np.atleast_1d(getattr(self, name))))
        set_("seeds", tuple(int(s) for s in np.atleast_1d(self.seeds)))
        if not self.seeds:
            raise ValueError("terrain setting seeds=(): give at least one road seed")
        for name in ("speeds", "limit_speeds"):
            v = getattr(self, name)
            if not v or not all(x > 0 for x in v):
                raise ValueError(f"terrain setting {name}={v!r}: speeds must be > 0 m/s, at least one")
        if list(self.limit_speeds) != sorted(set(self.limit_speeds)):
            raise ValueError(f"terrain setting limit_speeds={self.limit_speeds!r}: must increase")
        if not self.temperatures_C or not all(t > -273.15 for t in self.temperatures_C):
            raise ValueError(f"terrain setting temperatures_C={self.temperatures_C!r}: above -273.15 degC, at least one")
        if self.deviation not in DEVIATIONS:
            raise ValueError(f"terrain setting deviation={self.deviation!r}: allowed {', '.join(DEVIATIONS)}")
        if not self.limit > 0:
            raise ValueError(f"terrain setting limit={self.limit!r}: must be > 0 m/s^2")

    @property
    def conditions(self):
        """The conditions, temperature-major (tuple of :class:`TerrainCondition`)."""
        return tuple(TerrainCondition(T, v, self.road_class) for T in self.temperatures_C for v in self.speeds)


@dataclass
class PooledRuns(RoadRuns):
    """A condition's figures pooled over its roads (:data:`POOLING`), with the standard error of a_w.

    Attributes
    ----------
    weighted_rms_stderr : ndarray
        Sample standard deviation of the roads' a_w over sqrt(S) [m/s^2] (NaN for one road).
    """

    weighted_rms_stderr: np.ndarray = None


def pool_roads(runs: RoadRuns, seeds) -> PooledRuns:
    """Pool runs given group-major (each group's S = len(seeds) roads consecutive) over their roads.

    RMS values and a_w as the root of the mean of the squares, VDV as the
    fourth root of the sum of the fourth powers, peaks and travel extremes as
    the extreme, the time on a stop as the mean share (MODEL.md section 9). A
    group fails when any of its roads failed, with that road's message.
    """
    S = len(seeds)
    g = len(runs) // S
    out = {}
    for name, rule in POOLING.items():
        x = getattr(runs, name).reshape(g, S)
        out[name] = {"rms": lambda a: np.sqrt(np.mean(a ** 2, axis=1)), "fourth": lambda a: np.sum(a ** 4, axis=1) ** 0.25,
                     "max": lambda a: a.max(axis=1), "min": lambda a: a.min(axis=1),
                     "mean": lambda a: a.mean(axis=1)}[rule](x)
    aw = runs.weighted_rms_acceleration.reshape(g, S)
    out["weighted_rms_stderr"] = aw.std(axis=1, ddof=1) / np.sqrt(S) if S > 1 else np.full(g, np.nan)
    failed = (runs.status.reshape(g, S) != "ok")
    first = np.argmax(failed, axis=1)
    rows = np.arange(g) * S + first
    bad = failed.any(axis=1)
    message = np.where(bad, [f"road seed {seeds[j]}: {runs.message[r]}" for j, r in zip(first, rows)], "").astype(object)
    for name in out:
        out[name] = np.where(bad, np.nan, out[name])
    return PooledRuns(status=np.where(bad, "failed", "ok").astype(object),
                      status_code=np.where(bad, runs.status_code[rows], 0), message=message, **out)


def simulate_conditions(designs, conditions, seeds, params, terrain=TerrainSettings(), eos="bb"):
    """Every design x condition x road, pooled: (PooledRuns design-major (n * n_cond), RoadRuns (n * n_cond * S))."""
    d = as_design_array(designs)
    n, nc, S = len(d), len(conditions), len(seeds)
    T = np.array([c.temperature_C for c in conditions])
    v = np.array([c.speed_m_s for c in conditions])
    cls = np.array([c.road_class for c in conditions], dtype=object)
    col = lambda j: np.repeat(d[:, j], nc * S)
    runs = simulate_roads(col(0), col(1), col(2), col(3), col(4), np.tile(np.repeat(T, S), n),
                          np.tile(np.repeat(v, S), n), np.tile(np.repeat(cls, S), n), np.tile(seeds, n * nc),
                          params, settings=terrain, eos=eos)
    return pool_roads(runs, seeds), runs


@dataclass
class TerrainStudyResult:
    """The terrain study for a batch of designs.

    Attributes
    ----------
    designs : ndarray, shape (n, 5)
    conditions : tuple of TerrainCondition
    L2 : ndarray, shape (n,)
        Crank length [m] (NaN where the arm is too short).
    figures : PooledRuns
        One entry per design x condition, design-major, pooled over the roads.
    runs : RoadRuns
        One entry per design x condition x road.
    weighted_rms : ndarray, shape (n, n_cond)
        a_w per condition [m/s^2].
    f1, f2 : ndarray, shape (n,)
        mu + lambda sigma of a_w [m/s^2] and peak |F_cs| [N] (NaN where a run failed).
    status, message, status_code : ndarray, shape (n,)
        ``"ok"``/``"failed"``, the first failed condition's message and code.
    feasible : ndarray of bool, shape (n,)
    """

    designs: np.ndarray
    conditions: tuple
    L2: np.ndarray
    figures: PooledRuns
    runs: RoadRuns
    weighted_rms: np.ndarray
    f1: np.ndarray
    f2: np.ndarray
    status: np.ndarray
    message: np.ndarray
    status_code: np.ndarray
    feasible: np.ndarray


def evaluate_terrain(designs, settings: TerrainStudySettings, params: ISUParameters,
                     terrain: TerrainSettings = TerrainSettings(), eos="bb") -> TerrainStudyResult:
    """The terrain study's figures, objectives and feasibility for a batch of designs (MODEL.md section 9).

    Parameters
    ----------
    designs : array_like, shape (n, 5), or list of dict
        Designs [L1, L3, Dz, Dd (m), n].
    settings : TerrainStudySettings
    params : ISUParameters
    terrain : TerrainSettings
        Step, settling time and window.
    eos : str
    """
    d = as_design_array(designs)
    conds = settings.conditions
    n, nc = len(d), len(conds)
    fig, runs = simulate_conditions(d, conds, settings.seeds, params, terrain, eos)
    aw = fig.weighted_rms_acceleration.reshape(n, nc)
    ok = (fig.status.reshape(n, nc) == "ok")
    all_ok = ok.all(axis=1)
    ddof = 0 if settings.deviation == "population" else 1
    f1 = np.where(all_ok, aw.mean(axis=1) + settings.robustness_weight * aw.std(axis=1, ddof=ddof), np.nan)
    f2 = np.where(all_ok, fig.max_side_force.reshape(n, nc).max(axis=1), np.nan)
    L2 = crank_length_of(d, params)
    message = np.full(n, "", dtype=object)
    code = np.zeros(n, dtype=np.int64)
    for i in np.flatnonzero(~all_ok):
        j = int(np.flatnonzero(~ok[i])[0])
        c = conds[j]
        message[i] = f"class {c.road_class}, {c.speed_m_s:g} m/s, {c.temperature_C:g} degC, {fig.message[i * nc + j]}"
        code[i] = fig.status_code[i * nc + j]
    with np.errstate(invalid="ignore"):
        feasible = all_ok & (L2 >= settings.L2_min) & (L2 <= settings.L2_max)
    return TerrainStudyResult(designs=d, conditions=conds, L2=L2, figures=fig, runs=runs, weighted_rms=aw, f1=f1,
                              f2=f2, status=np.where(all_ok, "ok", "failed").astype(object), message=message,
                              status_code=code, feasible=feasible)


def limit_speed(speeds, weighted_rms, limit):
    """The ride-limiting speed on a grid: (speed [m/s] or None, note).

    Linear interpolation between the last speed with a_w at or below
    ``limit`` and the first above it (a failed run, NaN, counts as above: the
    speed is then the last one under the limit); None with a note when the
    first speed is already above the limit or no speed of the grid is.
    """
    v = np.asarray(speeds, dtype=float)
    a = np.asarray(weighted_rms, dtype=float)
    above = np.flatnonzero(~(a <= limit))
    if above.size == 0:
        return None, f"a_w stays at or below {limit:g} m/s^2 at every speed of the grid (up to {v[-1]:g} m/s)"
    j = int(above[0])
    if j == 0:
        what = "fails" if np.isnan(a[0]) else f"has a_w {a[0]:.3g} m/s^2, above {limit:g}"
        return None, f"the first speed of the grid ({v[0]:g} m/s) already {what}"
    if np.isnan(a[j]):
        return float(v[j - 1]), f"the run at {v[j]:g} m/s failed: the last speed under the limit"
    return float(v[j - 1] + (limit - a[j - 1]) * (v[j] - v[j - 1]) / (a[j] - a[j - 1])), ""


@dataclass
class RideLimit:
    """Ride-limiting speeds of a batch of designs.

    Attributes
    ----------
    speed_limit : list of float or None, one per design [m/s]
    note : list of str, one per design ("" when the limit was interpolated)
    speeds : ndarray, shape (n_speeds,)
        The grid [m/s].
    weighted_rms : ndarray, shape (n, n_speeds)
        a_w at each speed, pooled over the roads [m/s^2] (NaN where failed).
    figures : PooledRuns
        Every design x speed, design-major.
    """

    speed_limit: list
    note: list
    speeds: np.ndarray
    weighted_rms: np.ndarray
    figures: PooledRuns


def ride_limit(designs, settings: TerrainStudySettings, params: ISUParameters,
               terrain: TerrainSettings = TerrainSettings(), eos="bb") -> RideLimit:
    """The ride-limiting speed of each design on ``settings.limit_class`` at ``settings.limit_temperature_C``."""
    d = as_design_array(designs)
    conds = tuple(TerrainCondition(settings.limit_temperature_C, v, settings.limit_class) for v in settings.limit_speeds)
    fig, _ = simulate_conditions(d, conds, settings.seeds, params, terrain, eos)
    aw = fig.weighted_rms_acceleration.reshape(len(d), len(conds))
    found = [limit_speed(settings.limit_speeds, row, settings.limit) for row in aw]
    return RideLimit(speed_limit=[s for s, _ in found], note=[m for _, m in found],
                     speeds=np.array(settings.limit_speeds), weighted_rms=aw, figures=fig)


__all__ = ["FIGURE_NAMES", "POOLING", "TerrainCondition", "TerrainStudySettings", "PooledRuns", "pool_roads",
           "simulate_conditions", "TerrainStudyResult", "evaluate_terrain", "limit_speed", "RideLimit", "ride_limit"]
