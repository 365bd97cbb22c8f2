"""Damper (MODEL.md section 4, Eqs. 31-34), linkage forces (section 5, Eqs. 19-21,
30, 33), travel stops (section 6), and the static equilibrium they close with
the gas spring (section 3).
"""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from pipeline.model import gas
from pipeline.model.damper import damper_coefficients, damper_force
from pipeline.model.kinematics import Geometry
from pipeline.model.linkage import rod_force, side_force, stop_force, stop_penetration, wheel_force
from pipeline.model.parameters import sun2025

P = sun2025()
BASE = dict(Dz=3e-3, Dd=5e-3, n=3)
VELOCITIES = np.array([1e-3, 0.05, 0.3, 1.0, 2.5])  # piston speeds [m/s]


def _force(v, params=P, Dz=3e-3, Dd=5e-3, n=3):
    c_comp, c_reb = damper_coefficients(Dz, Dd, n, params)
    return damper_force(np.asarray(v, dtype=float), c_comp, c_reb)


# ---------------------------------------------------------------- damper

def test_damper_force_by_hand_at_baseline():
    # Eq. 31, baseline (Table A1): rho 850, A_o 6.4e-3, n 3, Cz 0.7, Dz 3 mm,
    # Cd 0.6, Dd 5 mm. Compression: orifices and check valve in parallel;
    # rebound: orifices only.
    rho, A_o = 850.0, 6.4e-3
    A_z = math.pi * 0.003**2 / 4
    A_d = math.pi * 0.005**2 / 4
    v = 0.5
    F_comp = rho * A_o**3 * v**2 / (2 * (3 * 0.7 * A_z + 0.6 * A_d) ** 2)
    F_reb = -rho * A_o**3 * v**2 / (2 * (3 * 0.7 * A_z) ** 2)
    assert float(_force(v)) == pytest.approx(F_comp, rel=1e-12)
    assert float(_force(-v)) == pytest.approx(F_reb, rel=1e-12)
    assert F_comp == pytest.approx(39290.8, rel=1e-5)  # the hand number itself


def test_damper_coefficients_by_hand_for_flipped_valve():
    k = 850.0 * 6.4e-3**3 / 2
    orifices = 3 * 0.7 * math.pi * 0.003**2 / 4
    valve = 0.6 * math.pi * 0.005**2 / 4
    c_comp, c_reb = damper_coefficients(3e-3, 5e-3, 3, P.replace(check_valve="rebound"))
    assert float(c_comp) == pytest.approx(k / orifices**2, rel=1e-12)
    assert float(c_reb) == pytest.approx(k / (orifices + valve) ** 2, rel=1e-12)


@pytest.mark.parametrize("check_valve", ["compression", "rebound"])
def test_damper_force_has_sign_of_velocity_and_vanishes_at_rest(check_valve):
    params = P.replace(check_valve=check_valve)
    assert np.all(_force(VELOCITIES, params) > 0)
    assert np.all(_force(-VELOCITIES, params) < 0)
    assert float(_force(0.0, params)) == 0.0


def test_rebound_is_stiffer_with_default_check_valve():
    assert P.check_valve == "compression"
    assert np.all(np.abs(_force(-VELOCITIES)) > np.abs(_force(VELOCITIES)))


def test_compression_is_stiffer_with_check_valve_in_rebound():
    params = P.replace(check_valve="rebound")
    assert np.all(np.abs(_force(VELOCITIES, params)) > np.abs(_force(-VELOCITIES, params)))


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_damper_force_scales_with_velocity_squared(sign):
    v = sign * VELOCITIES
    np.testing.assert_allclose(_force(3.0 * v), 9.0 * _force(v), rtol=1e-13)


@pytest.mark.parametrize("design", [dict(Dz=2e-3, Dd=4e-3, n=2), dict(Dz=6e-3, Dd=12e-3, n=5)])
def test_damper_force_by_hand_at_bound_designs(design):
    A_z = math.pi * design["Dz"] ** 2 / 4
    A_d = math.pi * design["Dd"] ** 2 / 4
    v = 0.8
    expected = 850.0 * 6.4e-3**3 * v**2 / (2 * (design["n"] * 0.7 * A_z + 0.6 * A_d) ** 2)
    assert float(_force(v, **design)) == pytest.approx(expected, rel=1e-12)


# ---------------------------------------------------------------- linkage forces

THETA3 = np.array([-0.15, -0.05, 0.02, 0.1, 0.18])  # the travel's range is -0.08..0.18 rad
F_P = 4.6e4


@pytest.mark.parametrize("mu", [0.0, 0.05, 0.2])
def test_side_force_vanishes_at_zero_rod_angle(mu):
    assert float(side_force(F_P, 0.0, mu)) == 0.0
    assert float(side_force(-F_P, 0.0, mu)) == 0.0


def test_side_force_without_friction_is_f_p_tan_theta3():
    np.testing.assert_allclose(side_force(F_P, THETA3, 0.0), F_P * np.tan(THETA3), rtol=1e-14)


def test_rod_force_without_friction_closes_force_triangle():
    # mu = 0: F_con = F_P / cos(theta3), and F_con^2 = F_P^2 + F_cs^2.
    F_con = rod_force(F_P, THETA3, 0.0)
    F_cs = side_force(F_P, THETA3, 0.0)
    np.testing.assert_allclose(F_con, F_P / np.cos(THETA3), rtol=1e-14)
    np.testing.assert_allclose(F_con**2, F_P**2 + F_cs**2, rtol=1e-12)


