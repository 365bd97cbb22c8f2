"""Compiled fixed-step RK4 integration of a batch of simulations around a force law.

The step divides the forcing period exactly; a whole batch of designs x
conditions is integrated in one call, period by period, writing per-period
statistics (:data:`~.columns.STATS`) and the state at each period's end.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .columns import C_LJA, C_LRE, C_OMEGA, S_MEANSQ, S_PEAKACC, S_PEN, S_SIDE, S_STOPF, S_WMAX, S_WMIN
from .. import linkage as _linkage
from .results import OK

SUBSTEPS = 16  # A step whose trial stages leave the reach is redone in this many substeps.


class Integrator:
    """Compiled RK4 stepping and period driver around a force law.

    ``forces(t, xs, vs, p, tab_lnp)`` must return (acc, F_cs, w, F_k, F_c, G,
    F_stop, code) like :func:`~.forces.isu_forces`. The ISU model uses
    :data:`~.forces.ISU`; the tests build one around a linear spring-damper to
    check the integrator and the steady-state driver against a closed-form
    solution.

    Attributes
    ----------
    rk4, step : numba dispatchers
        One RK4 step, and one step redone in substeps near the reach.
    advance : numba dispatcher
        ``advance(Y, P, nper, nsteps, tab_lnp, stats, Yend, status)``, see :func:`_make_advance`.
    trajectory : numba dispatcher
        ``trajectory(y0, p, nsteps, nper, tab_lnp) -> (out, code)``, see :func:`_make_trajectory`.
    """

    def __init__(self, forces):
        self.forces = forces
        self.rk4 = _make_rk4(forces)
        self.step = _make_step(forces, self.rk4)
        self.advance = _make_advance(forces, self.step)
        self.trajectory = _make_trajectory(forces, self.step)


def _make_rk4(forces):
    @njit(cache=True)
    def _rk4(t, xs, vs, dt, p, tab_lnp):
        """One classical RK4 step; returns (xs, vs, code) with code != 0 if a trial stage failed."""
        a1 = forces(t, xs, vs, p, tab_lnp)
        h2 = 0.5 * dt
        a2 = forces(t + h2, xs + h2 * vs, vs + h2 * a1[0], p, tab_lnp)
        if a2[7] != OK:
            return xs, vs, a2[7]
        v2 = vs + h2 * a1[0]
        a3 = forces(t + h2, xs + h2 * v2, vs + h2 * a2[0], p, tab_lnp)
        if a3[7] != OK:
            return xs, vs, a3[7]
        v3 = vs + h2 * a2[0]
        a4 = forces(t + dt, xs + dt * v3, vs + dt * a3[0], p, tab_lnp)
        if a4[7] != OK:
            return xs, vs, a4[7]
        v4 = vs + dt * a3[0]
        xn = xs + dt / 6.0 * (vs + 2.0 * v2 + 2.0 * v3 + v4)
        vn = vs + dt / 6.0 * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0])
        return xn, vn, OK

    return _rk4


def _make_step(forces, _rk4):
    @njit(cache=True)
    def _step(t, xs, vs, dt, p, tab_lnp):
        """RK4 step, redone in substeps if a trial stage leaves the model's reach.

        Returns (xs, vs, code); code != 0 only when the trajectory itself (a
        substep's starting point) or a substep's trial stages leave the reach.
        """
        xn, vn, code = _rk4(t, xs, vs, dt, p, tab_lnp)
        if code == OK:
            return xn, vn, OK
        hs = dt / SUBSTEPS
        for m in range(SUBSTEPS):
            ts = t + m * hs
            if m > 0:
                chk = forces(ts, xs, vs, p, tab_lnp)
                if chk[7] != OK:
                    return xs, vs, chk[7]
            xs, vs, code = _rk4(ts, xs, vs, hs, p, tab_lnp)
            if code != OK:
                return xs, vs, code
        return xs, vs, OK

    return _step


def _make_advance(forces, _step):
    @njit(cache=True)
    def advance(Y, P, nper, nsteps, tab_lnp, stats, Yend, status):
        """Integrate each simulation ``nper[i]`` forcing periods from phase 0.

        Parameters
        ----------
        Y : ndarray, shape (n, 2)
            State (x_s [m], x_s' [m/s]) at phase 0; overwritten with the final state.
        P : ndarray, shape (n, N_COLS)
            Parameter rows.
        nper, nsteps : ndarray of int, shape (n,)
            Periods to integrate (0 skips the row) and RK4 steps per period.
        tab_lnp : ndarray, shape (n_tables, n_points)
            ln P of the reference-EOS tables (a dummy row when none is used).
        stats : ndarray, shape (n, max(nper), N_STATS)
            Per-period statistics (output).
        Yend : ndarray, shape (n, max(nper), 2)
            State at the end of each period (output).
        status : ndarray of int, shape (n,)
            Set to a failure code when the trajectory leaves the model's reach;
            rows with a nonzero status are skipped.
        """
        n = Y.shape[0]
        for i in range(n):
            if nper[i] == 0 or status[i] != OK:
                continue
            p = P[i]
            N = nsteps[i]
            dt = 2.0 * np.pi / p[C_OMEGA] / N
            xs = Y[i, 0]
            vs = Y[i, 1]
            for k in range(nper[i]):
                sq = 0.0
                peak = 0.0
                side = 0.0
                wmin = np.inf
                wmax = -np.inf
                stopf = 0.0
                for s in range(N):
                    t = s * dt
                    f = forces(t, xs, vs, p, tab_lnp)
                    if f[7] != OK:
                        status[i] = f[7]
                        break
                    acc = f[0]
                    sq += acc * acc
                    peak = max(peak, abs(acc))
                    side = max(side, abs(f[1]))
                    wmin = min(wmin, f[2])
                    wmax = max(wmax, f[2])
                    stopf = max(stopf, abs(f[6]))
                    xs, vs, code = _step(t, xs, vs, dt, p, tab_lnp)
                    if code != OK:
                        status[i] = code
                        break
                if status[i] != OK:
                    break
                stats[i, k, S_MEANSQ] = sq / N
                stats[i, k, S_PEAKACC] = peak
                stats[i, k, S_SIDE] = side
                stats[i, k, S_WMIN] = wmin
                stats[i, k, S_WMAX] = wmax
                # The deepest travel past either stop: at the period's extremes of w.
                stats[i, k, S_PEN] = max(_linkage.stop_penetration(wmax, p[C_LJA], p[C_LRE]),
                                         _linkage.stop_penetration(wmin, p[C_LJA], p[C_LRE]))
                stats[i, k, S_STOPF] = stopf
                Yend[i, k, 0] = xs
                Yend[i, k, 1] = vs
            Y[i, 0] = xs
            Y[i, 1] = vs

    return advance


def _make_trajectory(forces, _step):
    @njit(cache=True)
    def trajectory(y0, p, nsteps, nper, tab_lnp):
        """Time history of one simulation over ``nper`` periods from state y0 at phase 0.

        Returns an array of shape (nper * nsteps + 1, 9): t, x_s, x_s', w, acc,
        F_cs, F_k, F_c, G (the last row at the end time), and the status code.
        """
        dt = 2.0 * np.pi / p[C_OMEGA] / nsteps
        out = np.full((nper * nsteps + 1, 9), np.nan)
        xs = y0[0]
        vs = y0[1]
        code = OK
        for k in range(nper * nsteps + 1):
            t = (k % nsteps) * dt
            f = forces(t, xs, vs, p, tab_lnp)
            out[k, 0] = k * dt
            out[k, 1] = xs
            out[k, 2] = vs
            if f[7] != OK:
                code = f[7]
                break
            out[k, 3] = f[2]
            out[k, 4] = f[0]
            out[k, 5] = f[1]
            out[k, 6] = f[3]
            out[k, 7] = f[4]
            out[k, 8] = f[5]
            if k == nper * nsteps:
                break
            xs, vs, code = _step(t, xs, vs, dt, p, tab_lnp)
            if code != OK:
                break
        return out, code

    return trajectory
