"""The steady-state driver: every simulation of a batch to its steady state.

Each simulation starts from its own state at phase 0 of the road (q = 0; by
default at rest at the static position, w = 0, x_s' = 0) with the full
amplitude from t = 0 and is integrated period by period (several periods per
round once a run is long). After every round the driver looks, for all
simulations at once, for the periodic steady state of the Poincare map (state
at phase 0), of orbit length k = 1..8 forcing periods:

- *forward convergence*: the state repeats with period k and the remaining
  distance to the fixed point, extrapolated from the contraction between
  successive orbits, is below ``state_tol`` (scaled by A and A 2 pi f), and the
  per-period RMS repeats with period k to ``rms_rtol``;
- *shooting* (``shooting=True``, default; :mod:`.shooting`): once the
  trajectory has come near a k-periodic state and contracts towards it,
  Newton's method on the k-period map finds that fixed point;
- *early assignment* (``early_assignment=True`` and rows grouped by condition,
  MODEL.md section 6.1, :mod:`.assignment`): a start that comes near an orbit
  already found for the same condition is assigned to it.

The reported figures are taken over a window of ``window_orbits`` whole orbits
integrated from the periodic state, and that window must itself repeat with
period k (else the run goes on). A run that finds no periodic state within its
cap but stays within the reach has reached a non-periodic steady state: orbit
length 0, figures over its last :data:`NONPERIODIC_PERIODS` periods. A
simulation that leaves the linkage's reach (arm at the vertical, rod unable to
close the loop), compresses the gas to zero volume or leaves the reference
table, or whose cap is too short to read it, is ``failed``, with a status code,
a message and no numbers.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .assignment import assign_approaching, assign_converged
from .cases import Cases, build_cases
from .columns import C_AMP, C_OMEGA, N_STATS
from .forces import ISU
from .history import History, figures, orbit_checks, window_readings
from .integrator import Integrator
from .results import INVALID_DESIGN, NO_PERIODIC, OK, RESULT_FIELDS, STATUS_MESSAGES, RideResult, RideSettings
from .shooting import shoot

NONPERIODIC_PERIODS = 20  # Forcing periods a non-periodic steady state is read over (MODEL.md section 6.1).
SHOOT_RETRY_GAIN = 4.0  # A rejected row shoots again once this many times nearer to a k-periodic state ...
RECORD_STEP = 1e-3  # Largest step of a recorded steady-state history [s].
ROUND_GROWTH = 16  # A run of c periods advances c // ROUND_GROWTH periods per round ...
MAX_ROUND = 8  # ... at most this many.


@dataclass
class _Run:
    """State of a batch on its way to the steady state (arrays per simulation)."""

    cases: Cases
    integrator: Integrator
    nsteps: np.ndarray  # RK4 steps per period
    nsub: np.ndarray  # substeps of a step across a kink or on a fine piece of the force law
    nstiff: np.ndarray  # substeps of a step on a stiff piece
    period: np.ndarray  # forcing period [s]
    maxp: np.ndarray  # cap on the periods integrated before the window
    groups: np.ndarray  # condition of each row for early assignment (None: none)
    hist: History
    status: np.ndarray  # status code
    converged_k: np.ndarray  # orbit length found (0: not yet)
    method: np.ndarray  # "forward", "shooting", "assigned" or "non_periodic"
    done: np.ndarray  # figures final
    Y: np.ndarray  # state at phase 0, shape (m, 2)
    fig: dict  # RESULT_FIELDS -> (m,)
    periodic_state: np.ndarray  # (m, 2) phase-0 state at the start of the reported window
    orbit_states: np.ndarray  # (m, max_orbit, 2) the orbit's k phase-0 states, NaN beyond k
    settle: np.ndarray  # simulated time before the window / at assignment [s]
    approach: np.ndarray  # distance from the nearest known orbit at the last round (early assignment)
    rejected: np.ndarray  # windows that did not repeat
    multiplier: np.ndarray  # largest Floquet multiplier of a shooting solution (NaN: not known)

    @classmethod
    def start(cls, cases, settings, integrator, y0, max_time, groups):
        m = len(cases.P)
        period = 1.0 / cases.frequency
        maxp = np.maximum(np.ceil(max_time / period).astype(np.int64), 1)
        nan = lambda *shape: np.full((m,) + shape, np.nan)
        return cls(cases=cases, integrator=integrator, nsteps=settings.steps_per_period(cases.frequency),
                   nsub=settings.substeps_per_step(cases.frequency),
                   nstiff=settings.substeps_per_step(cases.frequency, settings.stiff_step),
                   period=period, maxp=maxp, groups=groups,
                   hist=History(y0, max(NONPERIODIC_PERIODS, 3 * settings.max_orbit) + 2),
                   status=np.where(cases.status == "ok", OK, INVALID_DESIGN).astype(np.int64),
                   converged_k=np.zeros(m, dtype=np.int64), method=np.full(m, "", dtype=object),
                   done=np.zeros(m, dtype=bool), Y=np.array(y0, dtype=float),
                   fig={name: nan() for name in RESULT_FIELDS}, periodic_state=nan(2),
                   orbit_states=nan(settings.max_orbit, 2), settle=nan(), approach=np.full(m, np.inf),
                   rejected=np.zeros(m, dtype=np.int64), multiplier=nan())

    def advance(self, rows, nper):
        """Integrate ``rows`` by ``nper`` periods from their state; returns (stats, Yend, status) of the rows."""
        stats = np.zeros((rows.size, int(nper.max()), N_STATS))
        Yend = np.zeros((rows.size, int(nper.max()), 2))
        st = self.status[rows].copy()
        Yr = self.Y[rows].copy()
        self.integrator.advance(Yr, self.cases.P[rows], nper, self.nsteps[rows], self.nsub[rows],
                                self.nstiff[rows], self.cases.tables, stats,
                                Yend, st)
        self.status[rows] = st
        self.Y[rows] = Yr
        return stats, Yend, st

    def scale(self, rows):
        """Scales (A, A 2 pi f) of the phase-0 state, shape (len(rows), 2)."""
        P = self.cases.P[rows]
        return np.stack([P[:, C_AMP], P[:, C_AMP] * P[:, C_OMEGA]], axis=1)

    def take_orbit(self, rows, reps):
        """Give ``rows`` the orbit and window of the rows ``reps`` (early assignment)."""
        self.converged_k[rows] = self.converged_k[reps]
        self.method[rows] = "assigned"
        for name in RESULT_FIELDS:
            self.fig[name][rows] = self.fig[name][reps]
        self.periodic_state[rows] = self.periodic_state[reps]
        self.orbit_states[rows] = self.orbit_states[reps]
        self.multiplier[rows] = self.multiplier[reps]
        self.settle[rows] = self.hist.count[rows] * self.period[rows]
        self.done[rows] = True


def _check_orbits(run, alive, settings):
    """Mark the rows ``alive`` converged forward where an orbit length passes.

    Returns (pending, near_k, near_e): the rows not converged, and per row
    the shortest orbit length it is near (0: none) and its residual.
    """
    near_k = np.zeros(len(run.status), dtype=np.int64)
    near_e = np.full(len(run.status), np.inf)
    conv_k, near_k[alive], near_e[alive] = orbit_checks(run.hist, alive, run.cases.P, settings)
    conv = conv_k > 0
    run.converged_k[alive[conv]] = conv_k[conv]
    run.method[alive[conv]] = "forward"
    return alive[~conv], near_k, near_e


def _shoot_pending(run, pending, near_k, near_e, retry):
    """Try shooting for the pending rows near a k-periodic state; accepted rows are converged.

    A row whose shooting was rejected tries again once it has run twice as
    long, or come :data:`SHOOT_RETRY_GAIN` times nearer to a k-periodic state.
    """
    next_count, fail_e = retry
    again = (run.hist.count[pending] >= next_count[pending]) | (near_e[pending] * SHOOT_RETRY_GAIN < fail_e[pending])
    cand = pending[(near_k[pending] > 0) & again]
    if cand.size == 0:
        return
    ycand, ok, rad = shoot(run.Y[cand], run.cases.P[cand], near_k[cand], run.nsteps[cand], run.nsub[cand], run.nstiff[cand],
                           run.cases.tables, run.integrator)
    acc = cand[ok]
    run.Y[acc] = ycand[ok]
    run.converged_k[acc] = near_k[acc]
    run.method[acc] = "shooting"
    run.multiplier[acc] = rad[ok]
    rej = cand[~ok]
    next_count[rej] = run.hist.count[rej] * 2
    fail_e[rej] = near_e[rej]


def _window(run, rows, settings, retry):
    """Integrate the reporting window of the converged ``rows`` and store their figures (:func:`window_readings`).

    A window that does not repeat with the orbit's period is part of the run
    again: its row goes on settling.
    """
    nper = run.converged_k[rows] * settings.window_orbits
    y_start = run.Y[rows].copy()
    stats, Yend, st = run.advance(rows, nper)
    P = run.cases.P[rows]
    repeats, k_min, figs = window_readings(stats, Yend, nper, run.converged_k[rows], P[:, C_AMP], P[:, C_OMEGA],
                                           settings.rms_rtol, settings.state_tol)
    again = np.flatnonzero((st == OK) & ~repeats)
    if again.size:
        i = rows[again]
        run.hist.push(i, Yend[again], stats[again], nper[again])
        run.converged_k[i] = 0
        run.method[i] = ""
        run.rejected[i] += 1
        retry[0][i] = run.hist.count[i] * 2
    read = np.flatnonzero((st == OK) & repeats)
    i = rows[read]
    run.converged_k[i] = k_min[read]
    run.periodic_state[i] = y_start[read]
    run.orbit_states[i, 0] = y_start[read]
    for j in range(1, int(k_min[read].max(initial=1))):  # the orbit's other phase-0 states: the window's first k - 1 ends
        more = k_min[read] > j
        run.orbit_states[i[more], j] = Yend[read[more], j - 1]
    for c, name in enumerate(RESULT_FIELDS):
        run.fig[name][i] = figs[read, c]
    run.done[i] = True


def _settle(run, settings):
    """Integrate round by round until every simulation has converged, failed or reached its cap."""
    # shooting: the period count and residual at which a rejected row tries again
    retry = (np.full(len(run.status), settings.min_periods, dtype=np.int64), np.zeros(len(run.status)))
    while True:
        active = np.flatnonzero((run.status == OK) & (run.converged_k == 0) & (run.hist.count < run.maxp))
        if active.size == 0:
            break
        count = run.hist.count[active]
        nper = np.clip(count // ROUND_GROWTH, 1, MAX_ROUND).clip(max=run.maxp[active] - count)
        stats, Yend, st = run.advance(active, nper)
        okrows = st == OK
        alive = active[okrows]
        run.hist.push(alive, Yend[okrows], stats[okrows], nper[okrows])
        pending, near_k, near_e = _check_orbits(run, alive, settings)
        pending = assign_approaching(run, pending)
        if settings.shooting and pending.size:
            _shoot_pending(run, pending, near_k, near_e, retry)
        fresh = alive[(run.converged_k[alive] > 0) & ~run.done[alive]]
        run.settle[fresh] = run.hist.count[fresh] * run.period[fresh]
        fresh = assign_converged(run, fresh)
        if fresh.size:
            _window(run, fresh, settings, retry)


def _read_nonperiodic(run, msg):
    """Runs at their cap without a periodic state: figures over their last periods, or NO_PERIODIC if too short."""
    rows = np.flatnonzero((run.status == OK) & ~run.done)
    for i in rows:
        c = run.hist.count[i]
        if c < NONPERIODIC_PERIODS:
            run.status[i] = NO_PERIODIC
            msg[i] = (f"{STATUS_MESSAGES[NO_PERIODIC]} within {run.maxp[i] * run.period[i]:g} s, too short to read "
                      f"a non-periodic one over {NONPERIODIC_PERIODS} periods")
            continue
        last = np.arange(c - NONPERIODIC_PERIODS + 1, c + 1) % run.hist.depth
        for name, value in figures(run.hist.stats[i, last]).items():
            run.fig[name][i] = value
        run.periodic_state[i] = run.hist.S[i, (c - NONPERIODIC_PERIODS) % run.hist.depth]
        run.converged_k[i] = 0
        run.method[i] = "non_periodic"
        run.settle[i] = c * run.period[i]
        run.done[i] = True


def _failure_messages(run, msg):
    """Write the message of every simulation that left the model's reach into ``msg``."""
    for code, text in STATUS_MESSAGES.items():
        if code == NO_PERIODIC:
            continue
        for i in np.flatnonzero(run.status == code):
            j = run.hist.count[i]
            msg[i] = (f"{text} (in forcing period {j + 1} of the run, "
                      f"t = {j * run.period[i]:.2f}..{(j + 1) * run.period[i]:.2f} s)")


