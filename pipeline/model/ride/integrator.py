"""Compiled fixed-step RK4 integration of a batch of simulations around a force law.

The step divides the forcing period exactly; a whole batch of designs x
conditions is integrated in one call, period by period, writing per-period
statistics (:data:`~.columns.STATS`) and the state at each period's end.

A force law is piecewise smooth: it reports which piece (``regime``) a state
is on and how finely that piece must be stepped (``stiff``: :data:`SMOOTH`,
:data:`STIFF`, :data:`FINE`). For the ISU the pieces are the damper's two
strokes between the stops (smooth), the stop past its damping ramp (stiff:
1e7 N/m under 3000 kg), the damping ramp (fine: the force grows over 1 mm)
and the clamp (smooth). A step whose RK4 stages see more than one piece
straddles a kink of the right-hand side, where RK4 loses its order. Pieces
with regime codes >= 0 meet with a continuous slope (the ISU's two strokes:
F_c = c v|v| changes only its coefficient, a jump of the second derivative
at v = 0), so a step across them is redone in ``nstiff`` substeps; a step
across any other change of piece (a stop's contact: regime codes < 0) is
redone in ``nsub`` equal substeps, as is a step that touches a fine piece; a
step that touches a stiff piece is redone in ``nstiff`` substeps, and one
whose trial stages leave the model's reach in at least :data:`SUBSTEPS`. A
step is refined whenever any of its stages touches such a piece, not only
across its ends, so the refinement does not switch on and off inside a
stiff phase (which would make the Poincare map jump and foil the shooting's
finite differences). The mean square of x_s'' is integrated with the state, by
the RK4 weights of each (sub)step's stages (as the quadrature of x_s''^2 as a
third state would be: a sum of samples would lose its order at every kink
whatever the substeps); the extremes are taken over every (sub)step's end
sample, the peaks of |x_s''| and |F_cs| refined between equally spaced
samples (:func:`_refined_peak`).

Numba increments and decrements the reference count of every array passed
to a compiled function it calls, by atomic operations that cost more than a
stage of the force law and keep the core from overlapping the work around
them. So the law (:func:`~.forces.isu_law`), the trial step and its running
statistics are inlined into their callers (numba's ``inline="always"``,
:data:`INLINED`): a smooth step went from 0.45 to 0.18 us with the same
results to the last bit. The refined paths (``_substeps``,
``_nested_substeps``) stay calls, made once per refined step; inlining them
too trebled the compile time (1 to 3 minutes) for no measured gain.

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
from numba.extending import register_jitable

from .columns import C_LJA, C_LRE, C_OMEGA, S_MEANSQ, S_PEAKACC, S_PEN, S_SIDE, S_STOPF, S_WMAX, S_WMIN
from .. import linkage as _linkage
from .results import OK

#: The templates numba inlines into their callers (module docstring).
INLINED = ("_rk4", "_step")
SUBSTEPS = 16  # A step whose trial stages leave the reach is redone in this many substeps.
SOURCE_HASH_CHARS = 12  # Hex digits of the sources' hash in the cache files' names.


class Integrator:
    """Compiled RK4 stepping and period driver around a force law.

    ``forces(sin_phase, cos_phase, xs, vs, p, tables)`` must be a numba
    dispatcher returning (acc, F_cs, w, F_k, F_c, G, F_stop, code, regime,
    stiff) like :func:`~.forces.isu_law`, the road's phase 2 pi f t given by
    its sine and cosine: ``code`` != OK for a state the model cannot
    represent, ``regime`` the piece of a piecewise law the state is on and
    ``stiff`` the refinement that piece needs (module docstring). The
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
        sources and of this module; without them nothing is cached.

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
        tag = _source_hash(sources + (inspect.getmodule(_advance),)) if cache else "nocache"
        ns = dict(globals())
        ns["forces"] = forces
        for name in ("_rk4", "_substeps", "_nested_substeps", "_step"):
            ns[name] = _compile(globals()[name], ns, tag, cache, inline=name in INLINED)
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


# Entries of the force law's tuple.
F_ACC, F_SIDE, F_W, F_SPRING, F_DAMPER, F_G, F_STOP, F_CODE, F_REGIME, F_STIFF = range(10)
# The refinement a piece of the law needs (F_STIFF): none, the stiff substeps, the fine substeps.
SMOOTH, STIFF, FINE = 0, 1, 2

