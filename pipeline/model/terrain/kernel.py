"""Compiled RK4 ride on a random road, over a batch of designs x conditions x roads (MODEL.md section 9).

The ride model of section 6 (paper Eqs. 35-37) with the road under the wheel
``x_r(t) = z(v t)``, ``x_r'(t) = v z'(v t)`` in place of ``A sin(omega t)``.
The force law is the sinusoid study's own (:func:`~..ride.forces.isu_law`),
called with the road displacement and velocity where it takes the road's
phase sine and cosine: it computes ``q = A sin``, ``q' = A omega cos``, so a
parameter row with ``AMP = OMEGA = 1`` (:func:`.study.terrain_cases`) makes
it read (q, q') exactly (a product by 1.0 is exact) and the sinusoid kernel
is untouched.

Each run starts at rest at t = 0 from the static position on the road (w = 0,
x_s = z(0), MODEL.md 9) or, as a setting, over level ground (x_s = 0, w = z(0)),
and takes fixed RK4 steps of ``dt`` through ``n_settle`` steps of settling and
``n_window`` steps of window. The Wk filter (:mod:`.weighting`, at least 2 kHz)
takes ``m`` samples of x_s'' per step: the law's value at the step's end and,
inside it, the derivative of the cubic Hermite interpolant of x_s' through
the step's ends (x_s' and x_s'' known at both: no extra evaluation of the
law). A step that touches a stop's damping ramp or straddles a stop's contact
is redone in its m sampling intervals (at most 0.5 ms, the substep the
sinusoid study measured as accurate there, RideSettings.contact_step), whose
ends give the samples; an interval whose trial stages leave the model's reach
is redone in :data:`~..ride.stepping.SUBSTEPS` substeps, and the run fails
(status code of :mod:`..ride.results`) only when the trajectory itself, or a
substep's trial stage, leaves it (section 6).

Over the window (figures :data:`FIGURES`): the integral of x_s''^2 by the
RK4 weights of each step's stages (as in :mod:`..ride.stepping`), the Wk-
weighted acceleration a_w at every sample (the filter runs from t = 0), its
square and fourth power, the peak of |x_s''| over the samples and of |F_cs|
over the steps' ends, each refined between equally spaced neighbours, the
travel extremes and the share of the steps' ends past a stop.

Like :class:`~..ride.integrator.Integrator`, the kernels are templates
compiled per force law (the tests run a linear spring-damper through them),
cached on disk under the hash of the sources they are compiled from.
"""
from __future__ import annotations

import inspect
import sys

import numpy as np

from .. import linkage as _linkage
from ..ride import forces as _forces
from ..ride.columns import C_LJA, C_LRE
from ..ride.integrator import _compile, _source_hash
from ..ride.stepping import F_ACC, F_CODE, F_REGIME, F_SIDE, F_STIFF, F_W, FINE, SUBSTEPS, _across_pieces, _refined_peak
from ..ride.results import OK
from . import road as _road
from . import weighting as _weighting
from .road import road_at
from .weighting import sos_sample

#: Figures of a run over its window (the last axis of the kernel's output), name and meaning.
FIGURES = (
    ("MEANSQ", "mean of x_s''^2 [m^2/s^4]"),
    ("AW2", "mean of a_w^2 (Wk-weighted x_s'') [m^2/s^4]"),
    ("VDV4", "integral of a_w^4 [m^4/s^7]"),
    ("PEAK", "peak |x_s''| [m/s^2]"),
    ("SIDE", "peak |F_cs| [N]"),
    ("WMIN", "smallest wheel travel [m]"),
    ("WMAX", "largest wheel travel [m]"),
    ("PEN", "largest travel past a stop [m]"),
    ("ONSTOP", "share of the window's step ends past a stop [-]"),
)
N_FIG = len(FIGURES)
G_MEANSQ, G_AW2, G_VDV4, G_PEAK, G_SIDE, G_WMIN, G_WMAX, G_PEN, G_ONSTOP = range(N_FIG)
#: The templates numba inlines into their callers (the substeps stay a call).
INLINED = ("_road_rk4", "_road_step", "_start", "_road_run")
# Trajectory columns (:meth:`TerrainIntegrator.trajectory`): t, x_s, x_s', w, x_s'', F_cs, a_w.
TRAJECTORY_COLUMNS = ("t", "xs", "vs", "w", "acc", "side_force", "weighted_acc")


# -- templates: compiled per force law by TerrainIntegrator; ``forces`` and ``_road_rk4`` are bound there ----

