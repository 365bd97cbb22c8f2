"""Kinematics of the crank-rod-piston linkage (MODEL.md section 2, paper Eqs. 1-18).

Every expected value here is computed independently of ``pipeline.model.kinematics``
(by hand with :mod:`math`, from a finite difference, or from an invariant the
paper states), never copied from the code's output.
"""
import math

import numpy as np
import pytest

from pipeline.model.kinematics import Geometry
from pipeline.model.parameters import sun2025

P = sun2025()

# Designs spanning the study's bounds (MODEL.md section 7: L1 0.35-0.60 m,
# L3 0.20-0.36 m), plus the baseline (0.40, 0.23) and the paper's optimum.
DESIGNS = [
    (0.35, 0.20),
    (0.35, 0.36),
    (0.40, 0.23),
    (0.475, 0.28),
    (0.5282, 0.3498),
    (0.60, 0.20),
    (0.60, 0.36),
]
L1S = np.array([d[0] for d in DESIGNS])
L3S = np.array([d[1] for d in DESIGNS])


def hand_L2(L1, N=2.94e4, P_ni=145e5, A_o=6.4e-3, x_static=-0.163, L_JA=0.3630):
    """L2 = N L1 cos(theta_ST) / (P_ni A_o cos(theta_FJ / 2)), MODEL.md section 2."""
    theta_ST = math.asin(-x_static / L1)
    theta_FJ = theta_ST + math.asin((L_JA + x_static) / L1)
    return N * L1 * math.cos(theta_ST) / (P_ni * A_o * math.cos(theta_FJ / 2.0))


def test_baseline_crank_length_matches_hand_calculation_and_paper():
    g = Geometry(0.40, 0.23, P)
    expected = hand_L2(0.40)
    assert float(g.L2) == pytest.approx(expected, rel=1e-12)
    # MODEL.md section 8: the paper's baseline L2 is 0.12991 m.
    assert float(g.L2) == pytest.approx(0.12991, rel=1e-4)


# L2 = N L1 cos(theta_ST) / (P_ni A_o cos(theta_FJ / 2)) by hand, P_ni A_o = 92800 N:
#   L1 0.35:   10290 * 0.88494 / (92800 * 0.85443) = 0.11484 m
#   L1 0.45:   13230 * 0.93209 / (92800 * 0.91487) = 0.14525 m
#   L1 0.5282: 15529 * 0.95119 / (92800 * 0.93902) = 0.16951 m
#   L1 0.60:   17640 * 0.96239 / (92800 * 0.95310) = 0.19194 m
@pytest.mark.parametrize("L1, L2", [(0.35, 0.11484), (0.45, 0.14525), (0.5282, 0.16951), (0.60, 0.19194)])
def test_crank_length_by_hand_for_other_arms(L1, L2):
    assert float(Geometry(L1, 0.25, P).L2) == pytest.approx(L2, rel=5e-5)


@pytest.mark.parametrize("L1, L3", DESIGNS)
def test_crank_length_puts_the_charged_spring_in_equilibrium_at_static(L1, L3):
    # What L2 is for: at static the spring force P_ni A_o, through the motion ratio
    # d(dY)/dw (a central difference of the piston travel), carries the load N.
    g, step = Geometry(L1, L3, P), 1e-5
    G0 = (g.state(step)["dY"] - g.state(-step)["dY"]) / (2 * step)
    assert 145e5 * 6.4e-3 * float(G0) == pytest.approx(2.94e4, rel=1e-8)


def test_derived_angles_by_hand():
    # L1 = 0.40 m. At static the wheel is 0.163 m below the pivot: L1 sin(theta_ST) = 0.163,
    # theta_ST = asin(0.4075) = 0.419715 rad. At full jounce it is 0.363 - 0.163 = 0.200 m
    # = L1 / 2 above it, so the arm turns a further pi/6: theta_FJ = 0.419715 + 0.523599
    # = 0.943314 rad. h = L2 cos(theta_FJ / 2) = 0.129909 * 0.890817 = 0.115725 m (Eq. 1);
    # beta1 = arcsin(h / L2) = pi/2 - theta_FJ/2 = 1.099140 rad (Eq. 2), beta2 = beta1 + theta_FJ (Eq. 3).
    g = Geometry(0.40, 0.23, P)
    assert 0.40 * math.sin(float(g.theta_ST)) == pytest.approx(0.163, rel=1e-12)
    assert float(g.theta_FJ - g.theta_ST) == pytest.approx(math.pi / 6, rel=1e-12)
    assert float(g.theta_ST) == pytest.approx(0.419715, abs=1e-6)
    assert float(g.theta_FJ) == pytest.approx(0.943314, abs=1e-6)
    assert float(g.h) == pytest.approx(0.115725, abs=1e-6)
    assert float(g.beta1) == pytest.approx(1.099140, abs=1e-6)
    assert float(g.beta2) == pytest.approx(1.099140 + 0.943314, abs=2e-6)


