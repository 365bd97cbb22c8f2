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
    # k = rho A_o^3 / 2 = 850 * 2.62144e-7 / 2 = 1.114112e-4 kg m^3; orifices
    # n Cz A_z = 3 * 0.7 * 7.0686e-6 = 1.48440e-5 m^2; valve Cd A_d = 0.6 * 1.96350e-5 = 1.17810e-5 m^2.
    k = 850.0 * 6.4e-3**3 / 2
    orifices = 3 * 0.7 * math.pi * 0.003**2 / 4
    valve = 0.6 * math.pi * 0.005**2 / 4
    c_comp, c_reb = damper_coefficients(3e-3, 5e-3, 3, P.replace(check_valve="rebound"))
    assert float(c_comp) == pytest.approx(k / orifices**2, rel=1e-12)
    assert float(c_reb) == pytest.approx(k / (orifices + valve) ** 2, rel=1e-12)
    # the hand numbers: 1.114112e-4 / 1.48440e-5^2 and 1.114112e-4 / 2.66220e-5^2 [N s^2/m^2]
    assert float(c_comp) == pytest.approx(5.05621e5, rel=1e-5)
    assert float(c_reb) == pytest.approx(1.57163e5, rel=1e-5)


@pytest.mark.parametrize("design", [dict(Dz=3e-3, Dd=5e-3, n=3), dict(Dz=2e-3, Dd=4e-3, n=2)])
def test_flipping_the_check_valve_swaps_the_two_coefficients(design):
    # The valve only chooses which stroke gets the extra flow area.
    c_comp, c_reb = damper_coefficients(*design.values(), P)
    f_comp, f_reb = damper_coefficients(*design.values(), P.replace(check_valve="rebound"))
    assert float(f_comp) == pytest.approx(float(c_reb), rel=1e-14)
    assert float(f_reb) == pytest.approx(float(c_comp), rel=1e-14)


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
    # the hand numbers: 850 * 2.62144e-7 * 0.64 / 2 = 7.13030e-5 over area^2, with area
    # 2 * 0.7 * 3.1416e-6 + 0.6 * 1.2566e-5 = 1.19381e-5 m^2 -> 5.00313e5 N;
    # 5 * 0.7 * 2.8274e-5 + 0.6 * 1.1310e-4 = 1.66819e-4 m^2 -> 2562.24 N.
    assert expected == pytest.approx({2: 5.00313e5, 5: 2562.24}[design["n"]], rel=1e-5)


# ---------------------------------------------------------------- linkage forces

THETA3 = np.array([-0.15, -0.05, 0.02, 0.1, 0.18])  # the travel's range is -0.08..0.18 rad
F_P = 4.6e4


@pytest.mark.parametrize("mu", [0.0, 0.05, 0.2])
def test_side_force_vanishes_at_zero_rod_angle(mu):
    assert float(side_force(F_P, 0.0, mu)) == 0.0
    assert float(side_force(-F_P, 0.0, mu)) == 0.0


# Rod slopes whose forces are round numbers by hand (mu = 0, F_P = 46 000 N): the wall takes
# the rod force's lateral part, the rod force is the hypotenuse of the force triangle.
#   3-4-5 rod, tan = 3/4:    F_cs = 0.75 F_P = 34 500 N,       F_con = 5/4 F_P = 57 500 N
#   45 deg, tan = 1:         F_cs = F_P = 46 000 N,            F_con = sqrt(2) F_P = 65 053.8 N
#   -30 deg, tan = -1/sqrt3: F_cs = -F_P / sqrt3 = -26 558.1 N, F_con = 2 F_P / sqrt3 = 53 116.2 N
HAND_SLOPES = [(math.atan2(3.0, 4.0), 34500.0, 57500.0), (math.pi / 4, 46000.0, 65053.82),
               (-math.pi / 6, -26558.11, 53116.22)]


