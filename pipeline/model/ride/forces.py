"""The compiled force law of the ISU ride model (paper Eqs. 35-37, MODEL.md section 6).

``m_s x_s'' = F_wk(w, T0) + F_wc(w, w') + F_stop(w, w') - m_s g`` with the road
``q(t) = A sin(2 pi f t)`` and the suspension travel ``w = q - x_s``. The law
is assembled from the ``register_jitable`` functions of the model's modules
(kinematics, gas, damper, linkage) and reads one simulation's parameter row
(:mod:`.columns`); :data:`ISU` is the integrator built around it
(:func:`isu_law`, the law at a road phase given by its sine and cosine).

The linkage's part of the law depends on the travel alone
(:func:`linkage_exact`); the kernel reads it from the row's spline table
where :mod:`.law_table` built one (exact there to 1e-9), else evaluates it.
"""
from __future__ import annotations

import sys

import numpy as np
from numba import njit
from numba.extending import register_jitable

from .. import damper as _damper
from .. import gas as _gas
from .. import kinematics as _kin
from .. import linkage as _linkage
from ..gas import EOS_BB, EOS_IDEAL_ADIABATIC, EOS_IDEAL_ISOTHERMAL
from .columns import (C_A, C_A0, C_AMP, C_AO, C_B, C_B0, C_C, C_CCOMP, C_CPHI, C_CREB, C_CSTOP, C_DSTOP, C_EOS, C_G,
                      C_GAMMA, C_H, C_IL1, C_IMS, C_INMOL, C_KSTOP, C_L1, C_L2, C_L3, C_LJA, C_LRE, C_MS, C_MU, C_NMOL, C_OMEGA, C_P0, C_R,
                      C_R1S, C_SPHI, C_T, C_TAB, C_TABN, C_TDLNV, C_TLNV0, C_V0, C_VST, C_XST, C_LAW, C_LAWW0, C_LAWIH, C_LAWN)
from .integrator import FINE, SMOOTH, STIFF, Integrator, compiled
from .results import ARM_VERTICAL, GAS_TABLE, GAS_VOLUME, OK, ROD_OPEN


STROKE_REBOUND, STROKE_COMPRESSION = 0, 1  # pieces of the law between the stops (the orifice law's coefficient)
# Refinement of each piece of the stop law (linkage.STOP_*): free, ramp, past the ramp, clamped.
STOP_REFINEMENT = (SMOOTH, FINE, STIFF, SMOOTH)


@register_jitable  # a call, not inlined: the kernel takes it only off the table (inlined it costs 20 s of compile)
def linkage_exact(w, p, tables):
    """The linkage's part of the law at wheel travel w [m]: (code, F_k [N], G [-], g_w [-], g_s [-]).

    F_k is the gas spring's axial force (Eqs. 22-29), G the motion ratio, and
    an axial piston force F_P puts F_P g_w on the wheel and F_P g_s on the
    cylinder wall (Eqs. 19-20, 30, 33: g_w = G / (1 + mu tan theta3), g_s =
    tan theta3 / (1 + mu tan theta3)). code != OK (:mod:`.results`) flags a
    travel the model cannot represent; the other entries are then 0.
    """
    s = (w + p[C_XST]) * p[C_IL1]  # sin(theta_w)
    if abs(s) >= 1.0 - _kin.REACH_MARGIN:
        return ARM_VERTICAL, 0.0, 0.0, 0.0, 0.0
    closes, r1, tan3, G = _kin.crank_slider(s, p[C_SPHI], p[C_CPHI], p[C_L1], p[C_L2], p[C_L3], p[C_H])
    if not closes:
        return ROD_OPEN, 0.0, 0.0, 0.0, 0.0
    V = p[C_VST] - p[C_AO] * (r1 - p[C_R1S])  # Eqs. 18, 23 with dZ = (A_o / A_g) dY
    if V <= 0.0:
        return GAS_VOLUME, 0.0, 0.0, 0.0, 0.0
    # The equation of state by its named code (gas.EOS_CODE).
    eos = int(p[C_EOS])
    if eos == EOS_BB:
        P = _gas.pressure_bb(V * p[C_INMOL], p[C_T], p[C_A0], p[C_B0], p[C_A], p[C_B], p[C_C], p[C_R])  # Eq. 22
    elif eos == EOS_IDEAL_ISOTHERMAL:
        P = _gas.pressure_ideal(V, p[C_P0], p[C_V0], 1.0)
    elif eos == EOS_IDEAL_ADIABATIC:
        P = _gas.pressure_ideal(V, p[C_P0], p[C_V0], p[C_GAMMA])
    else:  # EOS_REFERENCE: build_cases writes only the codes of gas.EOS_CODE
        P = _gas.table_pressure(V * p[C_INMOL], p[C_TLNV0], p[C_TDLNV], tables[int(p[C_TAB])], p[C_TABN])
        if np.isnan(P):  # outside the table
            return GAS_TABLE, 0.0, 0.0, 0.0, 0.0
    inv = 1.0 / (1.0 + p[C_MU] * tan3)
    return OK, P * p[C_AO], G, G * inv, tan3 * inv  # Eq. 29; Eqs. 19-20, 30, 33