@pytest.mark.parametrize("L1, L3", DESIGNS)
def test_rod_angle_is_zero_at_static_and_full_jounce(L1, L3):
    # The paper's design rule: no side force at static and at full jounce.
    st = Geometry(L1, L3, P).state(np.array([0.0, P.L_JA]))
    assert st["reach"].all()
    np.testing.assert_allclose(st["theta3"], 0.0, atol=1e-12)


@pytest.mark.parametrize("L1, L3", DESIGNS)
def test_crank_angle_is_beta2_at_static_and_beta1_at_full_jounce(L1, L3):
    g = Geometry(L1, L3, P)
    theta_FJ = math.asin(0.163 / L1) + math.asin((0.3630 - 0.163) / L1)
    beta1 = math.pi / 2 - theta_FJ / 2  # Eq. 2 with h = L2 cos(theta_FJ / 2)
    st = g.state(np.array([0.0, P.L_JA]))
    assert st["theta2"][0] == pytest.approx(beta1 + theta_FJ, abs=1e-12)
    assert st["theta2"][1] == pytest.approx(beta1, abs=1e-12)


def test_piston_travel_is_zero_at_static_and_positive_in_jounce():
    g = Geometry(L1S, L3S, P)
    np.testing.assert_allclose(g.state(0.0)["dY"], 0.0, atol=1e-15)
    w = np.linspace(0.0, P.L_JA, 201)[1:, None]  # (0, L_JA], against the batch
    dY = g.state(w)["dY"]
    assert dY.shape == (200, len(DESIGNS))
    assert np.all(dY > 0)


def test_motion_ratio_matches_finite_difference_of_piston_travel():
    g = Geometry(L1S, L3S, P)
    step = 1e-5  # central difference: truncation ~1e-10 relative, round-off ~1e-11
    w = np.linspace(P.L_RE, P.L_JA, 61)[:, None]
    G = g.state(w)["G"]
    fd = (g.state(w + step)["dY"] - g.state(w - step)["dY"]) / (2 * step)
    assert np.all(np.isfinite(G))
    np.testing.assert_allclose(G, fd, rtol=1e-6)


