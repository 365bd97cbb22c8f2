"""Early assignment of a condition's starts to the orbits other starts found (MODEL.md section 6.1).

The starts of one condition run side by side in one batch (``groups``). Once
a start has found an orbit and read its window:

- a start whose periodic state lies on that orbit (to :data:`SAME_ORBIT_TOL`,
  against each of its k phase-0 states) takes its window instead of
  integrating its own: it would be grouped with it anyway;
- a start still on its way whose phase-0 state comes within
  :data:`ASSIGN_TOL` of a well-contracting, isolated orbit (largest Floquet
  multiplier at most :data:`ASSIGN_MULTIPLIER`, no other known orbit within
  :data:`ISOLATION_TOL`), nearer than a round before, stops and is assigned
  to it.

Both give the orbits and basin shares of the runs without assignment
(tests/unit/test_orbits.py), with less work.
"""
from __future__ import annotations

import numpy as np

SAME_ORBIT_TOL = 1e-3  # Scaled distance of phase-0 states on one orbit (MODEL.md section 6.1).
ASSIGN_TOL = 1e-2  # Scaled distance from a known stable orbit at which a start is assigned to it.
ASSIGN_MULTIPLIER = 0.9  # Largest Floquet multiplier [-] of a known orbit a start may be assigned to on approach.
ISOLATION_TOL = 0.1  # ... and the least scaled distance of that orbit from any other known one.


def _nearest(run, rows, y, known):
    """Scaled distance of states y (one per row) from the nearest of the orbits ``known`` (rows with a window)
    in the row's group, other than the row itself, and that orbit's row (inf, -1 where there is none)."""
    dist = np.full(rows.size, np.inf)
    rep = np.full(rows.size, -1)
    if known.size == 0 or rows.size == 0:
        return dist, rep
    pr, pk = np.nonzero((run.groups[rows][:, None] == run.groups[known][None, :])
                        & (rows[:, None] != known[None, :]))
    if pr.size == 0:
        return dist, rep
    d = np.abs(y[pr][:, None, :] - run.orbit_states[known[pk]]) / run.scale(rows[pr])[:, None, :]
    d = np.nanmin(d.max(axis=2), axis=1)  # nearest of the orbit's k phase-0 states
    order = np.lexsort((d, pr))  # per row, nearest first
    first = order[np.r_[True, pr[order][1:] != pr[order][:-1]]]
    dist[pr[first]] = d[first]
    rep[pr[first]] = known[pk[first]]
    return dist, rep


def _known(run):
    """Rows whose window gives an orbit (not assigned to another's)."""
    return np.flatnonzero(run.done & (run.converged_k > 0) & (run.method != "assigned"))


def _attracting(run, known):
    """The orbits of ``known`` that may take starts on approach: well contracting and isolated.

    Well contracting: largest Floquet multiplier known and at most
    :data:`ASSIGN_MULTIPLIER`. Isolated: no other known orbit of the
    condition within :data:`ISOLATION_TOL` (near a bifurcation a period-k
    orbit and its period-2k neighbour lie 2e-3 apart).
    """
    with np.errstate(invalid="ignore"):
        known = known[run.multiplier[known] <= ASSIGN_MULTIPLIER]
    others = _known(run)
    gap = np.full(known.size, np.inf)
    for j in range(run.orbit_states.shape[1]):
        y = run.orbit_states[known, j]
        has = np.isfinite(y[:, 0])
        if has.any():
            gap[has] = np.minimum(gap[has], _nearest(run, known[has], y[has], others)[0])
    return known[gap >= ISOLATION_TOL]


def assign_approaching(run, rows):
    """Assign the unconverged ``rows`` that approach a known orbit of their condition; returns the others.

    A row is assigned when it is within :data:`ASSIGN_TOL` of an orbit that
    may take starts (:func:`_attracting`) and nearer than at the round before.
    """
    if run.groups is None or rows.size == 0:
        return rows
    dist, rep = _nearest(run, rows, run.Y[rows], _attracting(run, _known(run)))
    close = (dist < ASSIGN_TOL) & (dist < run.approach[rows])
    run.approach[rows] = np.where(dist < ASSIGN_TOL, dist, np.inf)
    run.take_orbit(rows[close], rep[close])
    return rows[~close]


def assign_converged(run, rows):
    """Rows whose periodic state lies on a known orbit of their condition take its window; returns the others."""
    if run.groups is None or rows.size == 0:
        return rows
    dist, rep = _nearest(run, rows, run.Y[rows], _known(run))
    same = dist <= SAME_ORBIT_TOL
    run.take_orbit(rows[same], rep[same])
    return rows[~same]
