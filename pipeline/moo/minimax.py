"""A trust-region step that lowers a maximum of smooth parts, from the designs evaluated near a base.

An objective that is the largest of several smooth parts (the ISU's f2: the
peak side force of the worst of nine conditions) has its best designs on a
kink, where two parts are equal: a narrow valley that a search along the
coordinates cannot follow (a step along one coordinate leaves the kink, and
the part on the other side rises faster than the valley falls). Linear
models of each part, from finite differences to the designs evaluated near
the base ("simplex gradients", Conn, Scheinberg & Vicente, Introduction to
Derivative-Free Optimization, SIAM 2009, Sec. 2.6), turn the step into a
linear programme: minimise t subject to ``P_i(base) + g_i . delta <= t`` for
every part ``i`` and ``|delta| <= radius`` (the sequential linear programming
of minimax problems, Madsen, Math. Programming 9, 1975). Its solution moves
along the kink where one part alone would move off it.
"""
from __future__ import annotations

import numpy as np
from scipy.optimize import linprog

#: Neighbours of the base the simplex gradients are fitted to: this many times the free coordinates.
NEIGHBOURS_PER_COORDINATE = 2
#: The neighbours' unit differences must span the coordinates this well (their smallest singular value over
#: the root of their number; 1 for differences along the coordinates both ways): a set of nearly parallel
#: differences gives no gradient worth a step ("poisedness", Conn, Scheinberg & Vicente, Sec. 2.5).
MIN_POISEDNESS = 0.2
#: Neighbours farther than this many trust radii (infinity norm, unit cube) from the base are not used.
FIT_RADII = 4.0


def simplex_gradients(U, P, base, free, radius):
    """Least-squares gradients of the parts at row ``base`` along the ``free`` coordinates.

    Parameters
    ----------
    U : ndarray, shape (k, d)
        Evaluated designs (unit cube); only rows equal to the base off the
        ``free`` coordinates, with finite parts, are used.
    P : ndarray, shape (k, m)
        Their parts.
    base : int
    free : ndarray of int
        The coordinates the gradients are taken along.
    radius : float
        The trust radius: neighbours within ``FIT_RADII`` of it are used, the
        nearest ``NEIGHBOURS_PER_COORDINATE x len(free)``.

    Returns
    -------
    ndarray, shape (m, len(free)), or None
        None when the neighbours do not span the free coordinates.
    """
    fixed = np.setdiff1d(np.arange(U.shape[1]), free)
    near = (np.all(np.isfinite(P), axis=1) & np.all(np.abs(U[:, fixed] - U[base, fixed]) <= 1e-12, axis=1))
    near[base] = False
    D = U[:, free] - U[base, free]
    dist = np.abs(D).max(axis=1)
    rows = np.flatnonzero(near & (dist > 0) & (dist <= FIT_RADII * radius))
    rows = rows[np.argsort(dist[rows], kind="stable")][:NEIGHBOURS_PER_COORDINATE * len(free)]
    if len(rows) < len(free):
        return None
    A = D[rows] / dist[rows, None]  # each difference scaled to unit length: the nearest count as much as the far
    if np.linalg.svd(A, compute_uv=False)[-1] < MIN_POISEDNESS * np.sqrt(len(rows)):
        return None
    G, *_ = np.linalg.lstsq(A, (P[rows] - P[base]) / dist[rows, None], rcond=None)
    return G.T


def minimax_step(U, P, base, free, radius, lower=None, upper=None, C=None, limits=None):
    """The step from row ``base`` that the linear models of the parts predict lowers their maximum most.

    Parameters
    ----------
    U, P, base, free, radius
        As in :func:`simplex_gradients`; the step is at most ``radius`` in
        every free coordinate.
    lower, upper : ndarray, shape (len(free),), optional
        The free coordinates' steps stay within these (default: the unit cube).
    C : ndarray, shape (k, q), optional
        Further smooth values the step keeps below ``limits`` by their own
        linear models (the other objectives below the hypervolume's reference
        point: a design beyond it adds nothing to the front).
    limits : ndarray, shape (q,), optional

    Returns
    -------
    delta : ndarray, shape (len(free),), or None
        None without gradients, or when no step is predicted to lower the
        maximum by more than a millionth of it.
    predicted : float
        The predicted maximum after the step; nan without gradients (too few
        neighbours), the maximum at the base when no step lowers it.
    """
    m = P.shape[1]
    C = np.zeros((len(U), 0)) if C is None else np.asarray(C, float).reshape(len(U), -1)
    G = simplex_gradients(U, np.c_[P, C], base, free, radius)
    if G is None:
        return None, float("nan")
    p0, c0 = np.asarray(P[base], float), C[base]
    n = len(free)
    lo = np.maximum(-radius, -U[base, free] if lower is None else lower)
    hi = np.minimum(radius, 1.0 - U[base, free] if upper is None else upper)
    # variables (delta, t): minimise t subject to p0_i + g_i . delta - t <= 0 and c0_l + h_l . delta <= limit_l
    A = np.r_[np.c_[G[:m], -np.ones(m)], np.c_[G[m:], np.zeros(len(c0))]]
    b = np.r_[-p0, np.asarray(limits, float) - c0] if len(c0) else -p0
    res = linprog(np.r_[np.zeros(n), 1.0], A_ub=A, b_ub=b, bounds=[*zip(lo, hi), (None, None)], method="highs")
    if res.status != 0:
        return None, float(p0.max())
    delta, t = res.x[:n], float(res.x[n])
    if p0.max() - t <= 1e-6 * abs(p0.max()) or np.abs(delta).max() <= 0:
        return None, float(p0.max())
    return delta, t
