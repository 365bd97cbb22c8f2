"""1-DOF ride model under sinusoidal road input (paper Eqs. 35-37, MODEL.md section 6).

``m_s x_s'' = F_wk(w, T0) + F_wc(w, w') + F_stop(w) - m_s g``, with the road
``q(t) = A sin(2 pi f t)``, the suspension travel ``w = q - x_s`` and a rigid
track. Each simulation starts at rest at the static position (w = 0, x_s' = 0)
with the full amplitude from t = 0.

Integration: a compiled (numba) classical Runge-Kutta scheme with a fixed step
that divides the forcing period exactly, run over a whole batch of designs x
conditions in one call, period by period. After every period the Python driver
looks, for all simulations at once, for the periodic steady state of the
Poincare map (state at phase 0), of orbit length k = 1..8 forcing periods:

- *forward convergence*: the state repeats with period k and the remaining
  distance to the fixed point, extrapolated from the contraction between
  successive orbits, is below ``state_tol`` (scaled by A and A 2 pi f), and the
  per-period RMS repeats with period k to ``rms_rtol``;
- *shooting* (``shooting=True``, default): once the trajectory has come near a
  k-periodic state and contracts towards it, Newton's method on the k-period
  map (finite-difference Jacobian) finds that fixed point; it is accepted only
  if it is stable (spectral radius of the Jacobian below one) and near the
  trajectory, so it is the orbit the start from rest reaches, found without
  waiting out a lightly damped transient.

The reported figures are taken over a window of ``window_orbits`` whole orbits
integrated from the periodic state, and that window must itself repeat with
period k. A simulation that leaves the linkage's reach (arm at the vertical,
rod unable to close the loop), compresses the gas to zero volume or leaves the
reference table, or finds no periodic state within ``max_time`` simulated
seconds is ``failed``, with a message and no numbers.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np
from numba import njit

from . import damper as _damper
from . import gas as _gas
from . import kinematics as _kin
from . import linkage as _link
from .kinematics import Geometry
from .parameters import EOS_CHOICES, ISUParameters

# ---------------------------------------------------------------------------
# Columns of the per-simulation parameter matrix of the compiled kernel.
(C_L1, C_L2, C_L3, C_H, C_BETA2, C_THST, C_XST, C_R1S, C_AO, C_VST, C_NMOL, C_T,
 C_P0, C_V0, C_EOS, C_GAMMA, C_A0, C_B0, C_A, C_B, C_C, C_R, C_TAB, C_TLNV0, C_TDLNV,
 C_CCOMP, C_CREB, C_MU, C_MS, C_G, C_KSTOP, C_LJA, C_LRE, C_AMP, C_OMEGA, C_SPHI, C_CPHI, N_COLS) = range(38)

# Per-period statistics written by the kernel.
(S_MEANSQ, S_PEAKACC, S_SIDE, S_WMIN, S_WMAX, S_PEN, S_STOPF, N_STATS) = range(8)

# Kernel status codes and their messages.
OK, ARM_VERTICAL, ROD_OPEN, GAS_VOLUME, GAS_TABLE, NO_PERIODIC = range(6)
STATUS_MESSAGES = {
    ARM_VERTICAL: "the trajectory takes the arm to the vertical (|x| >= L1), past the travel stops",
    ROD_OPEN: "the trajectory takes the crank where the connecting rod cannot close the loop (|h - L2 sin theta2| >= L3)",
    GAS_VOLUME: "the trajectory compresses the gas volume to zero",
    GAS_TABLE: "the gas leaves the reference equation of state's table",
    NO_PERIODIC: "no periodic steady state found",
}

SUBSTEPS = 16  # A step whose trial stages leave the reach is redone in this many substeps.


@njit(cache=True)
def _forces(t, xs, vs, p, tab_lnp):
    """Body acceleration and linkage forces at time t for state (xs, vs).

    Returns (acc, F_cs, w, F_k, F_c, G, F_stop, code); code != 0 flags a state
    the model cannot represent.
    """
    amp = p[C_AMP]
    om = p[C_OMEGA]
    q = amp * np.sin(om * t)
    qd = amp * om * np.cos(om * t)
    w = q - xs
    wd = qd - vs
    L1 = p[C_L1]
    L2 = p[C_L2]
    s = (w + p[C_XST]) / L1
    if abs(s) >= 1.0 - _kin.REACH_MARGIN:
        return 0.0, 0.0, w, 0.0, 0.0, 0.0, 0.0, ARM_VERTICAL
    # Eqs. 4-5, 14, 17 and the motion ratio without inverse trigonometry:
    # theta2 = phi - theta_w with phi = beta2 - theta_ST, so sin/cos(theta2)
    # follow from sin(theta_w) = s and cos(theta_w) = sqrt(1 - s^2); the rod
    # gives L3 sin(theta3) = e and L3 cos(theta3) = root. The array versions in
    # kinematics.py are the reference (tests/unit/test_ride.py compares them).
    cw = np.sqrt(1.0 - s * s)
    sin2 = p[C_SPHI] * cw - p[C_CPHI] * s
    cos2 = p[C_CPHI] * cw + p[C_SPHI] * s
    e = p[C_H] - L2 * sin2  # L3 sin(theta3), Eq. 13 j-component
    rad = p[C_L3] * p[C_L3] - e * e
    if rad <= 0.0:
        return 0.0, 0.0, w, 0.0, 0.0, 0.0, 0.0, ROD_OPEN
    root = np.sqrt(rad)  # L3 cos(theta3)
    r1 = L2 * cos2 + root  # Eq. 14
    tan3 = e / root
    G = L2 * (sin2 * root - cos2 * e) / (root * L1 * cw)  # L2 sin(theta2 - theta3) / (cos theta3 L1 cos theta_w)
    dY = r1 - p[C_R1S]  # Eq. 18
    V = p[C_VST] - p[C_AO] * dY  # Eq. 23 with dZ = (A_o / A_g) dY
    if V <= 0.0:
        return 0.0, 0.0, w, 0.0, 0.0, 0.0, 0.0, GAS_VOLUME
    eos = int(p[C_EOS])
    if eos == 0:
        P = _gas.pressure_bb(V / p[C_NMOL], p[C_T], p[C_A0], p[C_B0], p[C_A], p[C_B], p[C_C], p[C_R])
    elif eos == 1:
        P = _gas.pressure_ideal(V, p[C_P0], p[C_V0], 1.0)
    elif eos == 2:
        P = _gas.pressure_ideal(V, p[C_P0], p[C_V0], p[C_GAMMA])
    else:
        u = (np.log(V / p[C_NMOL]) - p[C_TLNV0]) / p[C_TDLNV]
        row = int(p[C_TAB])
        npts = tab_lnp.shape[1]
        if u < 0.0 or u > npts - 1.0:
            return 0.0, 0.0, w, 0.0, 0.0, 0.0, 0.0, GAS_TABLE
        j = min(int(u), npts - 2)
        fr = u - j
        P = np.exp(tab_lnp[row, j] * (1.0 - fr) + tab_lnp[row, j + 1] * fr)
    F_k = P * p[C_AO]  # Eq. 29
    yd = G * wd  # piston velocity
    c = p[C_CCOMP] if yd > 0.0 else p[C_CREB]
    F_c = c * yd * abs(yd)  # Eq. 31
    F_P = F_k + F_c
    F_cs = F_P * tan3 / (1.0 + p[C_MU] * tan3)  # Eqs. 19-20 (linkage.side_force)
    F_w = F_P * G / (1.0 + p[C_MU] * tan3)  # Eqs. 30, 33 (linkage.wheel_force)
    F_stop = p[C_KSTOP] * (max(w - p[C_LJA], 0.0) + min(w - p[C_LRE], 0.0))
    acc = (F_w + F_stop) / p[C_MS] - p[C_G]  # Eq. 35
    return acc, F_cs, w, F_k, F_c, G, F_stop, OK


class Integrator:
    """Compiled RK4 stepping and period driver around a force law.

    ``forces(t, xs, vs, p, tab_lnp)`` must return (acc, F_cs, w, F_k, F_c, G,
    F_stop, code) like :func:`_forces`. The ISU model uses :data:`ISU`; the
    tests build one around a linear spring-damper to check the integrator and
    the steady-state driver against a closed-form solution.
    """

    def __init__(self, forces):
        self.forces = forces

        @njit(cache=True)
        def _rk4(t, xs, vs, dt, p, tab_lnp):
            """One classical RK4 step; returns (xs, vs, code) with code != 0 if a trial stage failed."""
            a1 = forces(t, xs, vs, p, tab_lnp)
            h2 = 0.5 * dt
            a2 = forces(t + h2, xs + h2 * vs, vs + h2 * a1[0], p, tab_lnp)
            if a2[7] != OK:
                return xs, vs, a2[7]
            v2 = vs + h2 * a1[0]
            a3 = forces(t + h2, xs + h2 * v2, vs + h2 * a2[0], p, tab_lnp)
            if a3[7] != OK:
                return xs, vs, a3[7]
            v3 = vs + h2 * a2[0]
            a4 = forces(t + dt, xs + dt * v3, vs + dt * a3[0], p, tab_lnp)
            if a4[7] != OK:
                return xs, vs, a4[7]
            v4 = vs + dt * a3[0]
            xn = xs + dt / 6.0 * (vs + 2.0 * v2 + 2.0 * v3 + v4)
            vn = vs + dt / 6.0 * (a1[0] + 2.0 * a2[0] + 2.0 * a3[0] + a4[0])
            return xn, vn, OK


        @njit(cache=True)
        def _step(t, xs, vs, dt, p, tab_lnp):
            """RK4 step, redone in substeps if a trial stage leaves the model's reach.

            Returns (xs, vs, code); code != 0 only when the trajectory itself (a
            substep's starting point) or a substep's trial stages leave the reach.
            """
            xn, vn, code = _rk4(t, xs, vs, dt, p, tab_lnp)
            if code == OK:
                return xn, vn, OK
            hs = dt / SUBSTEPS
            for m in range(SUBSTEPS):
                ts = t + m * hs
                if m > 0:
                    chk = forces(ts, xs, vs, p, tab_lnp)
                    if chk[7] != OK:
                        return xs, vs, chk[7]
                xs, vs, code = _rk4(ts, xs, vs, hs, p, tab_lnp)
                if code != OK:
                    return xs, vs, code
            return xs, vs, OK


        @njit(cache=True)
        def advance(Y, P, nper, nsteps, tab_lnp, stats, Yend, status):
            """Integrate each simulation ``nper[i]`` forcing periods from phase 0.

            Parameters
            ----------
            Y : ndarray, shape (n, 2)
                State (x_s [m], x_s' [m/s]) at phase 0; overwritten with the final state.
            P : ndarray, shape (n, N_COLS)
                Parameter rows.
            nper, nsteps : ndarray of int, shape (n,)
                Periods to integrate (0 skips the row) and RK4 steps per period.
            tab_lnp : ndarray, shape (n_tables, n_points)
                ln P of the reference-EOS tables (a dummy row when none is used).
            stats : ndarray, shape (n, max(nper), N_STATS)
                Per-period statistics (output).
            Yend : ndarray, shape (n, max(nper), 2)
                State at the end of each period (output).
            status : ndarray of int, shape (n,)
                Set to a failure code when the trajectory leaves the model's reach;
                rows with a nonzero status are skipped.
            """
            n = Y.shape[0]
            for i in range(n):
                if nper[i] == 0 or status[i] != OK:
                    continue
                p = P[i]
                N = nsteps[i]
                dt = 2.0 * np.pi / p[C_OMEGA] / N
                xs = Y[i, 0]
                vs = Y[i, 1]
                for k in range(nper[i]):
                    sq = 0.0
                    peak = 0.0
                    side = 0.0
                    wmin = np.inf
                    wmax = -np.inf
                    stopf = 0.0
                    for s in range(N):
                        t = s * dt
                        f = forces(t, xs, vs, p, tab_lnp)
                        if f[7] != OK:
                            status[i] = f[7]
                            break
                        acc = f[0]
                        sq += acc * acc
                        peak = max(peak, abs(acc))
                        side = max(side, abs(f[1]))
                        wmin = min(wmin, f[2])
                        wmax = max(wmax, f[2])
                        stopf = max(stopf, abs(f[6]))
                        xs, vs, code = _step(t, xs, vs, dt, p, tab_lnp)
                        if code != OK:
                            status[i] = code
                            break
                    if status[i] != OK:
                        break
                    stats[i, k, S_MEANSQ] = sq / N
                    stats[i, k, S_PEAKACC] = peak
                    stats[i, k, S_SIDE] = side
                    stats[i, k, S_WMIN] = wmin
                    stats[i, k, S_WMAX] = wmax
                    stats[i, k, S_PEN] = max(max(wmax - p[C_LJA], p[C_LRE] - wmin), 0.0)
                    stats[i, k, S_STOPF] = stopf
                    Yend[i, k, 0] = xs
                    Yend[i, k, 1] = vs
                Y[i, 0] = xs
                Y[i, 1] = vs


        @njit(cache=True)
        def trajectory(y0, p, nsteps, nper, tab_lnp):
            """Time history of one simulation over ``nper`` periods from state y0 at phase 0.

            Returns an array of shape (nper * nsteps + 1, 9): t, x_s, x_s', w, acc,
            F_cs, F_k, F_c, G (the last row at the end time), and the status code.
            """
            dt = 2.0 * np.pi / p[C_OMEGA] / nsteps
            out = np.full((nper * nsteps + 1, 9), np.nan)
            xs = y0[0]
            vs = y0[1]
            code = OK
            for k in range(nper * nsteps + 1):
                t = (k % nsteps) * dt
                f = forces(t, xs, vs, p, tab_lnp)
                out[k, 0] = k * dt
                out[k, 1] = xs
                out[k, 2] = vs
                if f[7] != OK:
                    code = f[7]
                    break
                out[k, 3] = f[2]
                out[k, 4] = f[0]
                out[k, 5] = f[1]
                out[k, 6] = f[3]
                out[k, 7] = f[4]
                out[k, 8] = f[5]
                if k == nper * nsteps:
                    break
                xs, vs, code = _step(t, xs, vs, dt, p, tab_lnp)
                if code != OK:
                    break
            return out, code

        self.rk4 = _rk4
        self.step = _step
        self.advance = advance
        self.trajectory = trajectory


ISU = Integrator(_forces)
advance = ISU.advance
trajectory = ISU.trajectory


# ---------------------------------------------------------------------------
# Settings and results.

@dataclass(frozen=True)
class RideSettings:
    """Numerical settings of the ride simulation.

    Attributes
    ----------
    max_step : float
        Largest RK4 step [s]; the step is the forcing period divided by
        ``max(min_steps_per_period, ceil(period / max_step))``.
    min_steps_per_period : int
        Fewest steps per forcing period.
    max_time : float
        Cap on the simulated time before a simulation is ``failed`` [s].
    max_orbit : int
        Longest orbit searched, in forcing periods.
    window_orbits : int
        Whole orbits in the reporting window.
    rms_rtol : float
        Relative tolerance of the per-period RMS repeating with period k.
    state_tol : float
        Tolerance on the (extrapolated) distance of the phase-0 state from the
        periodic one, scaled by A and A 2 pi f.
    shooting : bool
        Use Newton shooting to land on the periodic state the trajectory approaches.
    shooting_trigger : float
        Scaled k-periodic residual below which shooting is tried.
    min_periods : int
        Periods integrated before any convergence check.
    """

    max_step: float = 1e-3
    min_steps_per_period: int = 200
    max_time: float = 300.0
    max_orbit: int = 8
    window_orbits: int = 5
    rms_rtol: float = 1e-4
    state_tol: float = 1e-6
    shooting: bool = True
    shooting_trigger: float = 2e-2
    min_periods: int = 4

    def __post_init__(self):
        checks = {
            "max_step": self.max_step > 0,
            "min_steps_per_period": self.min_steps_per_period >= 8,
            "max_time": self.max_time > 0,
            "max_orbit": 1 <= self.max_orbit <= 32,
            "window_orbits": self.window_orbits >= 1,
            "rms_rtol": 0 < self.rms_rtol < 1,
            "state_tol": 0 < self.state_tol < 1,
            "shooting_trigger": self.shooting_trigger > 0,
            "min_periods": self.min_periods >= 2,
        }
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"ride setting {name}={getattr(self, name)!r} is out of range")

    def steps_per_period(self, frequency):
        f = np.asarray(frequency, dtype=float)
        return np.maximum(self.min_steps_per_period, np.ceil(1.0 / (f * self.max_step))).astype(np.int64)


RESULT_FIELDS = ("rms_acceleration", "peak_acceleration", "max_side_force", "travel_min",
                 "travel_max", "stop_penetration", "stop_force_peak")


@dataclass
class RideResult:
    """Result of a batch of ride simulations (one entry per simulation).

    Numbers are NaN where ``status`` is ``"failed"``; ``message`` says why.

    Attributes
    ----------
    status, message : ndarray of str
    rms_acceleration, peak_acceleration : ndarray
        RMS (Eq. 37) and peak |x_s''| over the window [m/s^2].
    max_side_force : ndarray
        Peak |F_cs| over the window [N].
    travel_min, travel_max : ndarray
        Extremes of the wheel travel w [m].
    stop_penetration, stop_force_peak : ndarray
        Largest travel past a stop [m] and peak stop force [N].
    orbit_periods : ndarray of int
        Orbit length k in forcing periods (0 when failed).
    settle_time : ndarray
        Simulated time before the window starts [s].
    method : ndarray of str
        ``"forward"`` or ``"shooting"``: how the periodic state was found.
    periodic_state : ndarray, shape (n, 2)
        State (x_s [m], x_s' [m/s]) at phase 0 at the start of the window.
    """

    status: np.ndarray
    message: np.ndarray
    rms_acceleration: np.ndarray
    peak_acceleration: np.ndarray
    max_side_force: np.ndarray
    travel_min: np.ndarray
    travel_max: np.ndarray
    stop_penetration: np.ndarray
    stop_force_peak: np.ndarray
    orbit_periods: np.ndarray
    settle_time: np.ndarray
    method: np.ndarray
    periodic_state: np.ndarray

    def __len__(self):
        return len(self.status)

    def to_dict(self, i):
        """Entry i as a dict of plain Python values."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)[i]
            out[f.name] = v.tolist() if isinstance(v, np.ndarray) else (v.item() if hasattr(v, "item") else v)
        return out


# ---------------------------------------------------------------------------
# Building the parameter rows.

@dataclass
class Cases:
    """Parameter rows of a batch of simulations, with their pre-check status."""

    P: np.ndarray
    tables: np.ndarray
    status: np.ndarray
    message: np.ndarray
    frequency: np.ndarray
    amplitude: np.ndarray


def build_cases(L1, L3, Dz, Dd, n, temperature_C, frequency, amplitude, params: ISUParameters, eos="bb"):
    """Parameter rows for simulations given elementwise (all arrays broadcast).

    Designs the linkage cannot represent at all (the arm too short to reach
    static or full jounce, a non-positive dimension) get status ``failed`` here.
    """
    if eos not in EOS_CHOICES:
        raise ValueError(f"eos={eos!r}: allowed {', '.join(EOS_CHOICES)}")
    L1, L3, Dz, Dd, n, T_C, f, A = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in
                                                          (L1, L3, Dz, Dd, n, temperature_C, frequency, amplitude)))
    L1, L3, Dz, Dd, n, T_C, f, A = (a.ravel() for a in (L1, L3, Dz, Dd, n, T_C, f, A))
    m = L1.size
    status = np.full(m, "ok", dtype=object)
    message = np.full(m, "", dtype=object)
    bad_dims = ~((Dz > 0) & (Dd > 0) & (n >= 1) & (L3 > 0) & (f > 0) & (A > 0))
    geom = Geometry(L1, L3, params)
    too_short = ~geom.valid
    status[too_short | bad_dims] = "failed"
    message[too_short] = (f"the arm cannot reach static and full jounce: L1 must exceed "
                          f"max(-x_static, L_JA + x_static) = {max(-params.x_static, params.L_JA + params.x_static):.4g} m")
    message[bad_dims & ~too_short] = "non-positive dimension, orifice count, frequency or amplitude"

    P = np.zeros((m, N_COLS))
    P[:, C_L1] = np.where(geom.valid, L1, 1.0)
    P[:, C_L2] = np.nan_to_num(geom.L2, nan=0.1)  # failed rows are never integrated
    P[:, C_L3] = L3
    P[:, C_H] = np.nan_to_num(geom.h)
    P[:, C_BETA2] = np.nan_to_num(geom.beta2)
    P[:, C_THST] = np.nan_to_num(geom.theta_ST)
    P[:, C_SPHI] = np.sin(P[:, C_BETA2] - P[:, C_THST])  # phi = beta2 - theta_ST, Eqs. 4-5
    P[:, C_CPHI] = np.cos(P[:, C_BETA2] - P[:, C_THST])
    P[:, C_XST] = params.x_static
    P[:, C_R1S] = np.nan_to_num(geom.r1_static)
    P[:, C_AO] = params.A_o
    P[:, C_EOS] = _gas.EOS_CODE[eos]
    P[:, C_GAMMA] = params.gamma
    P[:, C_A0], P[:, C_B0], P[:, C_A], P[:, C_B], P[:, C_C], P[:, C_R] = (
        params.A0, params.B0, params.a, params.b, params.c, params.R)
    c_comp, c_reb = _damper.damper_coefficients(np.where(Dz > 0, Dz, 1.0), np.where(Dd > 0, Dd, 1.0),
                                                np.maximum(n, 1.0), params)
    P[:, C_CCOMP] = c_comp
    P[:, C_CREB] = c_reb
    P[:, C_MU] = params.mu
    P[:, C_MS] = params.sprung_mass
    P[:, C_G] = params.g
    P[:, C_KSTOP] = params.k_stop
    P[:, C_LJA] = params.L_JA
    P[:, C_LRE] = params.L_RE
    P[:, C_AMP] = np.where(A > 0, A, 1.0)
    P[:, C_OMEGA] = 2.0 * np.pi * np.where(f > 0, f, 1.0)

    tables = []
    for T_val in np.unique(T_C):
        rows = T_C == T_val
        charge = _gas.gas_charge(eos, params.charge, float(T_val), params)
        P[rows, C_VST] = charge.V_static
        P[rows, C_NMOL] = charge.n_kmol
        P[rows, C_T] = charge.T
        P[rows, C_P0] = charge.P0
        P[rows, C_V0] = charge.V0
        if eos == "reference":
            tab = _gas.reference_table(charge.T, charge.V_static / charge.n_kmol)
            tables.append(tab.ln_p)
            P[rows, C_TAB] = len(tables) - 1
            P[rows, C_TLNV0] = tab.ln_v[0]
            P[rows, C_TDLNV] = tab.ln_v[1] - tab.ln_v[0]
    tab_arr = np.array(tables) if tables else np.zeros((1, 2))
    return Cases(P=P, tables=tab_arr, status=status, message=message, frequency=f, amplitude=A)


# ---------------------------------------------------------------------------
# The steady-state driver.

class _History:
    """Per-simulation history of phase-0 states and per-period RMS."""

    def __init__(self, m, maxp):
        self.S = np.zeros((m, maxp + 1, 2))
        self.R = np.zeros((m, maxp + 1))
        self.count = np.zeros(m, dtype=np.int64)

    def push(self, idx, Yend, stats, nper):
        for r, i in enumerate(idx):
            c = self.count[i]
            k = nper[r]
            self.S[i, c + 1:c + 1 + k] = Yend[r, :k]
            self.R[i, c + 1:c + 1 + k] = np.sqrt(stats[r, :k, S_MEANSQ])
            self.count[i] += k


def _orbit_check(hist, idx, P, k, settings):
    """Convergence test of orbit length k for rows idx.

    Returns (converged, near, e_now): converged by the forward criterion; near
    means the trajectory contracts towards a k-periodic state within the
    shooting trigger.
    """
    c = hist.count[idx]
    enough = c >= max(settings.min_periods, 3 * k)
    cc = np.where(enough, c, 3 * k)
    lag = np.arange(k)[None, :]
    a = cc[:, None] - lag
    S = hist.S[idx]
    R = hist.R[idx]
    r_ = np.arange(len(idx))[:, None]
    scale_x = P[idx, C_AMP][:, None]
    scale_v = (P[idx, C_AMP] * P[idx, C_OMEGA])[:, None]

    def res(j):
        d = S[r_, j] - S[r_, j - k]
        return np.maximum(np.abs(d[..., 0]) / scale_x, np.abs(d[..., 1]) / scale_v).max(axis=1)

    e_now = res(a)
    e_prev = res(a - k)
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.where(e_prev > 0, e_now / e_prev, 0.0)
        remaining = np.where(rho < 1.0, e_now * (1.0 + rho / (1.0 - rho)), np.inf)
    tiny = e_now < 1e-12
    rms_now = R[r_, a]
    rms_prev = R[r_, a - k]
    rms_ok = (np.abs(rms_now - rms_prev) <= settings.rms_rtol * np.maximum(rms_now, 1e-9)).all(axis=1)
    converged = enough & rms_ok & ((remaining <= settings.state_tol) | tiny)
    near = enough & (e_now < settings.shooting_trigger) & ((rho < 0.95) | (e_now < 1e-3))
    return converged, near, e_now


def _shoot(y0, P_rows, k, nsteps, tables, settings, integrator):
    """Newton's method on the k-period map for rows starting at y0.

    Returns (y, ok): the periodic state and whether it was accepted (converged,
    stable and near y0).
    """
    m = len(y0)
    scale = np.stack([P_rows[:, C_AMP], P_rows[:, C_AMP] * P_rows[:, C_OMEGA]], axis=1)
    y = y0.copy()
    ok = np.zeros(m, dtype=bool)
    alive = np.ones(m, dtype=bool)
    rad = np.full(m, np.inf)
    delta = 1e-7
    for _ in range(8):
        live = np.flatnonzero(alive & ~ok)
        if live.size == 0:
            break
        L = live.size
        Yb = np.concatenate([y[live], y[live] + np.array([1.0, 0.0]) * delta * scale[live],
                             y[live] + np.array([0.0, 1.0]) * delta * scale[live]])
        Pb = np.concatenate([P_rows[live]] * 3)
        kb = np.concatenate([k[live]] * 3)
        nb = np.concatenate([nsteps[live]] * 3)
        maxk = int(kb.max())
        stats = np.zeros((3 * L, maxk, N_STATS))
        Yend = np.zeros((3 * L, maxk, 2))
        status = np.zeros(3 * L, dtype=np.int64)
        integrator.advance(Yb, Pb, kb, nb, tables, stats, Yend, status)
        good = (status.reshape(3, L) == OK).all(axis=0)
        phi = Yb[:L]
        F = (phi - y[live]) / scale[live]
        J = np.empty((L, 2, 2))
        J[:, :, 0] = (Yb[L:2 * L] - phi) / scale[live] / delta
        J[:, :, 1] = (Yb[2 * L:] - phi) / scale[live] / delta
        eig = np.abs(np.linalg.eigvals(J)).max(axis=1)
        rad[live] = eig
        A = J - np.eye(2)[None]
        det = A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]
        good &= np.abs(det) > 1e-12
        dz = np.empty((L, 2))
        safe = np.where(good, det, 1.0)
        dz[:, 0] = -(A[:, 1, 1] * F[:, 0] - A[:, 0, 1] * F[:, 1]) / safe
        dz[:, 1] = -(-A[:, 1, 0] * F[:, 0] + A[:, 0, 0] * F[:, 1]) / safe
        res = np.abs(F).max(axis=1)
        done = good & (res < 1e-10)
        ok[live[done]] = True
        step = ~done & good
        y[live[step]] += dz[step] * scale[live[step]]
        alive[live[~good]] = False
        too_far = np.abs((y - y0) / scale).max(axis=1) > 0.2
        alive &= ~too_far
    ok &= rad < 1.0 - 1e-9
    ok &= np.abs((y - y0) / scale).max(axis=1) <= 0.2
    return y, ok