def steady_states(cases: Cases, settings: RideSettings = RideSettings(), integrator: Integrator = ISU, y0=None,
                  max_time=None, groups=None):
    """Run every simulation of ``cases`` from its start to its steady state.

    Parameters
    ----------
    cases : Cases
        From :func:`build_cases`, m rows.
    settings : RideSettings
    integrator : Integrator
        The compiled force law (default: the ISU model).
    y0 : ndarray, shape (m, 2), optional
        Start (x_s [m], x_s' [m/s]) at phase 0 of the road; default at rest at the static position.
    max_time : float or ndarray, shape (m,), optional
        Cap on each run's simulated time [s]; default ``settings.max_time``.
    groups : ndarray of int, shape (m,), optional
        Rows with one value are starts of one condition: with
        ``settings.early_assignment``, a start may be assigned to an orbit
        another start of its condition found.

    Returns
    -------
    result : RideResult
        One entry per row; failed simulations carry their status code and message.
    orbit_states : ndarray, shape (m, max_orbit, 2)
        The phase-0 states of each row's orbit (k of them; NaN beyond k, and
        for non-periodic and failed rows).
    """
    m = len(cases.P)
    y0 = np.zeros((m, 2)) if y0 is None else np.asarray(y0, dtype=float).reshape(m, 2)
    cap = np.broadcast_to(np.asarray(settings.max_time if max_time is None else max_time, dtype=float), (m,))
    groups = np.asarray(groups) if (groups is not None and settings.early_assignment) else None
    run = _Run.start(cases, settings, integrator, y0, cap, groups)
    _settle(run, settings)
    msg = np.array(cases.message, dtype=object)
    _read_nonperiodic(run, msg)
    _failure_messages(run, msg)
    ok = (run.status == OK) & run.done
    nan_unless_ok = lambda a: np.where(ok.reshape((-1,) + (1,) * (a.ndim - 1)), a, np.nan)
    result = RideResult(
        status=np.where(ok, "ok", "failed").astype(object),
        status_code=run.status.copy(),
        message=np.where(ok, "", msg).astype(object),
        orbit_periods=np.where(ok, run.converged_k, 0),
        settle_time=nan_unless_ok(run.settle),
        method=np.where(ok, run.method, "").astype(object),
        periodic_state=nan_unless_ok(run.periodic_state),
        **{name: nan_unless_ok(run.fig[name]) for name in RESULT_FIELDS},
    )
    return result, nan_unless_ok(run.orbit_states)