def _road_rk4(xs, vs, t, dt, f0, road, inv_dx, dx, v, p, tables):
    """One RK4 step of dt from (xs, vs) at time t (forces f0 known) on the road table ``road`` at speed v.

    Returns (xs, vs, code, sq, f1, fine): code != OK when a trial stage left
    the reach; sq the step's integral of x_s''^2 by the RK4 weights; f1 the
    forces at the step's end (its code != OK when the end state is out of the
    reach); fine when a stage touched a stop's damping ramp or the step
    straddled a stop's contact (:func:`~..ride.stepping._across_pieces`).
    """
    a1 = f0[F_ACC]
    h2 = 0.5 * dt
    zh, dzh = road_at(road, inv_dx, dx, v * (t + h2))
    z1, dz1 = road_at(road, inv_dx, dx, v * (t + dt))
    s2 = forces(zh, v * dzh, xs + h2 * vs, vs + h2 * a1, p, tables)  # noqa: F821 (bound by TerrainIntegrator)
    if s2[F_CODE] != OK:
        return xs, vs, s2[F_CODE], 0.0, f0, True
    v2 = vs + h2 * a1
    s3 = forces(zh, v * dzh, xs + h2 * v2, vs + h2 * s2[F_ACC], p, tables)  # noqa: F821
    if s3[F_CODE] != OK:
        return xs, vs, s3[F_CODE], 0.0, f0, True
    v3 = vs + h2 * s2[F_ACC]
    s4 = forces(z1, v * dz1, xs + dt * v3, vs + dt * s3[F_ACC], p, tables)  # noqa: F821
    if s4[F_CODE] != OK:
        return xs, vs, s4[F_CODE], 0.0, f0, True
    v4 = vs + dt * s3[F_ACC]
    xn = xs + dt / 6.0 * (vs + 2.0 * v2 + 2.0 * v3 + v4)
    vn = vs + dt / 6.0 * (a1 + 2.0 * s2[F_ACC] + 2.0 * s3[F_ACC] + s4[F_ACC])
    sq = dt / 6.0 * (a1 * a1 + 2.0 * s2[F_ACC] ** 2 + 2.0 * s3[F_ACC] ** 2 + s4[F_ACC] ** 2)
    f1 = forces(z1, v * dz1, xn, vn, p, tables)  # noqa: F821
    need = max(f0[F_STIFF], s2[F_STIFF], s3[F_STIFF], s4[F_STIFF], f1[F_STIFF])
    r = f0[F_REGIME]
    if s2[F_REGIME] != r or s3[F_REGIME] != r or s4[F_REGIME] != r or f1[F_REGIME] != r:
        need = _across_pieces(r, min(s2[F_REGIME], s3[F_REGIME], s4[F_REGIME], f1[F_REGIME]), need)
    return xn, vn, OK, sq, f1, need == FINE


def _road_step(xs, vs, t, dt, m, f0, road, inv_dx, dx, v, p, tables, u):
    """A step of dt = m sampling intervals: (xs, vs, code, sq, f); the m samples of x_s'' into ``u``.

    The samples inside the step are the derivative of the cubic Hermite
    interpolant of x_s' through the step's ends (x_s' and x_s'' known there:
    error O(dt^3), no extra evaluation of the law), the last the law's value
    at the end. A step that touches a stop's damping ramp, straddles a stop's
    contact or has a trial stage out of the reach is redone in its m
    sampling intervals (:func:`_road_refined`).
    """
    xn, vn, code, sq, f1, fine = _road_rk4(xs, vs, t, dt, f0, road, inv_dx, dx, v, p, tables)  # noqa: F821
    if code == OK and not (fine and m > 1):
        if f1[F_CODE] != OK:
            return xn, vn, f1[F_CODE], sq, f1
        for j in range(1, m):
            th = j / m
            u[j - 1] = ((6.0 * th * th - 6.0 * th) * (vs - vn) / dt + (3.0 * th * th - 4.0 * th + 1.0) * f0[F_ACC]
                        + (3.0 * th * th - 2.0 * th) * f1[F_ACC])
        u[m - 1] = f1[F_ACC]
        return xn, vn, OK, sq, f1
    return _road_refined(xs, vs, t, dt, m, f0, road, inv_dx, dx, v, p, tables, u)  # noqa: F821


