"""The steady-state driver: every simulation of a batch to its periodic steady state.

Each simulation starts at rest at the static position (w = 0, x_s' = 0) with
the full amplitude from t = 0 and is integrated period by period. After every
period the driver looks, for all simulations at once, for the periodic steady
state of the Poincare map (state at phase 0), of orbit length k = 1..8
forcing periods:

- *forward convergence*: the state repeats with period k and the remaining
  distance to the fixed point, extrapolated from the contraction between
  successive orbits, is below ``state_tol`` (scaled by A and A 2 pi f), and the
  per-period RMS repeats with period k to ``rms_rtol``;
- *shooting* (``shooting=True``, default): once the trajectory has come near a
  k-periodic state and contracts towards it, Newton's method on the k-period
  map (finite-difference Jacobian) finds that fixed point; it is accepted only
  if it is stable (spectral radius of the Jacobian below one) and near the
  trajectory, so it is the orbit the start from rest reaches, found without
  waiting out a lightly damped transient.

The reported figures are taken over a window of ``window_orbits`` whole orbits
integrated from the periodic state, and that window must itself repeat with
period k. A simulation that leaves the linkage's reach (arm at the vertical,
rod unable to close the loop), compresses the gas to zero volume or leaves the
reference table, or finds no periodic state within ``max_time`` simulated
seconds is ``failed``, with a status code, a message and no numbers.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cases import Cases, build_cases
from .columns import C_AMP, C_OMEGA, N_STATS, S_MEANSQ, S_PEAKACC, S_PEN, S_SIDE, S_STOPF, S_WMAX, S_WMIN
from .forces import ISU
from .integrator import Integrator
from .results import INVALID_DESIGN, NO_PERIODIC, OK, RESULT_FIELDS, STATUS_MESSAGES, RideResult, RideSettings

SHOOT_ITERATIONS = 8  # Newton iterations on the k-period map.
SHOOT_DELTA = 1e-7  # Scaled finite-difference step of the shooting Jacobian.
SHOOT_RESIDUAL = 1e-10  # Scaled residual at which a shooting solution has converged.
SHOOT_REACH = 0.2  # Largest scaled distance of an accepted shooting solution from the trajectory.


class _History:
    """Per-simulation history of phase-0 states and per-period RMS."""

    def __init__(self, m, maxp):
        self.S = np.zeros((m, maxp + 1, 2))
        self.R = np.zeros((m, maxp + 1))
        self.count = np.zeros(m, dtype=np.int64)

    def push(self, idx, Yend, stats, nper):
        for r, i in enumerate(idx):
            c = self.count[i]
            k = nper[r]
            self.S[i, c + 1:c + 1 + k] = Yend[r, :k]
            self.R[i, c + 1:c + 1 + k] = np.sqrt(stats[r, :k, S_MEANSQ])
            self.count[i] += k


def _orbit_check(hist, idx, P, k, settings):
    """Convergence test of orbit length k for rows idx.

    Returns (converged, near, e_now): converged by the forward criterion; near
    means the trajectory contracts towards a k-periodic state within the
    shooting trigger.
    """
    c = hist.count[idx]
    enough = c >= max(settings.min_periods, 3 * k)
    cc = np.where(enough, c, 3 * k)
    lag = np.arange(k)[None, :]
    a = cc[:, None] - lag
    S = hist.S[idx]
    R = hist.R[idx]
    r_ = np.arange(len(idx))[:, None]
    scale_x = P[idx, C_AMP][:, None]
    scale_v = (P[idx, C_AMP] * P[idx, C_OMEGA])[:, None]

    def res(j):
        d = S[r_, j] - S[r_, j - k]
        return np.maximum(np.abs(d[..., 0]) / scale_x, np.abs(d[..., 1]) / scale_v).max(axis=1)

    e_now = res(a)
    e_prev = res(a - k)
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.where(e_prev > 0, e_now / e_prev, 0.0)
        remaining = np.where(rho < 1.0, e_now * (1.0 + rho / (1.0 - rho)), np.inf)
    tiny = e_now < 1e-12
    rms_now = R[r_, a]
    rms_prev = R[r_, a - k]
    rms_ok = (np.abs(rms_now - rms_prev) <= settings.rms_rtol * np.maximum(rms_now, 1e-9)).all(axis=1)
    converged = enough & rms_ok & ((remaining <= settings.state_tol) | tiny)
    near = enough & (e_now < settings.shooting_trigger) & ((rho < 0.95) | (e_now < 1e-3))
    return converged, near, e_now


def _shoot(y0, P_rows, k, nsteps, tables, integrator):
    """Newton's method on the k-period map for rows starting at y0.

    Returns (y, ok): the periodic state and whether it was accepted (converged,
    stable and near y0).
    """
    m = len(y0)
    scale = np.stack([P_rows[:, C_AMP], P_rows[:, C_AMP] * P_rows[:, C_OMEGA]], axis=1)
    y = y0.copy()
    ok = np.zeros(m, dtype=bool)
    alive = np.ones(m, dtype=bool)
    rad = np.full(m, np.inf)
    delta = SHOOT_DELTA
    for _ in range(SHOOT_ITERATIONS):
        live = np.flatnonzero(alive & ~ok)
        if live.size == 0:
            break
        L = live.size
        Yb = np.concatenate([y[live], y[live] + np.array([1.0, 0.0]) * delta * scale[live],
                             y[live] + np.array([0.0, 1.0]) * delta * scale[live]])
        Pb = np.concatenate([P_rows[live]] * 3)
        kb = np.concatenate([k[live]] * 3)
        nb = np.concatenate([nsteps[live]] * 3)
        maxk = int(kb.max())
        stats = np.zeros((3 * L, maxk, N_STATS))
        Yend = np.zeros((3 * L, maxk, 2))
        status = np.zeros(3 * L, dtype=np.int64)
        integrator.advance(Yb, Pb, kb, nb, tables, stats, Yend, status)
        good = (status.reshape(3, L) == OK).all(axis=0)
        phi = Yb[:L]
        F = (phi - y[live]) / scale[live]
        J = np.empty((L, 2, 2))
        J[:, :, 0] = (Yb[L:2 * L] - phi) / scale[live] / delta
        J[:, :, 1] = (Yb[2 * L:] - phi) / scale[live] / delta
        eig = np.abs(np.linalg.eigvals(J)).max(axis=1)
        rad[live] = eig
        A = J - np.eye(2)[None]
        det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
        good &= np.abs(det) > 1e-12
        dz = np.empty((L, 2))
        safe = np.where(good, det, 1.0)
        dz[:, 0] = -(A[:, 1, 1] * F[:, 0] - A[:, 0, 1] * F[:, 1]) / safe
        dz[:, 1] = -(-A[:, 1, 0] * F[:, 0] + A[:, 0, 0] * F[:, 1]) / safe
        res = np.abs(F).max(axis=1)
        done = good & (res < SHOOT_RESIDUAL)
        ok[live[done]] = True
        step = ~done & good
        y[live[step]] += dz[step] * scale[live[step]]
        alive[live[~good]] = False
        too_far = np.abs((y - y0) / scale).max(axis=1) > SHOOT_REACH
        alive &= ~too_far
    ok &= rad < 1.0 - 1e-9
    ok &= np.abs((y - y0) / scale).max(axis=1) <= SHOOT_REACH
    return y, ok


def _minimal_period(states, p, k, tol):
    """Smallest divisor d of k with which the window's phase-0 states repeat.

    Shooting on the k-period map may land on an orbit of a shorter period
    that divides k; the reported orbit length is the shortest one.
    """
    scale = np.array([p[C_AMP], p[C_AMP] * p[C_OMEGA]])
    for d in range(1, k):
        if k % d == 0 and np.abs((states[d:] - states[:-d]) / scale).max() <= 100 * tol:
            return d
    return k


def _advance_rows(integrator, Y, P, status, rows, nper, nsteps, tables):
    """Advance the simulations ``rows`` by ``nper`` periods, updating Y and status in place.

    Returns the per-period statistics, end-of-period states and status of those rows.
    """
    stats = np.zeros((rows.size, int(nper.max()), N_STATS))
    Yend = np.zeros((rows.size, int(nper.max()), 2))
    st = status[rows].copy()
    Yr = Y[rows].copy()
    integrator.advance(Yr, P[rows], nper, nsteps[rows], tables, stats, Yend, st)
    status[rows] = st
    Y[rows] = Yr
    return stats, Yend, st


@dataclass
class _Run:
    """State of a batch on its way to the periodic steady state (arrays per simulation)."""

    cases: Cases
    integrator: Integrator
    nsteps: np.ndarray  # RK4 steps per period
    period: np.ndarray  # forcing period [s]
    maxp: np.ndarray  # cap on the periods integrated before the window
    hist: _History
    status: np.ndarray  # status code
    converged_k: np.ndarray  # orbit length found (0: not yet)
    method: np.ndarray  # "forward" or "shooting"
    Y: np.ndarray  # state at phase 0, shape (m, 2)

    @classmethod
    def start(cls, cases, settings, integrator):
        """Every simulation at rest at the static position; pre-check failures are INVALID_DESIGN."""
        m = len(cases.P)
        period = 1.0 / cases.frequency
        maxp = np.maximum(np.ceil(settings.max_time / period).astype(np.int64), 1)
        cap = max(int(maxp.max()), 3 * settings.max_orbit) + 2 * settings.max_orbit
        return cls(cases=cases, integrator=integrator, nsteps=settings.steps_per_period(cases.frequency),
                   period=period, maxp=maxp, hist=_History(m, cap),
                   status=np.where(cases.status == "ok", OK, INVALID_DESIGN).astype(np.int64),
                   converged_k=np.zeros(m, dtype=np.int64), method=np.full(m, "", dtype=object),
                   Y=np.zeros((m, 2)))

    def advance(self, rows, nper):
        """Integrate ``rows`` by ``nper`` periods from their state (see :func:`_advance_rows`)."""
        return _advance_rows(self.integrator, self.Y, self.cases.P, self.status, rows, nper, self.nsteps,
                             self.cases.tables)


def _check_orbits(run, alive, settings):
    """Mark the rows ``alive`` converged forward where an orbit length passes; returns (pending, near_k)."""
    pending = alive.copy()
    near_k = np.zeros(len(run.status), dtype=np.int64)
    for k in range(1, settings.max_orbit + 1):
        if pending.size == 0:
            break
        conv, near, _ = _orbit_check(run.hist, pending, run.cases.P, k, settings)
        run.converged_k[pending[conv]] = k
        run.method[pending[conv]] = "forward"
        fresh = pending[near & ~conv]
        near_k[fresh[near_k[fresh] == 0]] = k
        pending = pending[~conv]
    return pending, near_k


def _settle(run, settings):
    """Integrate period by period until every simulation has converged, failed or run out of time."""
    shoot_next = np.full(len(run.status), settings.min_periods, dtype=np.int64)
    while True:
        active = np.flatnonzero((run.status == OK) & (run.converged_k == 0) & (run.hist.count < run.maxp))
        if active.size == 0:
            break
        nper = np.ones(active.size, dtype=np.int64)  # one period per round, then the checks
        stats, Yend, st = run.advance(active, nper)
        okrows = st == OK
        alive = active[okrows]
        run.hist.push(alive, Yend[okrows], stats[okrows], nper[okrows])
        if alive.size == 0:
            continue
        pending, near_k = _check_orbits(run, alive, settings)
        if settings.shooting and pending.size:
            cand = pending[(near_k[pending] > 0) & (run.hist.count[pending] >= shoot_next[pending])]
            if cand.size:
                P, tables = run.cases.P, run.cases.tables
                ycand, ok = _shoot(run.Y[cand], P[cand], near_k[cand], run.nsteps[cand], tables, run.integrator)
                acc = cand[ok]
                run.Y[acc] = ycand[ok]
                run.converged_k[acc] = near_k[acc]
                run.method[acc] = "shooting"
                rej = cand[~ok]
                shoot_next[rej] = run.hist.count[rej] * 2


def _window(run, settings, msg):
    """Integrate the reporting window of every converged simulation; returns the figures (RESULT_FIELDS).

    A window that does not repeat with the orbit's period turns its
    simulation into NO_PERIODIC (message in ``msg``).
    """
    out = {name: np.full(len(run.status), np.nan) for name in RESULT_FIELDS}
    win = np.flatnonzero((run.status == OK) & (run.converged_k > 0))
    if win.size == 0:
        return out
    nper = run.converged_k[win] * settings.window_orbits
    stats, Yend, st = run.advance(win, nper)
    for r, i in enumerate(win):
        if st[r] != OK:
            continue
        k = run.converged_k[i]
        s = stats[r, :nper[r]]
        per_rms = np.sqrt(s[:, S_MEANSQ])
        if nper[r] > k and np.abs(per_rms[k:] - per_rms[:-k]).max() > 10 * settings.rms_rtol * per_rms.max():
            run.status[i] = NO_PERIODIC
            msg[i] = (f"{STATUS_MESSAGES[NO_PERIODIC]}: the {k}-period state found after "
                      f"{run.hist.count[i] * run.period[i]:.1f} s does not repeat over the window")
            continue
        run.converged_k[i] = _minimal_period(Yend[r, :nper[r]], run.cases.P[i], k, settings.state_tol)
        out["rms_acceleration"][i] = np.sqrt(s[:, S_MEANSQ].mean())
        out["peak_acceleration"][i] = s[:, S_PEAKACC].max()
        out["max_side_force"][i] = s[:, S_SIDE].max()
        out["travel_min"][i] = s[:, S_WMIN].min()
        out["travel_max"][i] = s[:, S_WMAX].max()
        out["stop_penetration"][i] = s[:, S_PEN].max()
        out["stop_force_peak"][i] = s[:, S_STOPF].max()
    return out


def _failure_messages(run, settings, msg):
    """Write the message of every simulation the driver failed (NO_PERIODIC, a kernel code) into ``msg``."""
    no_orbit = (run.status == OK) & (run.converged_k == 0)
    run.status[no_orbit] = NO_PERIODIC
    for i in np.flatnonzero(no_orbit):
        msg[i] = (f"{STATUS_MESSAGES[NO_PERIODIC]} within max_time = {settings.max_time:g} s "
                  f"(orbits of 1..{settings.max_orbit} periods searched)")
    period = run.period
    for code, text in STATUS_MESSAGES.items():
        if code == NO_PERIODIC:
            continue
        for i in np.flatnonzero(run.status == code):
            j = run.hist.count[i]
            msg[i] = f"{text} (in forcing period {j + 1} of the run, t = {j * period[i]:.2f}..{(j + 1) * period[i]:.2f} s)"


def simulate_cases(cases: Cases, settings: RideSettings = RideSettings(), integrator: Integrator = ISU) -> RideResult:
    """Run every simulation of ``cases`` to its periodic steady state.

    Parameters
    ----------
    cases : Cases
        From :func:`build_cases`.
    settings : RideSettings
    integrator : Integrator
        The compiled force law (default: the ISU model).

    Returns
    -------
    RideResult
        One entry per row of ``cases``; failed simulations carry their
        status code (:class:`~.results.Status`) and message.
    """
    run = _Run.start(cases, settings, integrator)
    _settle(run, settings)
    msg = np.array(cases.message, dtype=object)
    settle = run.hist.count * run.period
    converged = (run.status == OK) & (run.converged_k > 0)
    periodic_state = np.where(converged[:, None], run.Y, np.nan)  # before the window moves Y on
    out = _window(run, settings, msg)
    _failure_messages(run, settings, msg)
    ok = run.status == OK
    for name in RESULT_FIELDS:
        out[name][~ok] = np.nan
    return RideResult(
        status=np.where(ok, "ok", "failed").astype(object),
        status_code=run.status.copy(),
        message=np.where(ok, "", msg).astype(object),
        orbit_periods=np.where(ok, run.converged_k, 0),
        settle_time=np.where(ok, settle, np.nan),
        method=np.where(ok, run.method, "").astype(object),
        periodic_state=np.where(ok[:, None], periodic_state, np.nan),
        **out,
    )


def steady_trajectory(design, temperature_C, frequency, amplitude, params, eos="bb",
                      settings: RideSettings = RideSettings(), orbits=None):
    """Time history of one design's periodic steady state (and its start-up).

    Runs the steady-state driver, then records every step over ``orbits``
    whole orbits (default: the settings' window) from the periodic state.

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
                        temperature_C, frequency, amplitude, params, eos=eos)
    res = simulate_cases(cases, settings)
    out = res.to_dict(0)
    if out["status"] != "ok":
        out["history"] = None
        return out
    y0 = res.periodic_state[0]
    k = int(out["orbit_periods"])
    nper = (orbits or settings.window_orbits) * k
    nsteps = int(settings.steps_per_period(cases.frequency)[0])
    arr, code = ISU.trajectory(y0, cases.P[0], nsteps, nper, cases.tables)
    names = ("t", "x_s", "v_s", "w", "acc", "side_force", "spring_force", "damper_force", "motion_ratio")
    out["history"] = {n: arr[:, i] for i, n in enumerate(names)}
    return out
