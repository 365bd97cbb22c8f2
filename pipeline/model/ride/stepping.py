"""The ride kernel's RK4 step and its substeps around a piecewise smooth force law (MODEL.md section 6,
paper Eqs. 35-37).

One step of ``m_s x_s'' = F(t, x_s, x_s')`` (the force law ``forces``, for the
ISU :func:`~.forces.isu_law`) over a step that divides the forcing period
exactly, with the running statistics of the period it lies in; the period
driver that calls it is :mod:`.integrator`'s.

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

The ``register_jitable`` helpers are compiled into their callers; the
templates (``_rk4``, ``_step``, ``_substeps``, ``_nested_substeps``) call a
global ``forces`` and are compiled per force law by
:class:`~.integrator.Integrator` (why copies, and which are inlined: there).
"""
from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from .columns import C_OMEGA
from .results import OK

SUBSTEPS = 16  # A step whose trial stages leave the reach is redone in this many substeps.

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
def _substep_phases(sn0, cs0, ch, sh, last, sn_end, cs_end):
    """Road phase (sin, cos) half a substep and a substep on from (sn0, cs0), by rotation through
    half a substep (cos ch, sin sh); the last substep ends exactly on (sn_end, cs_end)."""
    snh = sn0 * ch + cs0 * sh
    csh = cs0 * ch - sn0 * sh
    if last:
        return snh, csh, sn_end, cs_end
    return snh, csh, snh * ch + csh * sh, csh * ch - snh * sh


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