def _minimal_period(states, p, k, tol):
    """Smallest divisor d of k with which the window's phase-0 states repeat.

    Shooting on the k-period map may land on an orbit of a shorter period
    that divides k; the reported orbit length is the shortest one.
    """
    scale = np.array([p[C_AMP], p[C_AMP] * p[C_OMEGA]])
    for d in range(1, k):
        if k % d == 0 and np.abs((states[d:] - states[:-d]) / scale).max() <= 100 * tol:
            return d
    return k


def _advance_rows(integrator, Y, P, status, rows, nper, nsteps, tables):
    """Advance the simulations ``rows`` by ``nper`` periods, updating Y and status in place.

    Returns the per-period statistics, end-of-period states and status of those rows.
    """
    stats = np.zeros((rows.size, int(nper.max()), N_STATS))
    Yend = np.zeros((rows.size, int(nper.max()), 2))
    st = status[rows].copy()
    Yr = Y[rows].copy()
    integrator.advance(Yr, P[rows], nper, nsteps[rows], tables, stats, Yend, st)
    status[rows] = st
    Y[rows] = Yr
    return stats, Yend, st


def simulate_cases(cases: Cases, settings: RideSettings = RideSettings(), integrator: Integrator = ISU) -> RideResult:
    """Run every simulation of ``cases`` to its periodic steady state."""
    P = cases.P
    m = len(P)
    nsteps = settings.steps_per_period(cases.frequency)
    period = 1.0 / cases.frequency
    maxp = np.maximum(np.ceil(settings.max_time / period).astype(np.int64), 1)
    cap = max(int(maxp.max()), 3 * settings.max_orbit) + 2 * settings.max_orbit
    hist = _History(m, cap)
    status = np.where(cases.status == "ok", OK, -1).astype(np.int64)
    converged_k = np.zeros(m, dtype=np.int64)
    method = np.full(m, "", dtype=object)
    Y = np.zeros((m, 2))
    shoot_next = np.full(m, settings.min_periods, dtype=np.int64)

    while True:
        active = np.flatnonzero((status == OK) & (converged_k == 0) & (hist.count < maxp))
        if active.size == 0:
            break
        nper = np.ones(active.size, dtype=np.int64)  # one period per round, then the checks
        stats, Yend, st = _advance_rows(integrator, Y, P, status, active, nper, nsteps, cases.tables)
        alive = active[st == OK]
        okrows = st == OK
        hist.push(alive, Yend[okrows], stats[okrows], nper[okrows])
        if alive.size == 0:
            continue
        pending = alive.copy()
        near_k = np.zeros(m, dtype=np.int64)
        for k in range(1, settings.max_orbit + 1):
            if pending.size == 0:
                break
            conv, near, _ = _orbit_check(hist, pending, P, k, settings)
            converged_k[pending[conv]] = k
            method[pending[conv]] = "forward"
            fresh = pending[near & ~conv]
            near_k[fresh[near_k[fresh] == 0]] = k
            pending = pending[~conv]
        if settings.shooting and pending.size:
            cand = pending[(near_k[pending] > 0) & (hist.count[pending] >= shoot_next[pending])]
            if cand.size:
                ycand, ok = _shoot(Y[cand], P[cand], near_k[cand], nsteps[cand], cases.tables, settings, integrator)
                acc = cand[ok]
                Y[acc] = ycand[ok]
                converged_k[acc] = near_k[acc]
                method[acc] = "shooting"
                rej = cand[~ok]
                shoot_next[rej] = hist.count[rej] * 2

    # Reporting window: whole orbits from the periodic state.
    out = {name: np.full(m, np.nan) for name in RESULT_FIELDS}
    msg = np.array(cases.message, dtype=object)
    settle = hist.count * period
    win = np.flatnonzero((status == OK) & (converged_k > 0))
    periodic_state = np.where(((status == OK) & (converged_k > 0))[:, None], Y, np.nan)
    if win.size:
        nper = converged_k[win] * settings.window_orbits
        stats, Yend, st = _advance_rows(integrator, Y, P, status, win, nper, nsteps, cases.tables)
        for r, i in enumerate(win):
            if st[r] != OK:
                continue
            k = converged_k[i]
            s = stats[r, :nper[r]]
            per_rms = np.sqrt(s[:, S_MEANSQ])
            if nper[r] > k and np.abs(per_rms[k:] - per_rms[:-k]).max() > 10 * settings.rms_rtol * per_rms.max():
                status[i] = NO_PERIODIC
                msg[i] = (f"{STATUS_MESSAGES[NO_PERIODIC]}: the {k}-period state found after "
                          f"{settle[i]:.1f} s does not repeat over the window")
                continue
            converged_k[i] = _minimal_period(Yend[r, :nper[r]], P[i], k, settings.state_tol)
            out["rms_acceleration"][i] = np.sqrt(s[:, S_MEANSQ].mean())
            out["peak_acceleration"][i] = s[:, S_PEAKACC].max()
            out["max_side_force"][i] = s[:, S_SIDE].max()
            out["travel_min"][i] = s[:, S_WMIN].min()
            out["travel_max"][i] = s[:, S_WMAX].max()
            out["stop_penetration"][i] = s[:, S_PEN].max()
            out["stop_force_peak"][i] = s[:, S_STOPF].max()

    no_orbit = (status == OK) & (converged_k == 0)
    status[no_orbit] = NO_PERIODIC
    for i in np.flatnonzero(no_orbit):
        msg[i] = (f"{STATUS_MESSAGES[NO_PERIODIC]} within max_time = {settings.max_time:g} s "
                  f"(orbits of 1..{settings.max_orbit} periods searched)")
    for code, text in STATUS_MESSAGES.items():
        if code == NO_PERIODIC:
            continue
        for i in np.flatnonzero(status == code):
            j = hist.count[i]
            msg[i] = f"{text} (in forcing period {j + 1} of the run, t = {j * period[i]:.2f}..{(j + 1) * period[i]:.2f} s)"
    ok = status == OK
    for name in RESULT_FIELDS:
        out[name][~ok] = np.nan
    return RideResult(
        status=np.where(ok, "ok", "failed").astype(object),
        message=np.where(ok, "", msg).astype(object),
        orbit_periods=np.where(ok, converged_k, 0),
        settle_time=np.where(ok, settle, np.nan),
        method=np.where(ok, method, "").astype(object),
        periodic_state=np.where(ok[:, None], periodic_state, np.nan),
        **out,
    )


