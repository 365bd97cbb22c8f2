"""A plain ``scipy.integrate.solve_ivp`` ride on a road, on the exact sum of cosines (MODEL.md section 9).

The reference the compiled terrain kernel is measured against (its step, its
road table: tests/unit/test_terrain_ride.py) and timed against
(benchmarks/terrain.py): the right-hand side is the array-function model of
:mod:`..ride_scipy` with the road ``x_r(t) = z(v t)``, ``x_r'(t) = v z'(v t)``
summed exactly (:func:`~.road.profile`) at every call, x_s''^2 integrated as a
third state, and the body acceleration resampled from the dense output at
the Wk filter's rate and weighted by ``scipy.signal.sosfilt``.
"""
from __future__ import annotations

import numpy as np
from scipy import signal
from scipy.integrate import solve_ivp

from ..ride_scipy import ScipyRide
from .road import lines, phases
from .weighting import wk_sos


class RoadScipyRide(ScipyRide):
    """:class:`~..ride_scipy.ScipyRide` on the road (road_class, seed) at ``speed`` [m/s]."""

    def __init__(self, design, temperature_C, speed, road_class, seed, params, eos="bb"):
        super().__init__(tuple(design), temperature_C, 1.0, 1.0, params, eos)
        self.speed = float(speed)
        n, a = lines(road_class)
        self.k = 2 * np.pi * n  # [rad/m]
        self.a = a
        self.phi = phases(seed)

    def road(self, t):
        arg = self.k * (self.speed * t) + self.phi
        return float(self.a @ np.cos(arg)), float(-self.speed * (self.k * self.a) @ np.sin(arg))


def simulate_road_scipy(design, temperature_C, speed, road_class, seed, params, t_settle, t_window, rate=2000.0,
                        rtol=1e-9, atol=1e-12, method="RK45", eos="bb", level=False):
    """solve_ivp from the static position at rest (x_s = z(0), x_s' = 0; ``level``: x_s = 0) through
    t_settle + t_window [s].

    Returns a dict: ``rms_acceleration`` and ``weighted_rms_acceleration`` [m/s^2]
    over the window, ``max_side_force`` [N] (at the resampled instants),
    ``rhs_calls`` and ``status`` ("ok" or solve_ivp's message).
    """
    model = RoadScipyRide(design, temperature_C, speed, road_class, seed, params, eos)
    y0 = [0.0 if level else model.road(0.0)[0], 0.0, 0.0]
    t_end = t_settle + t_window
    sol = solve_ivp(model.rhs, (0.0, t_settle), y0, method=method, rtol=rtol, atol=atol, dense_output=True)
    win = solve_ivp(model.rhs, (t_settle, t_end), sol.y[:, -1], method=method, rtol=rtol, atol=atol,
                    dense_output=True) if sol.success else sol
    if not (sol.success and win.success):
        return {"status": win.message, "rhs_calls": sol.nfev + getattr(win, "nfev", 0)}
    t = np.arange(int(round(t_end * rate)) + 1) / rate
    y = np.where(t <= t_settle, sol.sol(np.minimum(t, t_settle)), win.sol(np.maximum(t, t_settle)))
    f = [model.forces(ti, a, b) for ti, a, b in zip(t, y[0], y[1])]
    acc = np.array([x[0] for x in f])
    aw = signal.sosfilt(wk_sos(rate), acc)
    w = t >= t_settle - 0.5 / rate
    return {"status": "ok", "rms_acceleration": float(np.sqrt((win.y[2, -1] - win.y[2, 0]) / t_window)),
            "weighted_rms_acceleration": float(np.sqrt(np.mean(aw[w][1:] ** 2))),
            "max_side_force": float(np.max(np.abs([x[1] for x in f])[w])), "rhs_calls": sol.nfev + win.nfev}