def _implicit_side_force(F, theta3, mu):
    """Root of F_cs - (F - mu F_cs) tan(theta3) = 0 (Eqs. 19-20), by bracketing."""
    f = lambda x: x - (F - mu * x) * math.tan(theta3)
    span = 2 * abs(F * math.tan(theta3)) + 1.0
    return brentq(f, -span, span, xtol=1e-12, rtol=1e-14)


@pytest.mark.parametrize("mu", [0.05, 0.2, 0.5])
@pytest.mark.parametrize("theta3", THETA3.tolist())
def test_side_and_rod_force_with_friction_satisfy_eqs_19_21(mu, theta3):
    F_cs = float(side_force(F_P, theta3, mu))
    assert F_cs == pytest.approx(_implicit_side_force(F_P, theta3, mu), rel=1e-10)
    assert F_cs == pytest.approx((F_P - mu * F_cs) * math.tan(theta3), rel=1e-12)
    F_con = float(rod_force(F_P, theta3, mu))
    assert F_con == pytest.approx((F_P - mu * F_cs) / math.cos(theta3), rel=1e-12)


@pytest.mark.parametrize("mu", [0.0, 0.2])
def test_wheel_force_is_net_axial_force_times_motion_ratio(mu):
    G = 0.33
    for theta3 in THETA3:
        F_cs = _implicit_side_force(F_P, theta3, mu)
        expected = (F_P - mu * F_cs) * G  # MODEL.md section 5 / linkage docstring
        assert float(wheel_force(F_P, G, theta3, mu)) == pytest.approx(expected, rel=1e-10)


# ---------------------------------------------------------------- static equilibrium

DESIGNS = [(0.40, 0.23), (0.35, 0.20), (0.5282, 0.3498), (0.60, 0.36)]


@pytest.mark.parametrize("L1, L3", DESIGNS)
@pytest.mark.parametrize("eos", ["bb", "reference"])
@pytest.mark.parametrize("charge", ["recharged", "relevelled"])
@pytest.mark.parametrize("T_C0", [20.0, 70.0, 120.0])
def test_static_wheel_force_carries_the_load(L1, L3, eos, charge, T_C0):
    # L2 is chosen so that P_ni A_o G(0) = N (MODEL.md section 2); both charge
    # rules put P_ni at w = 0, so the spring holds N at every temperature.
    ch = gas.gas_charge(eos, charge, T_C0, P)
    st = Geometry(L1, L3, P).state(0.0)
    F_k = gas.pressure(ch.V_static, ch, P) * P.A_o  # Eq. 29
    F = wheel_force(F_k, st["G"], st["theta3"], 0.0)
    assert float(F) == pytest.approx(2.94e4, rel=1e-9)


def _sealed_wheel_force(T_C0, w):
    ch = gas.gas_charge("bb", "sealed", T_C0, P)
    st = Geometry(0.40, 0.23, P).state(w)
    V = ch.V_static - P.A_o * st["dY"]  # Eq. 23 with A_g dZ = A_o dY
    return wheel_force(gas.pressure(V, ch, P) * P.A_o, st["G"], st["theta3"], 0.0)


@pytest.mark.parametrize("T_C0, ratio", [(70.0, 1.10), (120.0, 1.30)])
def test_sealed_spring_carries_more_than_the_load(T_C0, ratio):
    # MODEL.md section 3: 1.10 N and 1.30 N at full rebound for the baseline.
    assert float(_sealed_wheel_force(T_C0, P.L_RE)) / 2.94e4 == pytest.approx(ratio, rel=2e-2)
    w = np.linspace(P.L_RE, P.L_JA, 301)
    assert np.all(_sealed_wheel_force(T_C0, w) > 2.94e4)


# ---------------------------------------------------------------- travel stops

K = 1e7
L_JA, L_RE = 0.3630, -0.1200


def test_stop_force_is_zero_inside_travel():
    w = np.linspace(L_RE, L_JA, 501)
    assert np.all(stop_force(w, L_JA, L_RE, K) == 0.0)
    assert np.all(stop_penetration(w, L_JA, L_RE) == 0.0)


@pytest.mark.parametrize("limit", [L_JA, L_RE])
@pytest.mark.parametrize("eps", [1e-9, 1e-6, 1e-3])
def test_stop_force_is_continuous_at_the_limits(limit, eps):
    inside = limit - eps if limit > 0 else limit + eps
    outside = limit + eps if limit > 0 else limit - eps
    jump = abs(float(stop_force(outside, L_JA, L_RE, K)) - float(stop_force(inside, L_JA, L_RE, K)))
    assert jump <= K * eps * (1 + 1e-6)
    assert float(stop_force(limit, L_JA, L_RE, K)) == 0.0


def test_stop_force_beyond_jounce_and_rebound():
    beyond_jounce = L_JA + np.array([1e-4, 0.01, 0.057])
    np.testing.assert_allclose(stop_force(beyond_jounce, L_JA, L_RE, K),
                               1e7 * np.array([1e-4, 0.01, 0.057]), rtol=1e-9)
    beyond_rebound = L_RE - np.array([1e-4, 0.017, 0.05])
    F = stop_force(beyond_rebound, L_JA, L_RE, K)
    assert np.all(F < 0)  # holds the wheel to the arm
    np.testing.assert_allclose(F, -1e7 * np.array([1e-4, 0.017, 0.05]), rtol=1e-9)


def test_stop_penetration_outside_travel():
    w = np.array([L_JA + 0.034, L_RE - 0.017, L_JA + 1e-6])
    np.testing.assert_allclose(stop_penetration(w, L_JA, L_RE), [0.034, 0.017, 1e-6], rtol=1e-9)