@pytest.mark.parametrize("theta3, F_cs, F_con", HAND_SLOPES)
def test_side_and_rod_force_without_friction_by_hand(theta3, F_cs, F_con):
    assert float(side_force(F_P, theta3, 0.0)) == pytest.approx(F_cs, rel=1e-6)
    assert float(rod_force(F_P, theta3, 0.0)) == pytest.approx(F_con, rel=1e-6)


def test_rod_force_without_friction_closes_force_triangle():
    # mu = 0: F_con^2 = F_P^2 + F_cs^2 (the axial force and the wall force are at right angles).
    F_con = rod_force(F_P, THETA3, 0.0)
    F_cs = side_force(F_P, THETA3, 0.0)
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
    root = _implicit_side_force(F_P, theta3, mu)
    assert F_cs == pytest.approx(root, rel=1e-10)
    # Free body of the piston with the bracketed root: the rod force along the rod balances
    # the wall force across the bore and the piston force less friction along it (Eqs. 19-21).
    F_con = float(rod_force(F_P, theta3, mu))
    assert F_con * math.sin(theta3) == pytest.approx(root, rel=1e-10)
    assert F_con * math.cos(theta3) + mu * root == pytest.approx(F_P, rel=1e-10)


W_TRAVEL = np.array([-0.11, -0.05, 0.1, 0.2, 0.3])  # wheel travels with theta3 != 0 [m]


@pytest.mark.parametrize("L1, L3", [(0.40, 0.23), (0.60, 0.20)])
def test_wheel_force_without_friction_is_virtual_work(L1, L3):
    # mu = 0: F_wheel dw = F_P d(dY), with d(dY)/dw by a central difference of the piston travel.
    g, step = Geometry(L1, L3, P), 1e-5
    st = g.state(W_TRAVEL)
    fd = (g.state(W_TRAVEL + step)["dY"] - g.state(W_TRAVEL - step)["dY"]) / (2 * step)
    np.testing.assert_allclose(wheel_force(F_P, st["G"], st["theta3"], 0.0), F_P * fd, rtol=1e-6)


@pytest.mark.parametrize("mu", [0.05, 0.2])
def test_wheel_force_with_friction_balances_the_crank_moment(mu):
    # Eqs. 30, 33: the rod force F_con (free body of the piston, from the bracketed root)
    # acts on the crank with lever L2 sin(theta2 - theta3); the wheel force on the arm with
    # lever L1 cos(theta_w). Arm and crank turn together, so the two moments balance.
    g = Geometry(0.40, 0.23, P)
    st = g.state(W_TRAVEL)
    for i, theta3 in enumerate(st["theta3"]):
        F_con = (F_P - mu * _implicit_side_force(F_P, theta3, mu)) / math.cos(theta3)
        moment = F_con * float(g.L2) * math.sin(st["theta2"][i] - theta3)
        F_w = float(wheel_force(F_P, st["G"][i], theta3, mu))
        assert F_w * 0.40 * math.cos(st["theta_w"][i]) == pytest.approx(moment, rel=1e-10)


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

K, C, D = 1e7, 7.5e4, 1e-3  # MODEL.md section 6 defaults
L_JA, L_RE = 0.3630, -0.1200
RATES = np.array([-2.0, -0.5, -1e-3, 0.0, 1e-3, 0.5, 2.0])  # travel rates w' [m/s]


def _stop(w, wd=0.0, c=C):
    return stop_force(np.asarray(w, dtype=float), np.asarray(wd, dtype=float), L_JA, L_RE, K, c, D)


def test_stop_force_is_zero_inside_travel():
    w = np.linspace(L_RE, L_JA, 501)
    for wd in RATES:
        assert np.all(_stop(w, wd) == 0.0)
    assert np.all(stop_penetration(w, L_JA, L_RE) == 0.0)


