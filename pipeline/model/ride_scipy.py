"""A plain per-simulation ``scipy.integrate.solve_ivp`` ride model.

This is the baseline the compiled driver of :mod:`pipeline.model.ride` is
measured against (``benchmarks/simulate.py``) and checked by (the tests): the
right-hand side is assembled from the array functions of the kinematics, gas,
damper and linkage modules rather than from the compiled kernel, and the
steady state is found the simple way, by integrating forward until the
per-period RMS repeats.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .damper import damper_coefficients, damper_force
from .gas import gas_charge, pressure
from .kinematics import Geometry
from .linkage import side_force, stop_force, wheel_force
from .parameters import ISUParameters


@dataclass
class ScipyRide:
    """Right-hand side of Eq. 35 for one design and condition, with x_s''^2 integrated as a third state."""

    design: tuple
    temperature_C: float
    frequency: float
    amplitude: float
    params: ISUParameters
    eos: str = "bb"

    def __post_init__(self):
        L1, L3, Dz, Dd, n = self.design
        self.geom = Geometry(np.array([L1]), np.array([L3]), self.params)
        self.charge = gas_charge(self.eos, self.params.charge, self.temperature_C, self.params)
        self.c_comp, self.c_reb = damper_coefficients(Dz, Dd, n, self.params)
        self.omega = 2 * np.pi * self.frequency

    def forces(self, t, xs, vs):
        """(acc, F_cs, w) at time t.

        Outside the model's reach (only ever a trial stage of a step the error
        control then rejects, or a failed run: see :func:`simulate_scipy`) the
        body feels the stop force alone and F_cs is NaN.
        """
        p = self.params
        q, qd = self.road(t)
        w, wd = q - xs, qd - vs
        k = self.geom.state(np.array([w]))
        V = self.charge.V_static - p.A_o * k["dY"][0]
        P = pressure(np.array([V]), self.charge, p)[0] if k["reach"][0] else np.nan
        if not np.isfinite(P):
            return self.stop(w, wd) / p.sprung_mass - p.g, np.nan, w
        G, th3 = k["G"][0], k["theta3"][0]
        F_P = P * p.A_o + damper_force(G * wd, self.c_comp, self.c_reb)
        F_w = wheel_force(F_P, G, th3, p.mu) + self.stop(w, wd)
        return F_w / p.sprung_mass - p.g, side_force(F_P, th3, p.mu), w

    def road(self, t):
        """Road displacement q [m] and velocity q' [m/s] at time t: ``A sin(omega t)`` (Eq. 35)."""
        return self.amplitude * np.sin(self.omega * t), self.amplitude * self.omega * np.cos(self.omega * t)

    def stop(self, w, wd):
        """Travel-stop force on the wheel [N] (MODEL.md section 6)."""
        p = self.params
        return stop_force(w, wd, p.L_JA, p.L_RE, p.k_stop, p.c_stop, p.d_stop)

    def rhs(self, t, y):
        acc = self.forces(t, y[0], y[1])[0]
        return [y[1], acc, acc * acc]


def simulate_scipy(design, temperature_C, frequency, amplitude, params, eos="bb", rtol=1e-6, atol=1e-9,
                   method="RK45", max_periods=400, max_orbit=8, rms_rtol=1e-4, confirm=3, max_step=np.inf,
                   samples_per_period=400, start=(0.0, 0.0)):
    """Integrate from a start until the per-period RMS is k-periodic; RMS over 5 orbits.

    ``start`` is (w0 [m], x_s'(0) [m/s]) at phase 0 (x_s(0) = -w0), default
    at rest at the static position. Returns a dict with ``rms_acceleration``,
    ``max_side_force``, ``stop_penetration``, ``orbit_periods``, ``periods``
    (simulated) and ``rhs_calls``.
    """
    model = ScipyRide(tuple(design), temperature_C, frequency, amplitude, params, eos)
    T = 1.0 / frequency
    y = np.array([-float(start[0]), float(start[1]), 0.0])
    per_rms = []
    calls = 0
    k_found = 0
    for j in range(max_periods):
        sol = solve_ivp(model.rhs, (j * T, (j + 1) * T), y, method=method, rtol=rtol, atol=atol, max_step=max_step)
        calls += sol.nfev
        if not sol.success or not np.all(np.isfinite([model.forces(t, a, b)[1] for t, a, b in
                                                        zip(sol.t, sol.y[0], sol.y[1])])):
            return {"rms_acceleration": np.nan, "max_side_force": np.nan, "orbit_periods": 0, "periods": j + 1,
                    "rhs_calls": calls, "status": "failed"}
        yn = sol.y[:, -1]
        per_rms.append(np.sqrt((yn[2] - y[2]) / T))
        y = yn
        r = np.array(per_rms)
        for k in range(1, max_orbit + 1):
            span = confirm * k
            if len(r) > span + k and np.all(np.abs(r[-span:] - r[-span - k:-k]) <= rms_rtol * r[-span:]):
                k_found = k
                break
        if k_found:
            break
    if not k_found:
        return {"rms_acceleration": np.nan, "max_side_force": np.nan, "orbit_periods": 0, "periods": j + 1,
                "rhs_calls": calls, "status": "not periodic"}
    # Window of 5 orbits, with dense output for the side force.
    nwin = 5 * k_found
    t0 = (j + 1) * T
    sol = solve_ivp(model.rhs, (t0, t0 + nwin * T), y, method=method, rtol=rtol, atol=atol, dense_output=True,
                    max_step=max_step)
    calls += sol.nfev
    ts = np.linspace(t0, t0 + nwin * T, nwin * samples_per_period + 1)
    ys = sol.sol(ts)
    side = max(abs(model.forces(t, a, b)[1]) for t, a, b in zip(ts, ys[0], ys[1]))
    w = amplitude * np.sin(model.omega * ts) - ys[0]
    pen = max(float(np.max(w - params.L_JA)), float(np.max(params.L_RE - w)), 0.0)
    rms = np.sqrt((sol.y[2, -1] - sol.y[2, 0]) / (nwin * T))
    return {"rms_acceleration": rms, "max_side_force": side, "stop_penetration": pen, "orbit_periods": k_found,
            "periods": j + 1 + nwin, "rhs_calls": calls, "status": "ok"}
