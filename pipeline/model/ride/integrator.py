"""Compiled fixed-step RK4 integration of a batch of simulations around a force law (MODEL.md section 6,
paper Eqs. 35-37).

The step divides the forcing period exactly; a whole batch of designs x
conditions is integrated in one call, period by period, writing per-period
statistics (:data:`~.columns.STATS`) and the state at each period's end
(:func:`_advance`), or one simulation's time history (:func:`_trajectory`).
The step itself, its substeps at the force law's kinks and the running
statistics of a period are :mod:`.stepping`'s.

Numba increments and decrements the reference count of every array passed
to a compiled function it calls, by atomic operations that cost more than a
stage of the force law and keep the core from overlapping the work around
them. So the law (:func:`~.forces.isu_law`), the trial step and its running
statistics are inlined into their callers (numba's ``inline="always"``,
:data:`INLINED`): a smooth step went from 0.45 to 0.18 us with the same
results to the last bit. The refined paths (``_substeps``,
``_nested_substeps``) stay calls, made once per refined step; inlining them
too trebled the compile time (1 to 3 minutes) for no measured gain.

The stepping functions are written once as plain templates that call a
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
import sys
import types

import numpy as np
from numba import njit
from numba.extending import register_jitable

from .columns import C_LJA, C_LRE, C_OMEGA, S_MEANSQ, S_PEAKACC, S_PEN, S_SIDE, S_STOPF, S_WMAX, S_WMIN
from .. import linkage as _linkage
from . import stepping as _stepping
from .results import OK
# The step's names the drivers use, and those imported from here by the force laws and the terrain kernel.
from .stepping import (F_ACC, F_CODE, F_DAMPER, F_G, F_REGIME, F_SIDE, F_SPRING, F_STIFF, F_W, FINE, N_RUN,  # noqa: F401
                       R_PEAK, R_SIDE, R_SQ, R_STOPF, R_WMAX, R_WMIN, SMOOTH, STIFF, SUBSTEPS, _across_pieces,
                       _first_sample, _period_start, _refined_peak)

#: The templates numba inlines into their callers (module docstring).
INLINED = ("_rk4", "_step")
SOURCE_HASH_CHARS = 12  # Hex digits of the sources' hash in the cache files' names.


class Integrator:
    """Compiled RK4 stepping and period driver around a force law.

    ``forces(sin_phase, cos_phase, xs, vs, p, tables)`` must be a numba
    dispatcher returning (acc, F_cs, w, F_k, F_c, G, F_stop, code, regime,
    stiff) like :func:`~.forces.isu_law`, the road's phase 2 pi f t given by
    its sine and cosine: ``code`` != OK for a state the model cannot
    represent, ``regime`` the piece of a piecewise law the state is on and
    ``stiff`` the refinement that piece needs (:mod:`.stepping`). The
    ISU model uses :data:`~.forces.ISU`; the tests build one around a linear
    spring-damper to check the integrator and the steady-state driver
    against a closed-form solution.

    Parameters
    ----------
    forces : numba dispatcher
        The force law.
    sources : tuple of module, optional
        The modules the force law is compiled from. When given, the compiled
        functions are cached on disk under names that carry the hash of these
        sources, of this module and of :mod:`.stepping`; without them nothing is cached.

    Attributes
    ----------
    advance : numba dispatcher
        ``advance(Y, P, nper, nsteps, nsub, nstiff, tables, stats, Yend, status)``, see :func:`_advance`.
    trajectory : numba dispatcher
        ``trajectory(y0, p, nsteps, nper, nsub, nstiff, tables) -> (out, code)``, see :func:`_trajectory`.
    """

    def __init__(self, forces, sources=None):
        self.forces = forces
        cache = sources is not None
        tag = _source_hash(sources + (sys.modules[__name__], _stepping)) if cache else "nocache"
        ns = {**vars(_stepping), **globals()}  # one namespace for the step's templates and the drivers
        ns["forces"] = forces
        for name in ("_rk4", "_substeps", "_nested_substeps", "_step"):
            ns[name] = _compile(getattr(_stepping, name), ns, tag, cache, inline=name in INLINED)
        self.advance = _compile(_advance, ns, tag, cache)
        self.trajectory = _compile(_trajectory, ns, tag, cache)


def compiled(template, namespace, sources):
    """``template`` compiled with the globals ``namespace``, cached on disk under the hash of ``sources``."""
    return _compile(template, namespace, _source_hash(tuple(sources)), True)


def _source_hash(modules):
    """Hash of the source text of ``modules`` (hex, SOURCE_HASH_CHARS digits)."""
    h = hashlib.sha1()
    for m in modules:
        h.update(inspect.getsource(m).encode())
    return h.hexdigest()[:SOURCE_HASH_CHARS]


def _compile(template, namespace, tag, cache, inline=False):
    """Compile a copy of ``template`` whose globals are ``namespace``, named ``<name>_<tag>`` (inlined into
    its callers by numba when ``inline``)."""
    fn = types.FunctionType(template.__code__, namespace, template.__name__)
    fn.__qualname__ = f"{template.__name__}_{tag}"
    fn.__doc__ = template.__doc__
    return njit(cache=cache, inline="always" if inline else "never")(fn)


@register_jitable
def _phase_table(N):
    """sin and cos of the road's phase at every half step of a period of N steps, shape (2N + 1, 2)."""
    ph = np.empty((2 * N + 1, 2))
    for j in range(2 * N + 1):
        ph[j, 0] = np.sin(np.pi * j / N)
        ph[j, 1] = np.cos(np.pi * j / N)
    return ph