@pytest.mark.parametrize("limit", [L_JA, L_RE])
@pytest.mark.parametrize("eps", [1e-9, 1e-6, 1e-3])
@pytest.mark.parametrize("wd", RATES)
def test_stop_force_is_continuous_at_contact(limit, eps, wd):
    """No jump at first contact whatever the travel rate: the damping ramps from zero (d -> 0+)."""
    inside = limit - eps if limit > 0 else limit + eps
    outside = limit + eps if limit > 0 else limit - eps
    jump = abs(float(_stop(outside, wd)) - float(_stop(inside, wd)))
    d = abs(outside - limit)  # the penetration as the law sees it (eps up to rounding)
    # elastic part k d plus the ramp's damping, at most c S(d / d_stop) |w'| <= c 3 (d / d_stop)^2 |w'|
    assert jump <= (K * d + C * 3 * (d / D) ** 2 * abs(wd)) * (1 + 1e-12)
    assert float(_stop(limit, wd)) == 0.0


def test_stop_force_never_pulls():
    """A bumper pushes: never towards the stop it is compressed against, whatever the rate."""
    d = np.geomspace(1e-7, 0.06, 200)
    for wd in np.linspace(-5.0, 5.0, 41):
        assert np.all(_stop(L_JA + d, wd) >= 0.0)
        assert np.all(_stop(L_RE - d, wd) <= 0.0)
    # leaving the jounce stop fast enough, the damping would pull: clamped to zero
    assert float(_stop(L_JA + 2e-3, -1.0)) == 0.0  # k d = 2e4 N < c w' = 7.5e4 N
    assert float(_stop(L_RE - 2e-3, 1.0)) == 0.0


def test_stop_force_at_rest_is_the_elastic_law():
    d = np.array([1e-6, 1e-4, 5e-4, 0.01, 0.057])
    np.testing.assert_allclose(_stop(L_JA + d, 0.0), K * d, rtol=1e-9)
    np.testing.assert_allclose(_stop(L_RE - d, 0.0), -K * d, rtol=1e-9)  # holds the wheel to the arm
    np.testing.assert_array_equal(_stop(L_JA + d, 0.7, c=0.0), _stop(L_JA + d, 0.0))  # c_stop = 0: any rate


def test_stop_force_past_the_ramp_is_spring_plus_damper():
    """For d >= d_stop the ramp is full: k d + c w' where that pushes (hand values)."""
    # jounce, d = 2 mm, entering at 0.3 m/s: 1e7 * 2e-3 + 7.5e4 * 0.3 = 20000 + 22500 N
    assert float(_stop(L_JA + 2e-3, 0.3)) == pytest.approx(42500.0, rel=1e-12)
    # jounce, d = 5 mm, leaving at 0.2 m/s: 50000 - 15000 N
    assert float(_stop(L_JA + 5e-3, -0.2)) == pytest.approx(35000.0, rel=1e-12)
    # rebound, d = 1 mm exactly (S = 1), entering at -0.4 m/s: -10000 - 30000 N
    assert float(_stop(L_RE - 1e-3, -0.4)) == pytest.approx(-40000.0, rel=1e-12)
    # half-way up the ramp, S(0.5) = 0.5: d = 0.5 mm, 0.2 m/s into the jounce stop: 5000 + 7500 N
    assert float(_stop(L_JA + 5e-4, 0.2)) == pytest.approx(12500.0, rel=1e-12)


def test_stop_penetration_outside_travel():
    w = np.array([L_JA + 0.034, L_RE - 0.017, L_JA + 1e-6])
    np.testing.assert_allclose(stop_penetration(w, L_JA, L_RE), [0.034, 0.017, 1e-6], rtol=1e-9)


@pytest.mark.parametrize("field, value", [("c_stop", -1.0), ("d_stop", 0.0), ("d_stop", -1e-3), ("k_stop", 0.0)])
def test_invalid_stop_parameter_raises_naming_it(field, value):
    with pytest.raises(ValueError, match=rf"parameter {field}=.*must be"):
        P.replace(**{field: value})
