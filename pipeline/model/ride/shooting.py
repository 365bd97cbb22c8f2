"""Newton shooting on the k-period map, and the minimal period of a periodic window.

Once a trajectory has come near a k-periodic state and contracts towards it,
Newton's method on the k-period Poincare map (state at phase 0, finite-difference
Jacobian) lands on that fixed point without waiting out a lightly damped
transient. A solution is accepted only if it is stable (spectral radius of the
Jacobian below one) and near the trajectory, so it is the orbit the trajectory
approaches.
"""
from __future__ import annotations

import numpy as np

from .columns import C_AMP, C_OMEGA, N_STATS
from .results import OK

SHOOT_ITERATIONS = 8  # Newton iterations on the k-period map.
SHOOT_DELTA = 1e-7  # Scaled finite-difference step of the shooting Jacobian.
SHOOT_RESIDUAL = 1e-10  # Scaled residual at which a shooting solution has converged.
SHOOT_VERIFY = 1e-6  # Scaled residual below which the next Newton step needs no new Jacobian (it lands within 1e-10).
SHOOT_REACH = 0.2  # Largest scaled distance of an accepted shooting solution from the trajectory.


def shoot(y0, P_rows, k, nsteps, nsub, nstiff, tables, integrator):
    """Newton's method on the k-period map for rows starting at y0.

    Each iteration integrates the state over k periods; where its residual
    is above :data:`SHOOT_VERIFY` (or no Jacobian is known yet), two
    perturbed states follow for the finite-difference Jacobian. Below it,
    Newton's step with the last Jacobian lands within SHOOT_RESIDUAL
    (quadratic convergence), and the next iteration verifies it.

    Returns (y, ok, rad): the periodic state, whether it was accepted
    (converged, stable and near y0), and the spectral radius of the k-period
    map's Jacobian at the last point it was computed (its largest Floquet
    multiplier's magnitude).
    """
    m = len(y0)
    scale = np.stack([P_rows[:, C_AMP], P_rows[:, C_AMP] * P_rows[:, C_OMEGA]], axis=1)
    y = y0.copy()
    ok = np.zeros(m, dtype=bool)
    alive = np.ones(m, dtype=bool)
    has_jacobian = np.zeros(m, dtype=bool)
    rad = np.full(m, np.inf)
    J = np.zeros((m, 2, 2))

    def k_period_map(rows, dy):
        Yb = y[rows] + dy * scale[rows]
        kb = k[rows]
        stats = np.zeros((rows.size, int(kb.max()), N_STATS))
        Yend = np.zeros((rows.size, int(kb.max()), 2))
        status = np.zeros(rows.size, dtype=np.int64)
        integrator.advance(Yb, P_rows[rows], kb, nsteps[rows], nsub[rows], nstiff[rows], tables, stats, Yend, status)
        return Yb, status == OK

    for _ in range(SHOOT_ITERATIONS):
        live = np.flatnonzero(alive & ~ok)
        if live.size == 0:
            break
        phi, good = k_period_map(live, np.zeros((live.size, 2)))
        F = (phi - y[live]) / scale[live]
        res = np.abs(F).max(axis=1)
        done = good & (res < SHOOT_RESIDUAL)
        ok[live[done]] = True
        # rows that need a new Jacobian: far from converged, or none known yet
        sel = good & ~done & ((res >= SHOOT_VERIFY) | ~has_jacobian[live])
        full = live[sel]
        if full.size:
            rows = np.concatenate([full, full])
            dy = np.zeros((rows.size, 2))
            dy[:full.size, 0] = SHOOT_DELTA
            dy[full.size:, 1] = SHOOT_DELTA
            Yp, good_p = k_period_map(rows, dy)
            base = phi[sel]
            J[full, :, 0] = (Yp[:full.size] - base) / scale[full] / SHOOT_DELTA
            J[full, :, 1] = (Yp[full.size:] - base) / scale[full] / SHOOT_DELTA
            rad[full] = np.abs(np.linalg.eigvals(J[full])).max(axis=1)
            has_jacobian[full] = True
            good[sel] &= good_p[:full.size] & good_p[full.size:]
        A = J[live] - np.eye(2)[None]
        det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
        good &= np.abs(det) > 1e-12
        dz = np.empty((live.size, 2))
        safe = np.where(good, det, 1.0)
        dz[:, 0] = -(A[:, 1, 1] * F[:, 0] - A[:, 0, 1] * F[:, 1]) / safe
        dz[:, 1] = -(-A[:, 1, 0] * F[:, 0] + A[:, 0, 0] * F[:, 1]) / safe
        step = ~done & good
        y[live[step]] += dz[step] * scale[live[step]]
        alive[live[~good & ~done]] = False
        too_far = np.abs((y - y0) / scale).max(axis=1) > SHOOT_REACH
        alive &= ~too_far
    ok &= rad < 1.0 - 1e-9
    ok &= np.abs((y - y0) / scale).max(axis=1) <= SHOOT_REACH
    return y, ok, rad
