"""Compiled fixed-step RK4 integration of a batch of simulations around a force law.

The step divides the forcing period exactly; a whole batch of designs x
conditions is integrated in one call, period by period, writing per-period
statistics (:data:`~.columns.STATS`) and the state at each period's end.

The stepping functions are written once below as plain templates that call a
global ``forces``; :class:`Integrator` compiles one copy of them per force law,
with ``forces`` (and the copies' own ``_rk4``, ``_step``) bound in a namespace
of its own. Copies, not closures: numba keys the disk cache of a closure on the
pickled cells, and a dispatcher pickles with a random per-process UUID, so a
closure over the force law got a new cache entry (~250 KB, ~1.5 s of compile)
in every process. A copy has no cells; its cache files carry a hash of the
sources it is compiled from in their name, so editing any of those modules
(numba itself only watches the file of the cached function) compiles afresh.
"""
from __future__ import annotations

import hashlib
import inspect
import types

import numpy as np
from numba import njit

from .columns import C_LJA, C_LRE, C_OMEGA, S_MEANSQ, S_PEAKACC, S_PEN, S_SIDE, S_STOPF, S_WMAX, S_WMIN
from .. import linkage as _linkage
from .results import OK

SUBSTEPS = 16  # A step whose trial stages leave the reach is redone in this many substeps.
SOURCE_HASH_CHARS = 12  # Hex digits of the sources' hash in the cache files' names.


class Integrator:
    """Compiled RK4 stepping and period driver around a force law.

    ``forces(t, xs, vs, p, tab_lnp)`` must be a numba dispatcher returning
    (acc, F_cs, w, F_k, F_c, G, F_stop, code) like :func:`~.forces.isu_forces`.
    The ISU model uses :data:`~.forces.ISU`; the tests build one around a
    linear spring-damper to check the integrator and the steady-state driver
    against a closed-form solution.

    Parameters
    ----------
    forces : numba dispatcher
        The force law.
    sources : tuple of module, optional
        The modules the force law is compiled from. When given, the compiled
        functions are cached on disk under names that carry the hash of these
        sources and of this module; without them nothing is cached.

    Attributes
    ----------
    rk4, step : numba dispatchers
        One RK4 step, and one step redone in substeps near the reach.
    advance : numba dispatcher
        ``advance(Y, P, nper, nsteps, tab_lnp, stats, Yend, status)``, see :func:`_advance`.
    trajectory : numba dispatcher
        ``trajectory(y0, p, nsteps, nper, tab_lnp) -> (out, code)``, see :func:`_trajectory`.
    """

    def __init__(self, forces, sources=None):
        self.forces = forces
        cache = sources is not None
        tag = _source_hash(sources + (inspect.getmodule(_advance),)) if cache else "nocache"
        ns = dict(globals())
        ns["forces"] = forces
        self.rk4 = ns["_rk4"] = _compile(_rk4, ns, tag, cache)
        self.step = ns["_step"] = _compile(_step, ns, tag, cache)
        self.advance = _compile(_advance, ns, tag, cache)
        self.trajectory = _compile(_trajectory, ns, tag, cache)


def _source_hash(modules):
    """Hash of the source text of ``modules`` (hex, SOURCE_HASH_CHARS digits)."""
    h = hashlib.sha1()
    for m in modules:
        h.update(inspect.getsource(m).encode())
    return h.hexdigest()[:SOURCE_HASH_CHARS]


def _compile(template, namespace, tag, cache):
    """Compile a copy of ``template`` whose globals are ``namespace``, named ``<name>_<tag>``."""
    fn = types.FunctionType(template.__code__, namespace, template.__name__)
    fn.__qualname__ = f"{template.__name__}_{tag}"
    fn.__doc__ = template.__doc__
    return njit(cache=cache)(fn)


# -- templates: compiled per force law by Integrator, never called as Python --------------
# ``forces``, ``_rk4`` and ``_step`` are bound in each copy's namespace.

def _rk4(t, xs, vs, dt, p, tab_lnp):
    """One classical RK4 step; returns (xs, vs, code) with code != 0 if a trial stage failed."""
    a1 = forces(t, xs, vs, p, tab_lnp)  # noqa: F821 (bound by Integrator)
    h2 = 0.5 * dt
    a2 = forces(t + h2, xs + h2 * vs, vs + h2 * a1[0], p, tab_lnp)  # noqa: F821
    if a2[7] != OK:
        return xs, vs, a2[7]
    v2 = vs + h2 * a1[0]
    a3 = forces(t + h2, xs + h2 * v2, vs + h2 * a2[0], p, tab_lnp)  # noqa: F821
    if a3[7] != OK:
        return xs, vs, a3[7]
    v3 = vs + h2 * a2[0]
    a4 = forces(t + dt, xs + dt * v3, vs + dt * a3[0], p, tab_lnp)  # noqa: F821
    if a4[7] != OK:
        return xs, vs, a4[7]
    v4 = vs + dt * a3[0]
    xn = xs + dt / 6.0 * (vs + 2.0 * v2 + 2.0 * v3 + v4)
    vn = vs + dt / 6.0 * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0])
    return xn, vn, OK


def _step(t, xs, vs, dt, p, tab_lnp):
    """RK4 step, redone in substeps if a trial stage leaves the model's reach.

    Returns (xs, vs, code); code != 0 only when the trajectory itself (a
    substep's starting point) or a substep's trial stages leave the reach.
    """
    xn, vn, code = _rk4(t, xs, vs, dt, p, tab_lnp)  # noqa: F821
    if code == OK:
        return xn, vn, OK
    hs = dt / SUBSTEPS
    for m in range(SUBSTEPS):
        ts = t + m * hs
        if m > 0:
            chk = forces(ts, xs, vs, p, tab_lnp)  # noqa: F821
            if chk[7] != OK:
                return xs, vs, chk[7]
        xs, vs, code = _rk4(ts, xs, vs, hs, p, tab_lnp)  # noqa: F821
        if code != OK:
            return xs, vs, code
    return xs, vs, OK


def _advance(Y, P, nper, nsteps, tab_lnp, stats, Yend, status):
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
                f = forces(t, xs, vs, p, tab_lnp)  # noqa: F821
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
                xs, vs, code = _step(t, xs, vs, dt, p, tab_lnp)  # noqa: F821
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


def _trajectory(y0, p, nsteps, nper, tab_lnp):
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
        f = forces(t, xs, vs, p, tab_lnp)  # noqa: F821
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
        xs, vs, code = _step(t, xs, vs, dt, p, tab_lnp)  # noqa: F821
        if code != OK:
            break
    return out, code
