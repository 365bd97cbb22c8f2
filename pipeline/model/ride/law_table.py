"""The linkage's part of the force law tabulated in the wheel travel, once per design and temperature.

Between the road and the stops, the ride model's force law (:func:`~.forces.isu_law`)
is ``F_w = (F_k(w) + F_c(G(w) w')) g_w(w)`` on the wheel and ``F_cs = (F_k +
F_c) g_s(w)`` on the cylinder wall: four functions of the travel w alone (the
gas spring's axial force, the motion ratio and the two force ratios of
:func:`~.forces.linkage_exact`), which cost two square roots and three
divisions at every RK4 stage. Here each is a cubic spline (SciPy's
``CubicSpline``, not-a-knot) on knots :data:`KNOT_SPACING` apart, built once
per design and temperature and read by the kernel as a Horner polynomial in
the position within the knot interval.

The table holds only where it is exact to :data:`RTOL` of each function's
scale: the spline is checked against the exact law at every interval's
midpoint, and the table is cut to the run of intervals around the static
position that pass (near the arm's vertical the motion ratio grows without
bound and the spline cannot follow). Outside the table, and for the
reference equation of state (its own table is linear in ln v, with a kink
at each point), the kernel evaluates the exact law; a travel the model cannot
represent is therefore still found by the exact law, with its reason.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from ..gas import EOS_REFERENCE
from .columns import (C_A, C_A0, C_AO, C_B, C_B0, C_C, C_CPHI, C_EOS, C_GAMMA, C_H, C_IL1, C_INMOL, C_L1, C_L2, C_L3,
                      C_LAW, C_LAWIH, C_LAWN, C_LAWW0, C_LJA, C_LRE, C_MU, C_NMOL, C_P0, C_R, C_R1S, C_SPHI, C_T,
                      C_TAB, C_TABN, C_TDLNV, C_TLNV0, C_V0, C_VST, C_XST)
from .forces import linkage_grid
from .results import OK

KNOT_SPACING = 5e-4  # [m] of wheel travel between the table's knots
SPAN = 0.15  # [m]: the table reaches this far past either stop (where the linkage allows)
RTOL = 1e-9  # largest midpoint error of each function, relative to its largest magnitude between the stops
N_FUNCTIONS = 4  # F_k, G, g_w, g_s
ROW = 4 * N_FUNCTIONS  # table entries per knot interval: the cubic's four coefficients of each function

#: The columns the linkage's part of the law reads: rows that agree on them share a table.
KEY_COLUMNS = (C_L1, C_L2, C_L3, C_H, C_XST, C_R1S, C_AO, C_VST, C_NMOL, C_T, C_P0, C_V0, C_EOS, C_GAMMA, C_A0, C_B0,
               C_A, C_B, C_C, C_R, C_TAB, C_TLNV0, C_TDLNV, C_TABN, C_MU, C_SPHI, C_CPHI, C_IL1, C_INMOL, C_LJA, C_LRE)


def _spline_rows(w, values):
    """Coefficients of the cubic spline through (w, values (n, 4)) in the interval's unit position, (n - 1, ROW)."""
    cs = CubicSpline(w, values, axis=0, bc_type="not-a-knot")
    h = w[1] - w[0]
    c = cs.c * (h ** np.arange(3, -1, -1.0))[:, None, None]  # (4 coefficients, intervals, functions), t = (w - w_j) / h
    return np.ascontiguousarray(c.transpose(1, 2, 0)).reshape(len(w) - 1, ROW)


def linkage_table(p, tables):
    """The table of one parameter row: (first knot w [m], coefficients (intervals, ROW)), or None.

    None when the row's law cannot be tabulated: the reference equation of
    state, or no interval around the static position passes the check.
    """
    if int(p[C_EOS]) == EOS_REFERENCE:
        return None
    p = p.copy()
    p[C_LAW] = -1.0
    n_lo = int(np.ceil((SPAN - p[C_LRE]) / KNOT_SPACING))
    n_hi = int(np.ceil((p[C_LJA] + SPAN) / KNOT_SPACING))
    w = KNOT_SPACING * np.arange(-n_lo, n_hi + 1)  # a knot at static, w = 0
    codes, values = linkage_grid(w, p, tables)
    i0 = n_lo
    if codes[i0] != OK:
        return None
    bad = np.flatnonzero(codes != OK)
    lo = bad[bad < i0].max() + 1 if np.any(bad < i0) else 0
    hi = bad[bad > i0].min() - 1 if np.any(bad > i0) else len(w) - 1
    inside = (w >= p[C_LRE]) & (w <= p[C_LJA])
    scale = np.max(np.abs(values[inside]), axis=0)
    if hi - lo < 4:
        return None
    rows = _spline_rows(w[lo:hi + 1], values[lo:hi + 1])
    mid = 0.5 * (w[lo:hi] + w[lo + 1:hi + 1])
    mcodes, exact = linkage_grid(mid, p, tables)
    coef = rows.reshape(-1, N_FUNCTIONS, 4)
    spline = ((0.5 * coef[..., 0] + coef[..., 1]) * 0.5 + coef[..., 2]) * 0.5 + coef[..., 3]
    good = (mcodes == OK) & np.all(np.abs(spline - exact) <= RTOL * scale, axis=1)
    # The run of accurate intervals around static (interval j spans knots lo + j, lo + j + 1).
    j0 = i0 - lo
    if not good[j0]:
        return None
    failed = np.flatnonzero(~good)
    first = failed[failed < j0].max() + 1 if np.any(failed < j0) else 0
    last = failed[failed > j0].min() - 1 if np.any(failed > j0) else len(good) - 1
    return w[lo + first], rows[first:last + 1]


def add_linkage_tables(P, tables, ok):
    """Tabulate the linkage of every group of rows of P that share it (``ok`` rows only).

    Fills the columns C_LAW, C_LAWW0, C_LAWIH, C_LAWN of P (C_LAW = -1: the
    exact law everywhere) and returns the tables with the new rows appended
    (every row padded to the longest).
    """
    P[:, C_LAW] = -1.0
    P[:, C_LAWW0] = 0.0
    P[:, C_LAWIH] = 1.0 / KNOT_SPACING
    P[:, C_LAWN] = 0.0
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return tables
    keys, inverse = np.unique(P[np.ix_(idx, KEY_COLUMNS)], axis=0, return_inverse=True)
    new = []
    for g in range(keys.shape[0]):
        members = idx[inverse.ravel() == g]
        built = linkage_table(P[members[0]], tables)
        if built is None:
            continue
        w0, rows = built
        P[members, C_LAW] = tables.shape[0] + len(new)
        P[members, C_LAWW0] = w0
        P[members, C_LAWN] = rows.shape[0]
        new.append(rows.ravel())
    if not new:
        return tables
    width = max(tables.shape[1], max(r.size for r in new))
    out = np.zeros((tables.shape[0] + len(new), width))
    out[:tables.shape[0], :tables.shape[1]] = tables
    for k, r in enumerate(new):
        out[tables.shape[0] + k, :r.size] = r
    return out
