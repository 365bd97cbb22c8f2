"""The linkage's part of the force law tabulated in the wheel travel, once per design and temperature.

Between the road and the stops, the ride model's force law (:func:`~.forces.isu_law`)
is ``F_w = (F_k(w) + F_c(G(w) w')) g_w(w)`` on the wheel and ``F_cs = (F_k +
F_c) g_s(w)`` on the cylinder wall: four functions of the travel w alone (the
gas spring's axial force, the motion ratio and the two force ratios of
:func:`~.forces.linkage_exact`), which cost two square roots and three
divisions at every RK4 stage. Here each is a cubic spline (SciPy's
``CubicSpline``, not-a-knot) on knots :data:`KNOT_SPACING` apart, built once
per design and temperature (one spline call for all those of a batch: about
0.7 ms a table) and read by the kernel as a Horner polynomial in the position
within the knot interval.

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
from .columns import C_EOS, C_LAW, C_LAWIH, C_LAWN, C_LAWW0, C_LJA, C_LRE
from .forces import linkage_grid
from .results import OK

KNOT_SPACING = 1e-3  # [m] of wheel travel between the table's knots
SPAN = 0.1  # [m]: the table reaches this far past either stop (where the linkage allows)
RTOL = 1e-9  # largest midpoint error of each function, relative to its largest magnitude between the stops
N_FUNCTIONS = 4  # F_k, G, g_w, g_s
ROW = 4 * N_FUNCTIONS  # table entries per knot interval: the cubic's four coefficients of each function

def _spline_rows(w, values):
    """Coefficients of the cubic splines through (w (n,), values (n, m, 4)) in the interval's unit position,
    shape (m, n - 1, ROW): one call for the m tables."""
    n, m = values.shape[:2]
    cs = CubicSpline(w, values.reshape(n, m * N_FUNCTIONS), axis=0, bc_type="not-a-knot")
    c = cs.c * (KNOT_SPACING ** np.arange(3, -1, -1.0))[:, None, None]  # t = (w - w_j) / h
    c = c.reshape(4, n - 1, m, N_FUNCTIONS)  # (coefficient, interval, table, function)
    return np.ascontiguousarray(c.transpose(2, 1, 3, 0)).reshape(m, n - 1, ROW)


def _around(flags, i0):
    """(first, last) of the run of True in flags (n,) that holds index i0, or None when flags[i0] is False."""
    if not flags[i0]:
        return None
    bad = np.flatnonzero(~flags)
    first = bad[bad < i0].max() + 1 if np.any(bad < i0) else 0
    last = bad[bad > i0].min() - 1 if np.any(bad > i0) else len(flags) - 1
    return first, last


def linkage_tables(rows, tables):
    """The tables of the parameter rows ``rows`` (m, N_COLS): per row (first knot w [m], coefficients
    (intervals, ROW)), or None where the row cannot be tabulated (no interval around static passes the check).

    The knots are common to all rows (from the lowest full rebound to the
    highest full jounce, :data:`SPAN` past them); each row's values beyond its
    reach are its last valid ones (the spline is built for all rows in one
    call), and the check at every interval's midpoint cuts each row's table
    to the accurate run around static, clear of the reach and of those values.
    """
    rows = np.array(rows, dtype=float)
    rows[:, C_LAW] = -1.0
    n_lo = int(np.ceil((SPAN - rows[:, C_LRE].min()) / KNOT_SPACING))
    n_hi = int(np.ceil((rows[:, C_LJA].max() + SPAN) / KNOT_SPACING))
    w = KNOT_SPACING * np.arange(-n_lo, n_hi + 1)  # a knot at static, w = 0
    i0 = n_lo
    codes, values = linkage_grid(w, rows, tables)
    reach = [_around(c == OK, i0) for c in codes]
    for r, span in enumerate(reach):
        if span is not None:
            lo, hi = span
            values[r, :lo] = values[r, lo]
            values[r, hi + 1:] = values[r, hi]
    coef = _spline_rows(w, values.transpose(1, 0, 2))
    mid = 0.5 * (w[:-1] + w[1:])
    mcodes, exact = linkage_grid(mid, rows, tables)
    c = coef.reshape(len(rows), len(mid), N_FUNCTIONS, 4)
    spline = ((0.5 * c[..., 0] + c[..., 1]) * 0.5 + c[..., 2]) * 0.5 + c[..., 3]
    out = []
    for r, span in enumerate(reach):
        if span is None:
            out.append(None)
            continue
        inside = (w >= rows[r, C_LRE]) & (w <= rows[r, C_LJA])
        scale = np.max(np.abs(values[r, inside]), axis=0)
        good = (mcodes[r] == OK) & np.all(np.abs(spline[r] - exact[r]) <= RTOL * scale, axis=1)
        good[:span[0]] = False
        good[span[1]:] = False  # interval j spans knots j and j + 1
        run = _around(good, i0)  # the interval starting at static
        out.append(None if run is None else (w[run[0]], coef[r, run[0]:run[1] + 1]))
    return out


def add_linkage_tables(P, tables, ok, key):
    """Tabulate the linkage of every group of rows of P that share it (``ok`` rows only).

    ``key`` (m, k) holds, per row, what its linkage's part of the law depends
    on beyond the batch's shared parameters (for :func:`~.cases.build_cases`:
    L1, L3 and the temperature); rows with equal keys share a table.

    Fills the columns C_LAW, C_LAWW0, C_LAWIH, C_LAWN of P (C_LAW = -1: the
    exact law everywhere; so for the reference equation of state, whose own
    table is linear in ln v with a kink at each point) and returns the tables
    with the new rows appended (every row padded to the longest).
    """
    P[:, C_LAW] = -1.0
    P[:, C_LAWW0] = 0.0
    P[:, C_LAWIH] = 1.0 / KNOT_SPACING
    P[:, C_LAWN] = 0.0
    idx = np.flatnonzero(ok & (P[:, C_EOS] != EOS_REFERENCE))
    if idx.size == 0:
        return tables
    _, first, inverse = np.unique(np.asarray(key)[idx], axis=0, return_index=True, return_inverse=True)
    built = linkage_tables(P[idx[first]], tables)
    new = []
    for g, table in enumerate(built):
        if table is None:
            continue
        w0, rows = table
        members = idx[inverse.ravel() == g]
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