# Running statistics of a period (the array ``st`` of the kernel): sums and extremes, then the last samples.
(R_SQ, R_PEAK, R_SIDE, R_WMIN, R_WMAX, R_STOPF,  # integral of x_s''^2 [m^2/s^3], peaks, extremes
 R_A2, R_A1, R_C2, R_C1,  # |x_s''| and |F_cs| two samples and one sample back (-1: none)
 R_H1) = range(11)  # spacing code of the last interval (-1: none)
N_RUN = 11
MAIN_STEP, SUBSTEP, FINE_SUBSTEP = 0.0, 1.0, 2.0  # spacing codes of the samples (step, substep, substep of a substep)


@register_jitable
def _across_pieces(r0, r1, need):
    """Refinement of a step whose stages see the pieces r0 and r1 (r0 != r1; ``need``: its pieces' own).

    Two pieces with codes >= 0 meet with a continuous slope: stiff substeps
    suffice (for the ISU's strokes as accurate as fine ones, at a quarter of
    the work: benchmarks/step_size.py); any other change of piece needs the fine ones.
    """
    if r0 >= 0 and r1 >= 0:
        return max(need, STIFF)
    return FINE


@register_jitable
def _refined_peak(y0, y1, y2):
    """Largest value of the parabola through (-1, y0), (0, y1), (1, y2) when y1 is the middle maximum, else y1."""
    curv = 2.0 * y1 - y0 - y2
    if y0 < 0.0 or y1 < y0 or y1 < y2 or curv <= 0.0:
        return y1
    return y1 + (y2 - y0) ** 2 / (8.0 * curv)


@register_jitable(inline="always")
def _first_sample(st, f):
    """Start the running statistics of a call at the sample f (no samples before it)."""
    st[R_A2] = -1.0
    st[R_C2] = -1.0
    st[R_A1] = abs(f[F_ACC])
    st[R_C1] = abs(f[F_SIDE])
    st[R_H1] = -1.0


@register_jitable(inline="always")
def _period_start(st, f):
    """Reset the period's sums and extremes to the period's first sample f (the last period's last)."""
    st[R_SQ] = 0.0
    st[R_PEAK] = abs(f[F_ACC])
    st[R_SIDE] = abs(f[F_SIDE])
    st[R_WMIN] = f[F_W]
    st[R_WMAX] = f[F_W]
    st[R_STOPF] = abs(f[F_STOP])


@register_jitable(inline="always")
def _sample(st, f, code):
    """Add the sample f, at spacing ``code`` from the last one, to the running extremes."""
    aa = abs(f[F_ACC])
    c = abs(f[F_SIDE])
    if code == st[R_H1]:  # the last sample lies between two equally spaced neighbours
        st[R_PEAK] = max(st[R_PEAK], _refined_peak(st[R_A2], st[R_A1], aa))
        st[R_SIDE] = max(st[R_SIDE], _refined_peak(st[R_C2], st[R_C1], c))
    st[R_PEAK] = max(st[R_PEAK], aa)
    st[R_SIDE] = max(st[R_SIDE], c)
    st[R_WMIN] = min(st[R_WMIN], f[F_W])
    st[R_WMAX] = max(st[R_WMAX], f[F_W])
    st[R_STOPF] = max(st[R_STOPF], abs(f[F_STOP]))
    st[R_A2] = st[R_A1]
    st[R_A1] = aa
    st[R_C2] = st[R_C1]
    st[R_C1] = c
    st[R_H1] = code


@register_jitable
def _phase_table(N):
    """sin and cos of the road's phase at every half step of a period of N steps, shape (2N + 1, 2)."""
    ph = np.empty((2 * N + 1, 2))
    for j in range(2 * N + 1):
        ph[j, 0] = np.sin(np.pi * j / N)
        ph[j, 1] = np.cos(np.pi * j / N)
    return ph