def _road_refined(xs, vs, t, dt, m, f0, road, inv_dx, dx, v, p, tables, u):
    """:func:`_road_step` in its m sampling intervals, each redone in SUBSTEPS substeps when a trial stage
    leaves the reach (a call, not inlined: rare, and it would multiply the compiled law's copies)."""
    hs = dt / m
    sq = 0.0
    f = f0
    for j in range(m):
        xn, vn, code, q, fn, fine = _road_rk4(xs, vs, t + j * hs, hs, f, road, inv_dx, dx, v, p, tables)  # noqa: F821
        if code != OK:
            xn, vn, code, q, fn = _road_substeps(xs, vs, t + j * hs, hs, f, road, inv_dx, dx, v, p, tables)  # noqa: F821
            if code != OK:
                return xn, vn, code, sq, fn
        elif fn[F_CODE] != OK:
            return xn, vn, fn[F_CODE], sq, fn
        xs, vs, f = xn, vn, fn
        sq += q
        u[j] = f[F_ACC]
    return xs, vs, OK, sq, f


def _road_substeps(xs, vs, t, dt, f0, road, inv_dx, dx, v, p, tables):
    """A step of dt in SUBSTEPS equal substeps: (xs, vs, code, sq, f); code != OK when a substep's end or
    trial stage leaves the reach."""
    hs = dt / SUBSTEPS
    sq = 0.0
    f = f0
    for j in range(SUBSTEPS):
        xs, vs, code, q, f, fine = _road_rk4(xs, vs, t + j * hs, hs, f, road, inv_dx, dx, v, p, tables)  # noqa: F821
        if code != OK or f[F_CODE] != OK:
            return xs, vs, code if code != OK else f[F_CODE], sq, f
        sq += q
    return xs, vs, OK, sq, f


def _start(p, tables, road, inv_dx, dx, v, level):
    """The start at rest and its forces: the static position on the road (x_s = z(0), w = 0) or, when
    ``level``, the static position over level ground (x_s = 0, w = z(0))."""
    z0, dz0 = road_at(road, inv_dx, dx, 0.0)
    xs = 0.0 if level else z0
    return xs, 0.0, forces(z0, v * dz0, xs, 0.0, p, tables)  # noqa: F821


def _run(P, tables, roads, road_of, speed, dx, dt, m, n_settle, n_window, sos, level, fig, status):
    """Every row's run: ``n_settle + n_window`` steps of dt from rest, the window's figures into ``fig``.

    Parameters
    ----------
    P : ndarray, shape (n, N_COLS)
        Parameter rows (AMP = OMEGA = 1: the law reads the road's q, q').
    tables : ndarray
        The force law's tables (:attr:`~..ride.cases.Cases.tables`).
    roads : ndarray, shape (n_roads, n_knots, 3)
        Road tables (:class:`~.road.RoadTable` values), knots dx [m] apart.
    road_of : ndarray of int, shape (n,)
        Each row's road.
    speed : ndarray, shape (n,)
        Each row's speed [m/s].
    dx, dt : float
        Knot spacing [m] and RK4 step [s].
    m : int
        Samples of x_s'' per step for the Wk filter (its sampling interval dt / m).
    n_settle, n_window : int
        Steps of settling and of the window.
    sos : ndarray, shape (n_sections, 6)
        The Wk filter's sections at the rate m / dt.
    level : bool
        Start at x_s = 0 (w = z(0)) instead of the static position on the road (x_s = z(0)); at rest either way.
    fig : ndarray, shape (n, N_FIG)
        Output (:data:`FIGURES`).
    status : ndarray of int, shape (n,)
        Rows with a nonzero status are skipped; set to the failure code of a run that leaves the reach.
    """
    inv_dx = 1.0 / dx
    zi = np.zeros((sos.shape[0], 2))
    u = np.zeros(m)
    for i in range(P.shape[0]):
        if status[i] != OK:
            continue
        status[i] = _road_run(P[i], tables, roads[road_of[i]], inv_dx, dx, speed[i], dt, m, n_settle, n_window,  # noqa: F821
                              sos, level, zi, u, fig[i])