def simulate_cases(cases: Cases, settings: RideSettings = RideSettings(), integrator: Integrator = ISU,
                   y0=None, max_time=None) -> RideResult:
    """Run every simulation of ``cases`` to its steady state (:func:`steady_states` without grouping).

    Returns
    -------
    RideResult
        One entry per row of ``cases``; ``orbit_periods`` is 0 for a
        non-periodic steady state (``method`` ``"non_periodic"``).
    """
    return steady_states(cases, settings, integrator, y0, max_time)[0]


def steady_trajectory(design, temperature_C, frequency, amplitude, params, eos="bb",
                      settings: RideSettings = RideSettings(), orbits=None, start=(0.0, 0.0),
                      record_step=RECORD_STEP):
    """Time history of one design's steady state from one start.

    Runs the steady-state driver, then records the trajectory over ``orbits``
    whole orbits (default: the settings' window) from the periodic state, or
    for a non-periodic steady state over its last
    :data:`NONPERIODIC_PERIODS` periods, at steps of at most ``record_step``
    (finer than the simulation's, so that a plot shows the stop impacts; from
    the periodic state of the simulation's step, which differs from the finer
    step's by its error).

    Parameters
    ----------
    start : (float, float)
        Wheel travel w0 [m] and body velocity x_s'(0) [m/s] at phase 0
        (x_s(0) = -w0); default at rest at the static position.
    record_step : float
        Largest step of the recorded history [s].

    Returns
    -------
    result : dict
        ``status``, ``status_code``, ``reason``, ``message``, the scalar
        figures of :class:`RideResult`, and ``history``: dict of arrays ``t``
        [s] (from the window start), ``x_s`` [m], ``v_s`` [m/s], ``w`` [m],
        ``acc`` [m/s^2], ``side_force``, ``spring_force``, ``damper_force``
        [N] (at the piston), ``motion_ratio``.
    """
    cases = build_cases(design["L1"], design["L3"], design["Dz"], design["Dd"], design["n"],
                        temperature_C, frequency, amplitude, params, eos=eos, law_table=settings.law_table)
    y0 = np.array([[-float(start[0]), float(start[1])]])
    res = simulate_cases(cases, settings, y0=y0, max_time=settings.max_time if tuple(start) == (0.0, 0.0)
                         else settings.start_max_time)
    out = res.to_dict(0)
    if out["status"] != "ok":
        out["history"] = None
        return out
    k = int(out["orbit_periods"])
    nper = (orbits or settings.window_orbits) * k if k else NONPERIODIC_PERIODS
    rec = dataclasses.replace(settings, max_step=min(record_step, settings.max_step))
    nsteps = int(rec.steps_per_period(cases.frequency)[0])
    arr, code = ISU.trajectory(res.periodic_state[0], cases.P[0], nsteps, nper,
                               int(rec.substeps_per_step(cases.frequency)[0]),
                               int(rec.substeps_per_step(cases.frequency, rec.stiff_step)[0]), cases.tables)
    names = ("t", "x_s", "v_s", "w", "acc", "side_force", "spring_force", "damper_force", "motion_ratio")
    out["history"] = {n: arr[:, i] for i, n in enumerate(names)}
    return out