@register_jitable
def _substep_phases(sn0, cs0, ch, sh, last, sn_end, cs_end):
    """Road phase (sin, cos) half a substep and a substep on from (sn0, cs0), by rotation through
    half a substep (cos ch, sin sh); the last substep ends exactly on (sn_end, cs_end)."""
    snh = sn0 * ch + cs0 * sh
    csh = cs0 * ch - sn0 * sh
    if last:
        return snh, csh, sn_end, cs_end
    return snh, csh, snh * ch + csh * sh, csh * ch - snh * sh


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
# ``forces`` and the templates ``_rk4``, ``_substeps``, ``_nested_substeps``, ``_step`` are bound in each copy's namespace.

def _rk4(xs, vs, dt, f0, snh, csh, sn1, cs1, p, tables):
    """One classical RK4 step from (xs, vs), whose forces f0 are known, to the road phases (sin, cos) given.

    (snh, csh) is the road's phase half a step on, (sn1, cs1) a step on.
    Returns (xs, vs, code, need, sq): code != 0 if a trial stage left the
    reach; need the refinement the step needs (the largest ``stiff`` of its
    stages, raised by :func:`_across_pieces` when a stage is on another piece
    than the start); sq the step's integral of x_s''^2 by the RK4 weights [m^2/s^3].
    """
    a1 = f0[F_ACC]
    h2 = 0.5 * dt
    s2 = forces(snh, csh, xs + h2 * vs, vs + h2 * a1, p, tables)  # noqa: F821 (bound by Integrator)
    if s2[F_CODE] != OK:
        return xs, vs, s2[F_CODE], FINE, 0.0
    v2 = vs + h2 * a1
    s3 = forces(snh, csh, xs + h2 * v2, vs + h2 * s2[F_ACC], p, tables)  # noqa: F821
    if s3[F_CODE] != OK:
        return xs, vs, s3[F_CODE], FINE, 0.0
    v3 = vs + h2 * s2[F_ACC]
    s4 = forces(sn1, cs1, xs + dt * v3, vs + dt * s3[F_ACC], p, tables)  # noqa: F821
    if s4[F_CODE] != OK:
        return xs, vs, s4[F_CODE], FINE, 0.0
    v4 = vs + dt * s3[F_ACC]
    xn = xs + dt / 6.0 * (vs + 2.0 * v2 + 2.0 * v3 + v4)
    vn = vs + dt / 6.0 * (a1 + 2.0 * s2[F_ACC] + 2.0 * s3[F_ACC] + s4[F_ACC])
    sq = dt / 6.0 * (a1 * a1 + 2.0 * s2[F_ACC] ** 2 + 2.0 * s3[F_ACC] ** 2 + s4[F_ACC] ** 2)
    r = f0[F_REGIME]
    need = max(f0[F_STIFF], s2[F_STIFF], s3[F_STIFF], s4[F_STIFF])
    if s2[F_REGIME] != r or s3[F_REGIME] != r or s4[F_REGIME] != r:
        need = _across_pieces(r, min(s2[F_REGIME], s3[F_REGIME], s4[F_REGIME]), need)
    return xn, vn, OK, need, sq


def _step(s, xs, vs, dt, f0, ph, nsub, nstiff, p, tables, st):
    """Step s of a period (dt, phase table ph) from (xs, vs) with forces f0; every end sample goes into ``st``.

    The step is redone in ``nstiff`` substeps when it touches a stiff piece
    or straddles a change between pieces that meet with a continuous slope
    (:func:`_across_pieces`); when it touches a fine piece or straddles a
    sharp change of piece, in ``nstiff`` substeps of which each that itself
    does is redone in fine ones (at most ``dt / nsub`` long: the fine work
    only where the fine piece is); and in at least :data:`SUBSTEPS` when a
    trial stage leaves the model's reach. Returns (xs, vs, code, f): code != 0
    only when the trajectory itself (a substep's end) or a substep's trial
    stages leave the reach; f the forces at the end.
    """
    xn, vn, code, need, sq = _rk4(xs, vs, dt, f0, ph[2 * s + 1, 0], ph[2 * s + 1, 1],  # noqa: F821
                                  ph[2 * s + 2, 0], ph[2 * s + 2, 1], p, tables)
    sn0, cs0, sn1, cs1 = ph[2 * s, 0], ph[2 * s, 1], ph[2 * s + 2, 0], ph[2 * s + 2, 1]
    if code != OK:
        return _substeps(xs, vs, dt, f0, sn0, cs0, sn1, cs1, max(nsub, SUBSTEPS), SUBSTEP,  # noqa: F821
                         p, tables, st)
    f1 = forces(sn1, cs1, xn, vn, p, tables)  # noqa: F821
    if f1[F_CODE] != OK:
        return xn, vn, f1[F_CODE], f1
    need = max(need, f1[F_STIFF])
    if f1[F_REGIME] != f0[F_REGIME]:
        need = _across_pieces(f0[F_REGIME], f1[F_REGIME], need)
    if need == SMOOTH:
        st[R_SQ] += sq
        _sample(st, f1, MAIN_STEP)
        return xn, vn, OK, f1
    if need == STIFF or nstiff >= nsub:
        return _substeps(xs, vs, dt, f0, sn0, cs0, sn1, cs1, nstiff if need == STIFF else nsub, SUBSTEP,  # noqa: F821
                         p, tables, st)
    return _nested_substeps(xs, vs, dt, f0, sn0, cs0, sn1, cs1, nstiff, (nsub + nstiff - 1) // nstiff,  # noqa: F821
                            p, tables, st)


