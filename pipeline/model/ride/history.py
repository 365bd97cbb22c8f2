"""The driver's memory of each run: recent phase-0 states and per-period statistics, and the forward test.

A run is integrated period by period; :class:`History` keeps, in a ring
buffer, what the convergence test (:func:`orbit_check`) and the reading of a
non-periodic steady state need: the last phase-0 states and the last
periods' statistics (:data:`~.columns.STATS`).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .columns import C_AMP, C_OMEGA, N_STATS, S_MEANSQ, S_PEAKACC, S_PEN, S_SIDE, S_STOPF, S_WMAX, S_WMIN
from .results import RESULT_FIELDS

if len(RESULT_FIELDS) != 7:
    raise ImportError("history.window_figures writes the 7 RESULT_FIELDS: keep them in step")


class History:
    """Ring buffer of each simulation's last phase-0 states and per-period statistics.

    Entry j is the state after period j (entry 0 the start), with the
    statistics of period j; ``count`` is the number of periods run.
    """

    def __init__(self, y0, depth):
        m = len(y0)
        self.depth = depth
        self.S = np.zeros((m, depth, 2))
        self.S[:, 0] = y0
        self.stats = np.zeros((m, depth, N_STATS))
        self.count = np.zeros(m, dtype=np.int64)

    def push(self, idx, Yend, stats, nper):
        for j in range(int(nper.max(initial=0))):
            has = nper > j
            rows = idx[has]
            pos = (self.count[rows] + 1 + j) % self.depth
            self.S[rows, pos] = Yend[has, j]
            self.stats[rows, pos] = stats[has, j]
        self.count[idx] += nper


def orbit_checks(hist, idx, P, settings):
    """Convergence test of every orbit length 1..max_orbit for rows idx (compiled: :func:`_orbit_checks`).

    Returns (conv_k, near_k, near_e) per row: the shortest orbit length that
    converged by the forward criterion (0: none); the shortest one, below
    it, that the trajectory contracts towards within the shooting trigger
    (0: none) and its scaled k-periodic residual (inf: none).
    """
    return _orbit_checks(hist.S, hist.stats, hist.count, hist.depth, idx, P[:, C_AMP], P[:, C_OMEGA],
                         settings.max_orbit, settings.min_periods, settings.rms_rtol, settings.state_tol,
                         settings.shooting_trigger)


@njit(cache=True)
def _orbit_checks(S, stats, count, depth, idx, amp, omega, max_orbit, min_periods, rms_rtol, state_tol, trigger):
    """Orbit length k of each row idx[r], tested for k = 1, 2, ... until one converges.

    For orbit length k after c periods (at least max(min_periods, 3k)): the
    scaled k-periodic residual ``e_now`` is the largest
    max(|dx_s| / A, |dx_s'| / (A 2 pi f)) between the states after periods
    c - q and c - q - k, q < k; ``e_prev`` the same k periods earlier; their
    ratio ``rho`` the contraction per orbit. Converged: the per-period RMS
    repeats with period k to ``rms_rtol`` and the extrapolated remaining
    distance ``e_now (1 + rho / (1 - rho))`` is within ``state_tol`` (or
    ``e_now`` below 1e-12). Near: ``e_now`` below the shooting trigger and
    contracting (rho < 0.95, or e_now < 1e-3).
    """
    m = idx.shape[0]
    conv_k = np.zeros(m, dtype=np.int64)
    near_k = np.zeros(m, dtype=np.int64)
    near_e = np.full(m, np.inf)
    for r in range(m):
        i = idx[r]
        c = count[i]
        sx = amp[i]
        sv = amp[i] * omega[i]
        for k in range(1, max_orbit + 1):
            if c < max(min_periods, 3 * k):
                break  # too few periods for this and every longer orbit
            e_now = 0.0
            e_prev = 0.0
            rms_ok = True
            for q in range(k):
                j0 = (c - q) % depth
                j1 = (c - q - k) % depth
                j2 = (c - q - 2 * k) % depth
                e_now = max(e_now, max(abs(S[i, j0, 0] - S[i, j1, 0]) / sx, abs(S[i, j0, 1] - S[i, j1, 1]) / sv))
                e_prev = max(e_prev, max(abs(S[i, j1, 0] - S[i, j2, 0]) / sx, abs(S[i, j1, 1] - S[i, j2, 1]) / sv))
                rms_now = np.sqrt(stats[i, j0, S_MEANSQ])
                rms_prev = np.sqrt(stats[i, j1, S_MEANSQ])
                if not abs(rms_now - rms_prev) <= rms_rtol * max(rms_now, 1e-9):
                    rms_ok = False
            rho = e_now / e_prev if e_prev > 0 else 0.0
            remaining = e_now * (1.0 + rho / (1.0 - rho)) if rho < 1.0 else np.inf
            if rms_ok and (remaining <= state_tol or e_now < 1e-12):
                conv_k[r] = k
                break
            if near_k[r] == 0 and e_now < trigger and (rho < 0.95 or e_now < 1e-3):
                near_k[r] = k
                near_e[r] = e_now
    return conv_k, near_k, near_e


#: A window repeats with a shorter period d when its states agree to this x state_tol.
MIN_PERIOD_FACTOR = 100


@njit(cache=True)
def window_readings(stats, Yend, nper, k, amp, omega, rms_rtol, state_tol):
    """Read the reporting window of each row r: nper[r] periods run on from a state converged with orbit length k[r].

    Parameters
    ----------
    stats, Yend : ndarray, shape (n, max(nper), N_STATS) and (n, max(nper), 2)
        The window's per-period statistics and phase-0 end states.
    nper, k : ndarray of int, shape (n,)
        Periods in the window and the orbit length it was run for.
    amp, omega : ndarray, shape (n,)
        Road amplitude [m] and angular frequency [rad/s] (the states' scales A and A omega).
    rms_rtol, state_tol : float
        RideSettings' tolerances.

    Returns
    -------
    repeats : ndarray of bool, shape (n,)
        Whether the per-period RMS repeats with period k to 10 rms_rtol of
        its largest value (else the window is not the steady state yet).
    k_min : ndarray of int, shape (n,)
        The shortest period d dividing k with which the window's states
        repeat to MIN_PERIOD_FACTOR state_tol (shooting on the k-period map
        may land on an orbit of a shorter period); k when none does.
    figs : ndarray, shape (n, 7)
        :func:`window_figures` of each window (NaN where it does not repeat).
    """
    n = stats.shape[0]
    repeats = np.ones(n, dtype=np.bool_)
    k_min = k.copy()
    figs = np.full((n, 7), np.nan)
    for r in range(n):
        m = nper[r]
        kr = k[r]
        top = 0.0
        for j in range(m):
            top = max(top, np.sqrt(stats[r, j, S_MEANSQ]))
        worst = 0.0
        for j in range(m - kr):
            worst = max(worst, abs(np.sqrt(stats[r, j + kr, S_MEANSQ]) - np.sqrt(stats[r, j, S_MEANSQ])))
        if worst > 10.0 * rms_rtol * top:
            repeats[r] = False
            continue
        sx = amp[r]
        sv = amp[r] * omega[r]
        for d in range(1, kr):
            if kr % d != 0:
                continue
            e = 0.0
            for j in range(m - d):
                e = max(e, abs(Yend[r, j + d, 0] - Yend[r, j, 0]) / sx, abs(Yend[r, j + d, 1] - Yend[r, j, 1]) / sv)
            if e <= MIN_PERIOD_FACTOR * state_tol:
                k_min[r] = d
                break
        figs[r] = window_figures(stats[r, :m])
    return repeats, k_min, figs


@njit(cache=True)
def window_figures(s):
    """RESULT_FIELDS, in that order, over a block of per-period statistics s (periods, N_STATS): the RMS of
    the periods' mean squares, the largest peaks, penetration and stop force, the travel's extremes."""
    out = np.empty(7)
    msq = 0.0
    for c, col in enumerate((S_PEAKACC, S_SIDE, S_WMIN, S_WMAX, S_PEN, S_STOPF)):
        out[c + 1] = s[0, col]
    for j in range(s.shape[0]):
        msq += s[j, S_MEANSQ]
        out[1] = max(out[1], s[j, S_PEAKACC])
        out[2] = max(out[2], s[j, S_SIDE])
        out[3] = min(out[3], s[j, S_WMIN])
        out[4] = max(out[4], s[j, S_WMAX])
        out[5] = max(out[5], s[j, S_PEN])
        out[6] = max(out[6], s[j, S_STOPF])
    out[0] = np.sqrt(msq / s.shape[0])
    return out


def figures(s):
    """:func:`window_figures` by name (RESULT_FIELDS)."""
    return dict(zip(RESULT_FIELDS, window_figures(np.ascontiguousarray(s))))