def _linkage_grid(w, P, tables):
    """:func:`linkage_exact` of each parameter row of P at each travel of w [m]: codes (m, n), (F_k, G, g_w, g_s) (m, n, 4).

    A template, compiled as :data:`linkage_grid` (cached under the hash of :data:`SOURCES`).
    """
    m = P.shape[0]
    n = w.shape[0]
    codes = np.zeros((m, n), dtype=np.int64)
    out = np.zeros((m, n, 4))
    for r in range(m):
        for i in range(n):
            code, F_k, G, g_w, g_s = linkage_exact(w[i], P[r], tables)
            codes[r, i] = code
            out[r, i, 0] = F_k
            out[r, i, 1] = G
            out[r, i, 2] = g_w
            out[r, i, 3] = g_s
    return codes, out


@njit(inline="always")  # inlined into the cached kernels of ISU (integrator: why), never cached itself
def isu_law(sn, cs, xs, vs, p, tables):
    """Body acceleration and linkage forces at road phase (sin, cos) for state (x_s [m], x_s' [m/s]).

    The integrator's form of :func:`isu_forces`: it tabulates the road's
    phase once per step count instead of two trigonometric calls per stage.

    Parameters
    ----------
    sn, cs : float
        sin and cos of the road's phase 2 pi f t [-].
    xs, vs : float
        Body position [m] and velocity [m/s].
    p : ndarray, shape (N_COLS,)
        The simulation's parameter row (:mod:`.columns`).
    tables : ndarray, shape (n_tables, n_points)
        Rows of the reference-EOS tables (ln P) and of the linkage tables (:mod:`.law_table`).

    Returns
    -------
    tuple
        (acc [m/s^2], F_cs [N], w [m], F_k [N], F_c [N], G [-], F_stop [N],
        code, regime, stiff); code != OK (:mod:`.results`) flags a state the
        model cannot represent, and the other entries except w are then 0;
        regime is the piece of the law the state is on: minus the piece of
        the stop law on a stop (:func:`~pipeline.model.linkage.stop_regime`),
        else the damper's stroke (its orifice law changes coefficient), and
        stiff the substeps that piece needs (:mod:`.stepping`).
    """
    amp = p[C_AMP]
    q = amp * sn
    qd = amp * p[C_OMEGA] * cs
    w = q - xs
    wd = qd - vs
    u = (w - p[C_LAWW0]) * p[C_LAWIH]  # position in the linkage table [intervals]
    if p[C_LAW] >= 0.0 and 0.0 <= u < p[C_LAWN]:
        j = int(u)
        t = u - j
        c = tables[int(p[C_LAW])]
        b = 16 * j
        F_k = ((c[b] * t + c[b + 1]) * t + c[b + 2]) * t + c[b + 3]
        G = ((c[b + 4] * t + c[b + 5]) * t + c[b + 6]) * t + c[b + 7]
        g_w = ((c[b + 8] * t + c[b + 9]) * t + c[b + 10]) * t + c[b + 11]
        g_s = ((c[b + 12] * t + c[b + 13]) * t + c[b + 14]) * t + c[b + 15]
    else:
        code, F_k, G, g_w, g_s = linkage_exact(w, p, tables)
        if code != OK:
            return 0.0, 0.0, w, 0.0, 0.0, 0.0, 0.0, code, 0, 0
    F_c = _damper.damper_force_scalar(G * wd, p[C_CCOMP], p[C_CREB])  # Eq. 31 at the piston velocity G w'
    F_P = F_k + F_c
    F_cs = F_P * g_s  # Eqs. 19-20
    F_w = F_P * g_w  # Eqs. 30, 33
    if p[C_LRE] <= w <= p[C_LJA]:  # between the stops the stop law is zero: not evaluated (half the law's cost)
        acc = F_w * p[C_IMS] - p[C_G]  # Eq. 35
        # The piece of the law and the substeps it needs (stepping): between the stops the damper's stroke ...
        return acc, F_cs, w, F_k, F_c, G, 0.0, OK, (STROKE_COMPRESSION if wd > 0.0 else STROKE_REBOUND), SMOOTH
    F_stop = _linkage.stop_force(w, wd, p[C_LJA], p[C_LRE], p[C_KSTOP], p[C_CSTOP], p[C_DSTOP])  # MODEL.md 6
    acc = (F_w + F_stop) * p[C_IMS] - p[C_G]  # Eq. 35
    stop = _linkage.stop_regime(w, F_stop, p[C_LJA], p[C_LRE], p[C_DSTOP])  # ... on a stop, its piece
    return acc, F_cs, w, F_k, F_c, G, F_stop, OK, -stop, STOP_REFINEMENT[stop]


@njit
def isu_forces(t, xs, vs, p, tables):
    """:func:`isu_law` at time t [s] from phase 0 (the same tuple)."""
    om = p[C_OMEGA]
    return isu_law(np.sin(om * t), np.cos(om * t), xs, vs, p, tables)


#: The modules the law is compiled from: its compiled functions are cached on disk under their hash.
SOURCES = (_kin, _gas, _damper, _linkage, sys.modules[__name__], sys.modules[__package__ + ".columns"],
           sys.modules[__package__ + ".results"])
#: :func:`_linkage_grid`, compiled.
linkage_grid = compiled(_linkage_grid, globals(), SOURCES)
#: The integrator of the ISU model.
ISU = Integrator(isu_law, sources=SOURCES)
