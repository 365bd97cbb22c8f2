"""Coexisting steady states (MODEL.md section 6.1): a grid of starts per condition, grouped into orbits.

A condition's steady state is not unique: each start of a fixed grid (wheel
travel w0 x body velocity x_s'(0) at phase 0 of the road) is run to its steady
state (:func:`~.steady.steady_states`), and the starts are grouped into the
distinct orbits they reach:

- two starts reached the same periodic orbit when their periodic phase-0
  states agree to :data:`~.assignment.SAME_ORBIT_TOL` (scaled by A and A 2 pi f),
  for a k-period orbit against each of its k phase-0 states (so a period-2
  orbit seen from its two phases is one orbit);
- all starts with a non-periodic steady state form one entry, orbit length 0,
  with the envelope of their figures, read from one window per start: the
  entry carries the spread of its starts' RMS (``rms_spread``, the population
  deviation) and how many windows it was read from (``n_windows``), because a
  chaotic window's RMS is only defined to a few per cent;
- a start that left the reach is failed; the condition fails only when every
  start fails.

Per condition the orbits (figures, orbit length, basin share: the share of
the starts reaching it, and whether the start from rest reached it) and their
envelope: the largest RMS, peaks, penetration, stop force and side force, the
smallest travel_min and largest travel_max, the worst orbit's orbit length and
the longest settle time.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .cases import build_cases
from .forces import ISU
from .results import OK, RESULT_FIELDS, RideResult, RideSettings
from .assignment import SAME_ORBIT_TOL
from .steady import steady_states

#: How each figure combines over a condition's orbits in the envelope.
ENVELOPE = {"rms_acceleration": np.max, "peak_acceleration": np.max, "max_side_force": np.max,
            "travel_min": np.min, "travel_max": np.max, "stop_penetration": np.max, "stop_force_peak": np.max}


@dataclass
class OrbitTable:
    """The distinct steady states of every design x condition, flat.

    One entry per orbit; the entries of one design x condition are
    consecutive, sorted by RMS, largest first (the worst orbit first).

    Attributes
    ----------
    design, condition : ndarray of int, shape (n_orbits,)
        Index of the design and of its condition (design-major, as in
        :class:`~pipeline.model.study.StudyResult`).
    rms_acceleration, peak_acceleration : ndarray
        RMS (Eq. 37) and peak |x_s''| over the orbit's window [m/s^2].
    max_side_force : ndarray
        Peak |F_cs| [N].
    travel_min, travel_max : ndarray
        Extremes of the wheel travel w [m].
    stop_penetration, stop_force_peak : ndarray
        Largest travel past a stop [m] and peak stop force [N].
    orbit_periods : ndarray of int
        Orbit length k in forcing periods; 0 is the non-periodic entry (the
        envelope over the last periods of every start that found no periodic state).
    basin_share : ndarray
        Share of the condition's starts that reached it [-] (an indicator, not a probability).
    from_rest : ndarray of bool
        The start from rest reached it.
    settle_time : ndarray
        Longest settle time of the starts that reached it [s].
    periodic_state : ndarray, shape (n_orbits, 2)
        Its phase-0 state (x_s [m], x_s' [m/s]) at the start of the window
        (for the non-periodic entry, its first start's at the start of the
        periods read).
    rms_spread : ndarray
        Population standard deviation of the RMS over the windows the entry
        was read from [m/s^2]: for the non-periodic entry over its starts'
        windows (its RMS is their largest); 0.0 for a periodic orbit (one
        window of a converged orbit), and for a non-periodic entry of one
        start (one window: its spread is not measured).
    n_windows : ndarray of int
        How many windows the entry's figures were read from: the non-periodic
        entry's starts; 1 for a periodic orbit.
    """

    design: np.ndarray
    condition: np.ndarray
    rms_acceleration: np.ndarray
    peak_acceleration: np.ndarray
    max_side_force: np.ndarray
    travel_min: np.ndarray
    travel_max: np.ndarray
    stop_penetration: np.ndarray
    stop_force_peak: np.ndarray
    orbit_periods: np.ndarray
    basin_share: np.ndarray
    from_rest: np.ndarray
    settle_time: np.ndarray
    periodic_state: np.ndarray
    rms_spread: np.ndarray
    n_windows: np.ndarray

    #: The fields of :meth:`to_records`.
    RECORD_FIELDS = (*RESULT_FIELDS, "orbit_periods", "basin_share", "from_rest", "settle_time", "rms_spread",
                     "n_windows")

    def __len__(self):
        return len(self.design)

    def of(self, design, condition):
        """Indices of one design x condition's orbits (worst first)."""
        return np.flatnonzero((self.design == design) & (self.condition == condition))

    def to_records(self, mask=None):
        """Entries (all, or where the bool/int array ``mask`` selects) as dicts of plain Python values.

        Each dict has ``design``, ``condition`` and :data:`RECORD_FIELDS`.
        """
        idx = np.arange(len(self)) if mask is None else np.arange(len(self))[mask]
        names = ("design", "condition", *self.RECORD_FIELDS)
        return [{name: getattr(self, name)[i].item() for name in names} for i in idx]


@dataclass
class StartTable:
    """Every start of every design x condition and the orbit it reached (for a basins figure).

    Attributes
    ----------
    design, condition, start : ndarray of int, shape (n_starts_total,)
        Design, condition and the start's index in the grid.
    w0, v0 : ndarray
        Wheel travel [m] (x_s(0) = -w0) and body velocity x_s'(0) [m/s] at phase 0.
    orbit : ndarray of int
        Index into the :class:`OrbitTable` of the orbit reached, -1 when failed.
    status_code : ndarray of int
        The start's :class:`~.results.Status` code.
    settle_time : ndarray
        The start's settle time [s] (NaN when failed).
    method : ndarray of str
        How its steady state was found (:class:`~.results.RideResult`).
    """

    design: np.ndarray
    condition: np.ndarray
    start: np.ndarray
    w0: np.ndarray
    v0: np.ndarray
    orbit: np.ndarray
    status_code: np.ndarray
    settle_time: np.ndarray
    method: np.ndarray

    def __len__(self):
        return len(self.design)


@dataclass
class ConditionOrbits:
    """Result of :func:`condition_orbits`, per design x condition row (nr of them).

    Attributes
    ----------
    envelope : RideResult
        The envelope over each row's orbits (failed only when every start failed).
    rest : RideResult
        The start from rest's own result per row.
    orbits : OrbitTable
    starts : StartTable
    n_orbits, n_starts, n_failed_starts : ndarray of int, shape (nr,)
        Distinct orbits (the non-periodic entry counts as one), starts run, starts failed.
    worst, rest_orbit : ndarray of int, shape (nr,)
        Index into ``orbits`` of the worst orbit (-1 when the row failed) and
        of the orbit the start from rest reached (-1 when it failed).
    """

    envelope: RideResult
    rest: RideResult
    orbits: OrbitTable
    starts: StartTable
    n_orbits: np.ndarray
    n_starts: np.ndarray
    n_failed_starts: np.ndarray
    worst: np.ndarray
    rest_orbit: np.ndarray


@njit(cache=True)
def _same_orbit(a, ka, b, kb, sx, sv, tol):
    """Whether orbits with phase-0 states a[:ka] and b[:kb] (scales sx, sv) are one: a's first state on b or b's on a."""
    da = np.inf
    for j in range(kb):
        da = min(da, max(abs(b[j, 0] - a[0, 0]) / sx, abs(b[j, 1] - a[0, 1]) / sv))
    db = np.inf
    for j in range(ka):
        db = min(db, max(abs(a[j, 0] - b[0, 0]) / sx, abs(a[j, 1] - b[0, 1]) / sv))
    return min(da, db) <= tol


@njit(cache=True)
def _orbit_labels(states, k, periodic, order, sx, sv, tol):
    """The orbit of each periodic start, taken in ``order``: the first orbit found it is on, else a new one.

    Returns (label per start, -1 for the others; number of orbits).
    """
    label = np.full(k.shape[0], -1, dtype=np.int64)
    reps = np.empty(k.shape[0], dtype=np.int64)
    n = 0
    for s in order:
        if not periodic[s]:
            continue
        match = -1
        for o in range(n):
            if _same_orbit(states[s], k[s], states[reps[o]], k[reps[o]], sx, sv, tol):
                match = o
                break
        if match < 0:
            reps[n] = s
            match = n
            n += 1
        label[s] = match
    return label, n


def _group(res, orbit_states, rows, rest, scale):
    """Group one condition's starts (rows of ``res``, the start from rest at position ``rest``) into orbits.

    Returns (members, label): a list of arrays of positions in ``rows`` per
    orbit, in the order the starts were taken (rest first; the non-periodic
    entry, if any, last, labelled by ``orbit_periods`` 0) and the orbit of
    each position (-1 failed).
    """
    order = np.array([rest] + [s for s in range(len(rows)) if s != rest], dtype=np.int64)
    ok = res.status_code[rows] == OK
    nonperiodic = ok & (res.method[rows] == "non_periodic")
    label, n = _orbit_labels(orbit_states[rows], res.orbit_periods[rows].astype(np.int64), ok & ~nonperiodic, order,
                             float(scale[0]), float(scale[1]), SAME_ORBIT_TOL)
    if nonperiodic.any():
        label[nonperiodic] = n
        n += 1
    taken = label[order]
    return [order[taken == o] for o in range(n)], label


def _orbit_figures(res, rows):
    """Figures of one orbit from its starts ``rows`` (the first one's, or the envelope for the non-periodic entry),
    with the spread of the RMS over the windows read and their number (one window for a periodic orbit)."""
    nonperiodic = res.method[rows[0]] == "non_periodic"
    fig = {name: (ENVELOPE[name](getattr(res, name)[rows]) if nonperiodic else getattr(res, name)[rows[0]])
           for name in RESULT_FIELDS}
    fig["rms_spread"] = float(np.std(res.rms_acceleration[rows])) if nonperiodic else 0.0
    fig["n_windows"] = len(rows) if nonperiodic else 1
    fig["orbit_periods"] = res.orbit_periods[rows[0]]
    fig["settle_time"] = np.max(res.settle_time[rows])
    fig["periodic_state"] = res.periodic_state[rows[0]]
    return fig


def condition_orbits(cases, settings: RideSettings, w0, v0, rest, design_index, condition_index,
                     integrator=ISU) -> ConditionOrbits:
    """Run a grid of starts for every row of ``cases`` and group each row's starts into orbits.

    Parameters
    ----------
    cases : Cases
        One row per design x condition (nr rows).
    settings : RideSettings
    w0, v0 : ndarray, shape (ns,)
        The starts: wheel travel [m] and body velocity [m/s] at phase 0.
    rest : int
        Index of the start from rest (0, 0) among them; its cap is
        ``settings.max_time``, every other start's ``settings.start_max_time``.
    design_index, condition_index : ndarray of int, shape (nr,)
        Labels of the rows in the tables.
    integrator : Integrator
    """
    nr, ns = len(cases.P), len(w0)
    row_of = np.repeat(np.arange(nr), ns)
    y0 = np.tile(np.column_stack([-np.asarray(w0, dtype=float), np.asarray(v0, dtype=float)]), (nr, 1))
    cap = np.tile(np.where(np.arange(ns) == rest, settings.max_time, settings.start_max_time), nr)
    res, orbit_states = steady_states(cases.take(row_of), settings, integrator, y0, cap, groups=row_of)
    table = {name: [] for name in (*OrbitTable.RECORD_FIELDS, "design", "condition", "periodic_state")}
    start_orbit = np.full(nr * ns, -1)
    worst = np.full(nr, -1)
    rest_orbit = np.full(nr, -1)
    n_orbits = np.zeros(nr, dtype=np.int64)
    env_rows = np.arange(nr) * ns + rest  # the envelope starts as the rest start's result (kept if all failed)
    env = res.take(env_rows)
    for r in range(nr):
        rows = r * ns + np.arange(ns)
        scale = np.array([cases.amplitude[r], cases.amplitude[r] * 2.0 * np.pi * cases.frequency[r]])
        members, label = _group(res, orbit_states, rows, rest, scale)
        if not members:
            continue
        figs = [_orbit_figures(res, rows[m]) for m in members]
        order = np.argsort([-f["rms_acceleration"] for f in figs], kind="stable")
        base = len(table["design"])
        new_index = np.empty(len(members), dtype=np.int64)
        new_index[order] = base + np.arange(len(members))
        for o in order:
            f = figs[o]
            for name in (*RESULT_FIELDS, "orbit_periods", "settle_time", "periodic_state", "rms_spread", "n_windows"):
                table[name].append(f[name])
            table["basin_share"].append(len(members[o]) / ns)
            table["from_rest"].append(label[rest] == o)
            table["design"].append(design_index[r])
            table["condition"].append(condition_index[r])
        start_orbit[rows] = np.where(label >= 0, new_index[np.maximum(label, 0)], -1)
        worst[r] = base
        rest_orbit[r] = new_index[label[rest]] if label[rest] >= 0 else -1
        n_orbits[r] = len(members)
        _fill_envelope(env, r, figs, order, res, rows[members[order[0]][0]], res.settle_time[rows])
    orbits = OrbitTable(**{name: np.array(v, dtype=_DTYPES.get(name, float)) for name, v in table.items()
                           if name != "periodic_state"},
                        periodic_state=np.array(table["periodic_state"], dtype=float).reshape(-1, 2))
    starts = StartTable(design=np.repeat(design_index, ns), condition=np.repeat(condition_index, ns),
                        start=np.tile(np.arange(ns), nr), w0=-y0[:, 0], v0=y0[:, 1], orbit=start_orbit,
                        status_code=res.status_code.copy(), settle_time=res.settle_time.copy(),
                        method=res.method.copy())
    failed = (res.status_code != OK).reshape(nr, ns).sum(axis=1)
    return ConditionOrbits(envelope=env, rest=res.take(env_rows), orbits=orbits, starts=starts, n_orbits=n_orbits,
                           n_starts=np.full(nr, ns, dtype=np.int64), n_failed_starts=failed.astype(np.int64),
                           worst=worst, rest_orbit=rest_orbit)


_DTYPES = {"design": np.int64, "condition": np.int64, "orbit_periods": np.int64, "from_rest": bool, "n_windows": np.int64}


def _fill_envelope(env, r, figs, order, res, worst_row, settle):
    """Entry r of ``env``: the envelope over the orbits ``figs`` (worst first in ``order``)."""
    for name in RESULT_FIELDS:
        getattr(env, name)[r] = ENVELOPE[name]([f[name] for f in figs])
    env.status[r] = "ok"
    env.status_code[r] = OK
    env.message[r] = ""
    env.orbit_periods[r] = figs[order[0]]["orbit_periods"]
    env.settle_time[r] = np.nanmax(settle)
    env.method[r] = res.method[worst_row]
    env.periodic_state[r] = figs[order[0]]["periodic_state"]


def basins(design, temperature_C, frequency, amplitude, params, eos="bb", ride_settings: RideSettings = RideSettings(),
           travel_grid=np.linspace(-1.0, 1.0, 21), velocity_grid=np.linspace(-1.0, 1.0, 21)):
    """Which steady state each start of a grid reaches, for one design and condition (a basins figure).

    Parameters
    ----------
    design : dict
        ``L1``, ``L3``, ``Dz``, ``Dd`` [m], ``n``.
    temperature_C, frequency, amplitude : float
        Condition [degC], [Hz], [m].
    params : ISUParameters
    eos : str
    ride_settings : RideSettings
        Numerical settings and caps (the grid replaces its starts).
    travel_grid : array_like, shape (nt,)
        Start travel as fractions of the travel to the stop on that side, in
        -1..1 (as ``RideSettings.start_travel``).
    velocity_grid : array_like, shape (nv,)
        Start body velocity [m/s].

    Returns
    -------
    dict
        ``w0`` (nt,) [m], ``v0`` (nv,) [m/s]; ``orbit`` (nt, nv) int, the
        index into ``orbits`` of the steady state each start reached (-1
        failed); ``status_code`` (nt, nv); ``orbits``: list of dicts
        (:data:`OrbitTable.RECORD_FIELDS`, worst first; ``basin_share`` over
        the grid, ``from_rest`` for the start from rest, run in addition when
        (0, 0) is not on the grid).
    """
    grid = RideSettings(start_travel=tuple(sorted(set(np.r_[travel_grid, 0.0]))),
                        start_velocity=tuple(sorted(set(np.r_[velocity_grid, 0.0]))))
    frac_t, vel = np.asarray(travel_grid, dtype=float), np.asarray(velocity_grid, dtype=float)
    w_all, v_all, rest = grid.start_states(params.L_JA, params.L_RE)
    cases = build_cases(design["L1"], design["L3"], design["Dz"], design["Dd"], design["n"], temperature_C,
                        frequency, amplitude, params, eos=eos, law_table=ride_settings.law_table)
    out = condition_orbits(cases, ride_settings, w_all, v_all, rest, np.array([0]), np.array([0]))
    t_pos = np.searchsorted(grid.start_travel, frac_t)
    v_pos = np.searchsorted(grid.start_velocity, vel)
    on_grid = (t_pos[:, None] * len(grid.start_velocity) + v_pos[None, :])
    orbit = out.starts.orbit[on_grid]
    records = out.orbits.to_records()
    for o, rec in enumerate(records):
        rec["basin_share"] = float((orbit == o).mean())
    w0 = np.where(frac_t < 0, -frac_t * params.L_RE, frac_t * params.L_JA)
    return {"w0": w0, "v0": vel, "orbit": orbit, "status_code": out.starts.status_code[on_grid], "orbits": records}