def test_loop_closure_eq13():
    # Eq. 13 in components: r1 = L2 cos(theta2) + L3 cos(theta3),
    #                       h  = L2 sin(theta2) + L3 sin(theta3).
    g = Geometry(L1S, L3S, P)
    w = np.linspace(P.L_RE, P.L_JA, 41)[:, None]
    st = g.state(w)
    L2 = np.array([hand_L2(L1) for L1 in L1S])
    theta_FJ = np.arcsin(0.163 / L1S) + np.arcsin((0.3630 - 0.163) / L1S)
    h = L2 * np.cos(theta_FJ / 2)
    np.testing.assert_allclose(st["r1"], L2 * np.cos(st["theta2"]) + L3S * np.cos(st["theta3"]),
                               rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(np.broadcast_to(h, st["theta2"].shape),
                               L2 * np.sin(st["theta2"]) + L3S * np.sin(st["theta3"]),
                               rtol=1e-12, atol=1e-15)


def test_arm_angle_by_hand():
    # L1 = 0.40 m, wheel height above the pivot x = w - 0.163 m, sin(theta_w) = x / L1:
    #   w = 0.363 (full jounce): x = +0.200 = L1 / 2          -> theta_w = +pi/6
    #   w = 0.163:               x = 0                        -> theta_w = 0 (arm horizontal)
    #   w = -0.037:              x = -0.200 = -L1 / 2         -> theta_w = -pi/6
    #   w = -0.119843:           x = -0.282843 = -L1 / sqrt 2 -> theta_w = -pi/4 (inside full rebound -0.12)
    w = np.array([0.363, 0.163, -0.037, 0.163 - 0.40 / math.sqrt(2.0)])
    st = Geometry(0.40, 0.23, P).state(w)
    np.testing.assert_allclose(st["theta_w"], [math.pi / 6, 0.0, -math.pi / 6, -math.pi / 4], atol=1e-12)


def test_wheel_stays_on_the_arm_circle_outboard_of_the_pivot():
    # The wheel centre (L1 cos theta_w, L1 sin theta_w) sits at the height x = w + x_static,
    # on the outboard side (cos theta_w > 0); at static the arm hangs theta_ST below the horizontal.
    g = Geometry(L1S, L3S, P)
    w = np.linspace(P.L_RE, P.L_JA, 11)[:, None]
    theta_w = g.state(w)["theta_w"]
    np.testing.assert_allclose(L1S * np.sin(theta_w), np.broadcast_to(w + P.x_static, theta_w.shape),
                               rtol=0, atol=1e-15)
    assert np.all(np.cos(theta_w) > 0)
    np.testing.assert_allclose(g.state(0.0)["theta_w"], -g.theta_ST, rtol=1e-14)


@pytest.mark.parametrize("L1, L3", DESIGNS)
def test_whole_travel_is_in_reach(L1, L3):
    st = Geometry(L1, L3, P).state(np.linspace(P.L_RE, P.L_JA, 101))
    assert st["reach"].all()
    for key in ("theta_w", "theta2", "theta3", "r1", "dY", "G"):
        assert np.all(np.isfinite(st[key])), key


@pytest.mark.parametrize("L1, L3", [(0.40, 0.23), (0.35, 0.36), (0.60, 0.20)])
def test_out_of_reach_past_the_vertical_gives_nan(L1, L3):
    # The arm is vertical where x = w + x_static = +-L1.
    w_up = L1 - P.x_static  # w + x_static == L1
    w_down = -L1 - P.x_static  # w + x_static == -L1
    w = np.array([w_up, w_up + 0.01, w_up + 0.5, w_down, w_down - 0.01])
    st = Geometry(L1, L3, P).state(w)
    assert not st["reach"].any()
    for key in ("theta_w", "theta2", "theta3", "r1", "dY", "G"):
        assert np.all(np.isnan(st[key])), key


@pytest.mark.parametrize("L1", [0.19, 0.17, 0.10])
def test_arm_too_short_for_full_jounce_is_invalid(L1):
    # Full jounce needs L_JA + x_static = 0.200 m of height above the pivot.
    g = Geometry(np.array([L1, 0.40]), np.array([0.23, 0.23]), P)
    assert g.valid.tolist() == [False, True]
    assert np.isnan(g.L2[0])
    st = g.state(0.0)
    assert st["reach"].tolist() == [False, True]
    assert np.isnan(st["dY"][0]) and np.isnan(st["G"][0])


# ---------------------------------------------------------------- parameters

def test_baseline_parameters_are_table_a1():
    # MODEL.md section 1 (paper Table A1).
    table = dict(V_ni=1230e-6, P_ni=145e5, L_JA=0.3630, L_RE=-0.1200, A_o=6.4e-3, A_g=6.4e-3,
                 x_static=-0.163, g=9.8, N=2.94e4, mu=0.0, A0=136.2, B0=5.046e-2, a=2.617e-2,
                 b=-6.91e-3, c=4.2e4, R=8.3145, M=28.013, rho=850.0, Cz=0.7, Cd=0.6,
                 k_stop=1e7, charge="recharged", check_valve="compression")
    for name, value in table.items():
        assert getattr(P, name) == value, name
    assert P.sprung_mass == pytest.approx(3000.0, rel=1e-12)


@pytest.mark.parametrize("field, value", [
    ("V_ni", -1.0),
    ("V_ni", float("nan")),
    ("P_ni", 0.0),
    ("L_JA", -0.1),
    ("A_o", 0.0),
    ("N", -2.94e4),
    ("rho", 0.0),
    ("k_stop", 0.0),
    ("L_RE", 0.12),
    ("x_static", 0.0),
    ("mu", -0.1),
    ("T_charge_C", -300.0),
    ("charge", "hot"),
    ("check_valve", "both"),
])
def test_invalid_parameter_raises_naming_the_field(field, value):
    from pipeline.model.parameters import ISUParameters

    with pytest.raises(ValueError, match=rf"\b{field}\b"):
        ISUParameters(**{field: value})
    with pytest.raises(ValueError, match=rf"\b{field}\b"):
        P.replace(**{field: value})


@pytest.mark.parametrize("field, value", [("T_charge_C", float("nan")), ("V_ni", float("inf")),
                                          ("L_RE", -float("inf"))])
def test_non_finite_parameter_is_rejected(field, value):
    from pipeline.model.parameters import ISUParameters

    with pytest.raises(ValueError, match=field):
        ISUParameters(**{field: value})