def _substeps(xs, vs, dt, f0, sn0, cs0, sn_end, cs_end, m, code, p, tables, st):
    """A step of dt from road phase (sn0, cs0) to (sn_end, cs_end) in m equal substeps.

    Each substep's end sample goes into ``st`` with the spacing code
    ``code``; the road's phase at the half substeps comes from rotating the
    start through half a substep at a time. Returns (xs, vs, code, f) as
    :func:`_step`.
    """
    hs = dt / m
    ch = np.cos(0.5 * p[C_OMEGA] * hs)
    sh = np.sin(0.5 * p[C_OMEGA] * hs)
    f = f0
    for j in range(m):
        snh, csh, sn1, cs1 = _substep_phases(sn0, cs0, ch, sh, j == m - 1, sn_end, cs_end)
        xs, vs, status, need, sq = _rk4(xs, vs, hs, f, snh, csh, sn1, cs1, p, tables)  # noqa: F821
        sn0 = sn1
        cs0 = cs1
        if status != OK:
            return xs, vs, status, f
        f = forces(sn1, cs1, xs, vs, p, tables)  # noqa: F821
        if f[F_CODE] != OK:
            return xs, vs, f[F_CODE], f
        st[R_SQ] += sq
        _sample(st, f, code)
    return xs, vs, OK, f


def _nested_substeps(xs, vs, dt, f0, sn0, cs0, sn_end, cs_end, m, inner, p, tables, st):
    """:func:`_substeps` in m substeps, of which each that touches a fine piece, straddles a sharp change
    of piece or has a trial stage out of the reach is redone in ``inner`` substeps of its own."""
    hs = dt / m
    ch = np.cos(0.5 * p[C_OMEGA] * hs)
    sh = np.sin(0.5 * p[C_OMEGA] * hs)
    f = f0
    for j in range(m):
        snh, csh, sn1, cs1 = _substep_phases(sn0, cs0, ch, sh, j == m - 1, sn_end, cs_end)
        xn, vn, code, need, sq = _rk4(xs, vs, hs, f, snh, csh, sn1, cs1, p, tables)  # noqa: F821
        if code == OK:
            fn = forces(sn1, cs1, xn, vn, p, tables)  # noqa: F821
            if fn[F_CODE] != OK:
                return xn, vn, fn[F_CODE], fn
            need = max(need, fn[F_STIFF])
            if fn[F_REGIME] != f[F_REGIME]:
                need = _across_pieces(f[F_REGIME], fn[F_REGIME], need)
        if code != OK or need == FINE:  # the substep again in inner ones, from its start
            xs, vs, code, f = _substeps(xs, vs, hs, f, sn0, cs0, sn1, cs1, inner, FINE_SUBSTEP,  # noqa: F821
                                        p, tables, st)
            if code != OK:
                return xs, vs, code, f
        else:
            xs = xn
            vs = vn
            f = fn
            st[R_SQ] += sq
            _sample(st, f, SUBSTEP)
        sn0 = sn1
        cs0 = cs1
    return xs, vs, OK, f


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