def _road_run(p, tables, road, inv_dx, dx, v, dt, m, n_settle, n_window, sos, level, zi, u, fig):
    """One row of :func:`_run` (parameter row p on the road table ``road`` at speed v): its status code, and
    when OK the window's figures in ``fig`` (shape (N_FIG,)); ``zi`` and ``u`` are the filter's state and
    the step's samples, work arrays of the caller's."""
    xs, vs, f = _start(p, tables, road, inv_dx, dx, v, level)  # noqa: F821
    if f[F_CODE] != OK:
        return f[F_CODE]
    zi[:, :] = 0.0
    sos_sample(sos, zi, f[F_ACC])
    sq = aw2 = aw4 = 0.0
    peak = side = a1 = c1 = 0.0
    a2 = c2 = -1.0
    wmin, wmax = np.inf, -np.inf
    onstop = 0
    for k in range(n_settle + n_window):
        xs, vs, code, q, f = _road_step(xs, vs, k * dt, dt, m, f, road, inv_dx, dx, v, p, tables, u)  # noqa: F821
        if code != OK:
            return code
        win = k >= n_settle
        if win:
            sq += q
        for j in range(m):
            y = sos_sample(sos, zi, u[j])
            a = abs(u[j])
            if win:
                aw2 += y * y
                aw4 += y * y * y * y
                # each sample after the window's first lies between two equally spaced ones: refine its peak
                peak = max(peak, _refined_peak(a2, a1, a), a) if k > n_settle or j > 0 else a
            a2, a1 = a1, a
        if win:
            c, w = abs(f[F_SIDE]), f[F_W]
            side = max(side, _refined_peak(c2, c1, c), c) if k > n_settle else c
            wmin = min(wmin, w)
            wmax = max(wmax, w)
            if w > p[C_LJA] or w < p[C_LRE]:
                onstop += 1
        c2, c1 = c1, abs(f[F_SIDE])
    fig[G_MEANSQ] = sq / (n_window * dt)
    fig[G_AW2] = aw2 / (n_window * m)
    fig[G_VDV4] = aw4 * dt / m
    fig[G_PEAK] = peak
    fig[G_SIDE] = side
    fig[G_WMIN] = wmin
    fig[G_WMAX] = wmax
    fig[G_PEN] = max(_linkage.stop_penetration(wmax, p[C_LJA], p[C_LRE]),
                     _linkage.stop_penetration(wmin, p[C_LJA], p[C_LRE]))
    fig[G_ONSTOP] = onstop / n_window
    return OK


def _trajectory(p, tables, road, speed, dx, dt, m, n_steps, sos, level):
    """One run's history at every sample from rest (``m``, ``level`` as in :func:`_run`):
    (out (n_steps m + 1, 7) of TRAJECTORY_COLUMNS, code); x_s, x_s', w and F_cs only at the steps' ends."""
    inv_dx = 1.0 / dx
    zi = np.zeros((sos.shape[0], 2))
    u = np.zeros(m)
    out = np.full((n_steps * m + 1, 7), np.nan)
    xs, vs, f = _start(p, tables, road, inv_dx, dx, speed, level)  # noqa: F821
    code = f[F_CODE]
    if code == OK:
        out[0, 0:6] = 0.0, xs, vs, f[F_W], f[F_ACC], f[F_SIDE]
        out[0, 6] = sos_sample(sos, zi, f[F_ACC])
    for k in range(n_steps):
        if code != OK:
            break
        xs, vs, code, q, f = _road_step(xs, vs, k * dt, dt, m, f, road, inv_dx, dx, speed, p, tables, u)  # noqa: F821
        if code != OK:
            break
        for j in range(m):
            r = k * m + j + 1
            out[r, 0] = (k + (j + 1) / m) * dt
            out[r, 4] = u[j]
            out[r, 6] = sos_sample(sos, zi, u[j])
        out[(k + 1) * m, 1:4] = xs, vs, f[F_W]
        out[(k + 1) * m, 5] = f[F_SIDE]
    return out, code


class TerrainIntegrator:
    """The terrain kernels compiled around a force law ``forces(q, q', xs, vs, p, tables)``.

    The law returns the tuple of :func:`~..ride.forces.isu_law` (acc, F_cs, w, ..., code, ...);
    here its first two arguments are the road's displacement q [m] and velocity q' [m/s].

    Parameters
    ----------
    forces : numba dispatcher
    sources : tuple of module, optional
        Modules the law is compiled from; when given, the kernels are cached on disk under their hash.

    Attributes
    ----------
    run : numba dispatcher
        :func:`_run`.
    trajectory : numba dispatcher
        :func:`_trajectory`.
    """

    def __init__(self, forces, sources=None):
        cache = sources is not None
        tag = _source_hash(sources + (sys.modules[__name__], _road, _weighting)) if cache else "nocache"
        ns = dict(globals())
        ns["forces"] = forces
        for name in ("_road_rk4", "_road_substeps", "_road_refined", "_road_step", "_start", "_road_run"):
            ns[name] = _compile(globals()[name], ns, tag, cache, inline=name in INLINED)
        self.run = _compile(_run, ns, tag, cache)
        self.trajectory = _compile(_trajectory, ns, tag, cache)


#: The terrain kernels of the ISU model.
ISU_TERRAIN = TerrainIntegrator(_forces.isu_law, sources=_forces.SOURCES + (inspect.getmodule(_across_pieces),))
