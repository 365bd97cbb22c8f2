"""The driver's memory of each run: recent phase-0 states and per-period statistics, and the forward test.

A run is integrated period by period; :class:`History` keeps, in a ring
buffer, what the convergence test (:func:`orbit_check`) and the reading of a
non-periodic steady state need: the last phase-0 states and the last
periods' statistics (:data:`~.columns.STATS`).
"""
from __future__ import annotations

import numpy as np

from .columns import C_AMP, C_OMEGA, N_STATS, S_MEANSQ, S_PEAKACC, S_PEN, S_SIDE, S_STOPF, S_WMAX, S_WMIN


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

    def states(self, idx, j):
        """States after periods j (shape (len(idx), ...) of absolute period numbers)."""
        return self.S[idx.reshape((-1,) + (1,) * (j.ndim - 1)), j % self.depth]

    def rms(self, idx, j):
        """Per-period RMS of periods j."""
        return np.sqrt(self.stats[idx.reshape((-1,) + (1,) * (j.ndim - 1)), j % self.depth, S_MEANSQ])


def orbit_check(hist, idx, P, k, settings):
    """Convergence test of orbit length k for rows idx.

    Returns (converged, near, e_now): converged by the forward criterion;
    near means the trajectory contracts towards a k-periodic state within the
    shooting trigger; e_now the scaled k-periodic residual.
    """
    c = hist.count[idx]
    enough = c >= max(settings.min_periods, 3 * k)
    cc = np.where(enough, c, 3 * k)
    a = cc[:, None] - np.arange(k)[None, :]
    scale_x = P[idx, C_AMP][:, None]
    scale_v = (P[idx, C_AMP] * P[idx, C_OMEGA])[:, None]

    def res(j):
        d = hist.states(idx, j) - hist.states(idx, j - k)
        return np.maximum(np.abs(d[..., 0]) / scale_x, np.abs(d[..., 1]) / scale_v).max(axis=1)

    e_now = res(a)
    e_prev = res(a - k)
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.where(e_prev > 0, e_now / e_prev, 0.0)
        remaining = np.where(rho < 1.0, e_now * (1.0 + rho / (1.0 - rho)), np.inf)
    tiny = e_now < 1e-12
    rms_now = hist.rms(idx, a)
    rms_prev = hist.rms(idx, a - k)
    rms_ok = (np.abs(rms_now - rms_prev) <= settings.rms_rtol * np.maximum(rms_now, 1e-9)).all(axis=1)
    converged = enough & rms_ok & ((remaining <= settings.state_tol) | tiny)
    near = enough & (e_now < settings.shooting_trigger) & ((rho < 0.95) | (e_now < 1e-3))
    return converged, near, e_now


def figures(s):
    """RESULT_FIELDS over a block of per-period statistics, shape (periods, N_STATS)."""
    return {"rms_acceleration": np.sqrt(s[:, S_MEANSQ].mean()), "peak_acceleration": s[:, S_PEAKACC].max(),
            "max_side_force": s[:, S_SIDE].max(), "travel_min": s[:, S_WMIN].min(),
            "travel_max": s[:, S_WMAX].max(), "stop_penetration": s[:, S_PEN].max(),
            "stop_force_peak": s[:, S_STOPF].max()}