def steady_trajectory(design, temperature_C, frequency, amplitude, params, eos="bb",
                      settings: RideSettings = RideSettings(), orbits=None):
    """Time history of one design's periodic steady state (and its start-up).

    Runs the steady-state driver, then records every step over ``orbits``
    whole orbits (default: the settings' window) from the periodic state.

    Returns
    -------
    result : dict
        ``status``, ``message``, the scalar figures of :class:`RideResult`, and
        ``history``: dict of arrays ``t`` [s] (from the window start),
        ``x_s`` [m], ``v_s`` [m/s], ``w`` [m], ``acc`` [m/s^2], ``side_force``,
        ``spring_force``, ``damper_force`` [N] (at the piston), ``motion_ratio``.
    """
    cases = build_cases(design["L1"], design["L3"], design["Dz"], design["Dd"], design["n"],
                        temperature_C, frequency, amplitude, params, eos=eos)
    res = simulate_cases(cases, settings)
    out = res.to_dict(0)
    if out["status"] != "ok":
        out["history"] = None
        return out
    y0 = res.periodic_state[0]
    k = int(out["orbit_periods"])
    nper = (orbits or settings.window_orbits) * k
    nsteps = int(settings.steps_per_period(cases.frequency)[0])
    arr, code = trajectory(y0, cases.P[0], nsteps, nper, cases.tables)
    names = ("t", "x_s", "v_s", "w", "acc", "side_force", "spring_force", "damper_force", "motion_ratio")
    out["history"] = {n: arr[:, i] for i, n in enumerate(names)}
    return out