@register_jitable
def _phase_tables(nsteps):
    """The phase table of every distinct step count of ``nsteps``: (phase tables, slot of each row).

    A batch mixes frequencies row by row; tabulating each count once spares
    the sines and cosines of a table per row and call.
    """
    n = nsteps.shape[0]
    counts = np.zeros(max(n, 1), dtype=np.int64)
    slot = np.zeros(n, dtype=np.int64)
    nu = 0
    for i in range(n):
        u = 0
        while u < nu and counts[u] != nsteps[i]:
            u += 1
        if u == nu:
            counts[nu] = nsteps[i]
            nu += 1
        slot[i] = u
    longest = 1
    for u in range(nu):
        longest = max(longest, counts[u])
    ph = np.zeros((max(nu, 1), 2 * longest + 1, 2))
    for u in range(nu):
        ph[u, :2 * counts[u] + 1] = _phase_table(counts[u])
    return ph, slot


# -- templates: compiled per force law by Integrator, never called as Python --------------
# ``forces`` and the step's templates (:mod:`.stepping`) are bound in each copy's namespace.

def _advance(Y, P, nper, nsteps, nsub, nstiff, tables, stats, Yend, status):
    """Integrate each simulation ``nper[i]`` forcing periods from phase 0.

    Parameters
    ----------
    Y : ndarray, shape (n, 2)
        State (x_s [m], x_s' [m/s]) at phase 0; overwritten with the final state.
    P : ndarray, shape (n, N_COLS)
        Parameter rows.
    nper, nsteps : ndarray of int, shape (n,)
        Periods to integrate (0 skips the row) and RK4 steps per period.
    nsub, nstiff : ndarray of int, shape (n,)
        Substeps of a step that straddles a change of the law's piece or
        touches a piece that needs fine substeps, and of a step that touches
        a stiff piece (1: none).
    tables : ndarray, shape (n_tables, n_points)
        The force law's tables (for the ISU, :attr:`~.cases.Cases.tables`; a dummy row when none is used).
    stats : ndarray, shape (n, max(nper), N_STATS)
        Per-period statistics (output).
    Yend : ndarray, shape (n, max(nper), 2)
        State at the end of each period (output).
    status : ndarray of int, shape (n,)
        Set to a failure code when the trajectory leaves the model's reach;
        rows with a nonzero status are skipped.
    """
    n = Y.shape[0]
    st = np.empty(N_RUN)
    phases, slot = _phase_tables(nsteps)
    for i in range(n):
        if nper[i] == 0 or status[i] != OK:
            continue
        p = P[i]
        N = nsteps[i]
        m = nsub[i]
        ms = nstiff[i]
        ph = phases[slot[i]]
        dt = 2.0 * np.pi / p[C_OMEGA] / N
        xs = Y[i, 0]
        vs = Y[i, 1]
        f = forces(0.0, 1.0, xs, vs, p, tables)  # noqa: F821
        if f[F_CODE] != OK:
            status[i] = f[F_CODE]
            continue
        _first_sample(st, f)
        for k in range(nper[i]):
            _period_start(st, f)
            for s in range(N):
                xs, vs, code, f = _step(s, xs, vs, dt, f, ph, m, ms, p, tables, st)  # noqa: F821
                if code != OK:
                    status[i] = code
                    break
            if status[i] != OK:
                break
            stats[i, k, S_MEANSQ] = st[R_SQ] / (N * dt)
            stats[i, k, S_PEAKACC] = st[R_PEAK]
            stats[i, k, S_SIDE] = st[R_SIDE]
            stats[i, k, S_WMIN] = st[R_WMIN]
            stats[i, k, S_WMAX] = st[R_WMAX]
            # The deepest travel past either stop: at the period's extremes of w.
            stats[i, k, S_PEN] = max(_linkage.stop_penetration(st[R_WMAX], p[C_LJA], p[C_LRE]),
                                     _linkage.stop_penetration(st[R_WMIN], p[C_LJA], p[C_LRE]))
            stats[i, k, S_STOPF] = st[R_STOPF]
            Yend[i, k, 0] = xs
            Yend[i, k, 1] = vs
        Y[i, 0] = xs
        Y[i, 1] = vs


def _trajectory(y0, p, nsteps, nper, nsub, nstiff, tables):
    """Time history of one simulation over ``nper`` periods from state y0 at phase 0.

    Returns an array of shape (nper * nsteps + 1, 9): t, x_s, x_s', w, acc,
    F_cs, F_k, F_c, G at every step (substeps are not recorded; the last row
    at the end time), and the status code.
    """
    dt = 2.0 * np.pi / p[C_OMEGA] / nsteps
    ph = _phase_table(nsteps)
    out = np.full((nper * nsteps + 1, 9), np.nan)
    st = np.zeros(N_RUN)
    xs = y0[0]
    vs = y0[1]
    f = forces(0.0, 1.0, xs, vs, p, tables)  # noqa: F821
    code = f[F_CODE]
    for k in range(nper * nsteps + 1):
        out[k, 0] = k * dt
        out[k, 1] = xs
        out[k, 2] = vs
        if code != OK:
            break
        out[k, 3] = f[F_W]
        out[k, 4] = f[F_ACC]
        out[k, 5] = f[F_SIDE]
        out[k, 6] = f[F_SPRING]
        out[k, 7] = f[F_DAMPER]
        out[k, 8] = f[F_G]
        if k == nper * nsteps:
            break
        xs, vs, code, f = _step(k % nsteps, xs, vs, dt, f, ph, nsub, nstiff, p, tables, st)  # noqa: F821
    return out, code
