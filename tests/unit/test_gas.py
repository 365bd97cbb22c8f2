"""Nitrogen gas spring (MODEL.md section 3, paper Eqs. 22-29).

The independent references are: the Beattie-Bridgeman law written out again here
from MODEL.md, CoolProp's ``PropsSI`` called directly (the reference equation of
state of Span et al. 2000), the ideal-gas law, and the invariants of the charge
rules.
"""
import numpy as np
import pytest
from CoolProp.CoolProp import PropsSI
from scipy.optimize import brentq

from pipeline.model import gas
from pipeline.model.kinematics import Geometry
from pipeline.model.parameters import EOS_CHOICES, sun2025

P = sun2025()
R = 8.3145  # kPa m^3 / (kmol K), MODEL.md section 1
T_C = (20.0, 70.0, 120.0)


def bb_by_hand(v, T):
    """Beattie-Bridgeman for N2 [Pa], v [m^3/kmol], T [K] (MODEL.md section 3)."""
    A0, B0, a, b, c = 136.2, 5.046e-2, 2.617e-2, -6.91e-3, 4.2e4
    eps = c / (v * T**3)
    A = A0 * (1 - a / v)
    B = B0 * (1 - b / v)
    return 1e3 * (R * T * (1 - eps) * (v + B) / v**2 - A / v**2)


def coolprop(v, T):
    """Reference-EOS pressure [Pa] straight from CoolProp (mol, not kmol)."""
    return np.array([PropsSI("P", "T", T, "Dmolar", 1e3 / vi, "Nitrogen") for vi in np.atleast_1d(v)])


def bb_static_molar_volume(T):
    """Molar volume [m^3/kmol] at which Beattie-Bridgeman gives P_ni at T [K]."""
    v_ideal = R * T / (145e5 / 1e3)
    return brentq(lambda v: bb_by_hand(v, T) - 145e5, 0.5 * v_ideal, 2 * v_ideal, xtol=1e-15)


def bb_pkg(v, T):
    return gas.pressure_bb(v, T, P.A0, P.B0, P.a, P.b, P.c, P.R)


# ---------------------------------------------------------------- the laws themselves

@pytest.mark.parametrize("T", [293.15, 343.15, 393.15])
def test_pressure_bb_matches_hand_formula(T):
    v = np.array([0.05, 0.066, 0.171, 1.0, 50.0])
    np.testing.assert_allclose(bb_pkg(v, T), bb_by_hand(v, T), rtol=1e-13)


def test_pressure_reference_matches_direct_coolprop_calls():
    v = np.array([0.06, 0.17, 0.5, 3.0])
    for T in (293.15, 393.15):
        np.testing.assert_allclose(gas.pressure_reference(v, T), coolprop(v, T), rtol=1e-12)


def test_pressure_ideal_polytropic():
    assert gas.pressure_ideal(0.5, 2.0, 1.0, 1.0) == pytest.approx(4.0, rel=1e-15)
    assert gas.pressure_ideal(0.5, 2.0, 1.0, 1.4) == pytest.approx(2.0 * 2.0**1.4, rel=1e-15)


@pytest.mark.parametrize("T_C0", T_C)
@pytest.mark.parametrize("law", ["bb", "reference"])
def test_real_gas_laws_tend_to_ideal_gas_at_low_density(law, T_C0):
    T = T_C0 + 273.15
    v_static = bb_static_molar_volume(T)
    # From 10x the static molar volume upward: closer in, at 20 degC, Z - 1 changes
    # sign (N2 is below its Boyle temperature) so |Z - 1| is not monotonic there.
    v = v_static * np.logspace(1, 3, 9)
    p = bb_pkg(v, T) if law == "bb" else gas.pressure_reference(v, T)
    deviation = np.abs(p / 1e3 * v / (R * T) - 1.0)
    assert deviation[-1] < 1e-3  # at 1000x the static molar volume
    assert np.all(np.diff(deviation) < 0), deviation


# ------------------------------------------------- Beattie-Bridgeman against CoolProp
#
# MODEL.md section 3 compares the two laws at the same molar volume and temperature.
# The states that reproduce its figures are those of ONE gas mass: the Beattie-
# Bridgeman charge of P_ni in V_ni at 20 degC (n = V_ni / v_s, v_s the BB molar
# volume at P_ni and 293.15 K), so
#   static:       v = v_s                                  (0.17103 m^3/kmol)
#   full jounce:  v = (V_ni - A_o dY(L_JA)) / n            (0.06601 m^3/kmol)
# with dY of the baseline geometry (L1 0.40, L3 0.23), and T = 20 or 120 degC.
# At 120 degC this is the `sealed` rule's state, not the default `recharged` one.
# The static figure of 0.24 % is the 120 degC one; at 20 degC BB is only 0.05 % low.

def _one_mass_molar_volumes(w):
    v_s = bb_static_molar_volume(293.15)
    n = 1230e-6 / v_s
    dY = float(Geometry(0.40, 0.23, P).state(w)["dY"])
    return v_s, (1230e-6 - 6.4e-3 * dY) / n


def _bb_low_percent(v, T):
    return 100.0 * (1.0 - bb_by_hand(v, T) / coolprop(v, T)[0])


def test_bb_vs_reference_at_static_20C():
    v_s, _ = _one_mass_molar_volumes(P.L_JA)
    low = _bb_low_percent(v_s, 293.15)
    assert 0.03 < low < 0.08, low  # measured 0.054 %


def test_bb_vs_reference_at_static_molar_volume_120C():
    v_s, _ = _one_mass_molar_volumes(P.L_JA)
    low = _bb_low_percent(v_s, 393.15)
    assert 0.1 < low < 0.4, low  # MODEL.md: 0.24 %; measured 0.234 %


@pytest.mark.parametrize("T_C0, expected_low", [(20.0, 6.7), (120.0, 8.2)])
def test_bb_vs_reference_at_full_jounce(T_C0, expected_low):
    _, v_fj = _one_mass_molar_volumes(P.L_JA)
    low = _bb_low_percent(v_fj, T_C0 + 273.15)
    assert low == pytest.approx(expected_low, abs=1.0)  # measured 6.66 % and 8.16 %


def test_bb_vs_reference_at_042_m_of_jounce_20C():
    _, v = _one_mass_molar_volumes(0.42)
    low = _bb_low_percent(v, 293.15)
    assert low == pytest.approx(20.0, abs=1.0)  # MODEL.md: 20 %; measured 19.2 %


def test_bb_vs_reference_at_full_jounce_recharged_at_120C():
    # With the default `recharged` rule the 120 degC charge holds less gas, full
    # jounce is at a larger molar volume, and BB is closer to the reference.
    v_s = bb_static_molar_volume(393.15)
    dY = float(Geometry(0.40, 0.23, P).state(P.L_JA)["dY"])
    v_fj = (1230e-6 - 6.4e-3 * dY) / (1230e-6 / v_s)
    low = _bb_low_percent(v_fj, 393.15)
    assert 2.0 < low < 3.2, low  # measured 2.62 %


# ---------------------------------------------------------------- reference table

@pytest.mark.parametrize("T_C0", [20.0, 120.0])
def test_reference_table_matches_direct_calls(T_C0):
    T = T_C0 + 273.15
    v_static = bb_static_molar_volume(T)
    table = gas.reference_table(T, v_static)
    lo, hi = gas.REFERENCE_TABLE_SPAN
    rng = np.random.default_rng(20250617)
    v = v_static * np.exp(rng.uniform(np.log(lo), np.log(hi), 200))
    np.testing.assert_allclose(table.pressure(v), coolprop(v, T), rtol=1e-5)


def test_reference_table_is_nan_outside_its_span():
    T = 293.15
    v_static = bb_static_molar_volume(T)
    table = gas.reference_table(T, v_static)
    lo, hi = gas.REFERENCE_TABLE_SPAN
    v = v_static * np.array([0.5 * lo, 0.99 * lo, 1.01 * hi, 10 * hi])
    assert np.all(np.isnan(table.pressure(v)))
    assert np.all(np.isfinite(table.pressure(v_static * np.array([1.01 * lo, 1.0, 0.99 * hi]))))


# ---------------------------------------------------------------- charge rules

@pytest.mark.parametrize("eos", EOS_CHOICES)
@pytest.mark.parametrize("charge", ["recharged", "relevelled"])
@pytest.mark.parametrize("T_C0", T_C)
def test_static_pressure_is_p_ni_when_recharged_or_relevelled(eos, charge, T_C0):
    ch = gas.gas_charge(eos, charge, T_C0, P)
    assert ch.P0 == pytest.approx(145e5, rel=1e-9)
    assert float(gas.pressure(ch.V_static, ch, P)) == pytest.approx(145e5, rel=1e-9)
    assert ch.T == pytest.approx(T_C0 + 273.15, rel=1e-15)


@pytest.mark.parametrize("eos", EOS_CHOICES)
def test_recharged_keeps_v_ni_and_relevelled_grows_with_temperature(eos):
    assert gas.gas_charge(eos, "recharged", 120.0, P).V_static == pytest.approx(1230e-6, rel=1e-15)
    V20 = gas.gas_charge(eos, "relevelled", 20.0, P).V_static
    V120 = gas.gas_charge(eos, "relevelled", 120.0, P).V_static
    assert V20 == pytest.approx(1230e-6, rel=1e-9)  # charged at T_charge = 20 degC
    assert V120 > 1.2 * V20  # 393/293 = 1.34 for the ideal gas


def test_ideal_charges_by_hand():
    # Ideal gas: n = P_ni V_ni / (R T_charge); relevelled V = V_ni T / T_charge;
    # sealed P = P_ni T / T_charge.
    T0, T1 = 293.15, 393.15
    n = 145e5 / 1e3 * 1230e-6 / (R * T0)
    ch = gas.gas_charge("ideal_isothermal", "recharged", 20.0, P)
    assert ch.n_kmol == pytest.approx(n, rel=1e-12)
    ch = gas.gas_charge("ideal_isothermal", "relevelled", 120.0, P)
    assert ch.V_static == pytest.approx(1230e-6 * T1 / T0, rel=1e-12)
    ch = gas.gas_charge("ideal_adiabatic", "sealed", 120.0, P)
    assert ch.P0 == pytest.approx(145e5 * T1 / T0, rel=1e-12)


@pytest.mark.parametrize("eos", EOS_CHOICES)
def test_sealed_at_120C_is_above_p_ni(eos):
    ch = gas.gas_charge(eos, "sealed", 120.0, P)
    assert ch.V_static == pytest.approx(1230e-6, rel=1e-15)
    assert ch.P0 > 1.2 * 145e5


def test_sealed_bb_pressure_by_hand():
    v_s = bb_static_molar_volume(293.15)
    ch = gas.gas_charge("bb", "sealed", 120.0, P)
    assert ch.P0 == pytest.approx(bb_by_hand(v_s, 393.15), rel=1e-10)


# ---------------------------------------------------------------- molar volume

@pytest.mark.parametrize("p_Pa", [1e5, 145e5, 5e7])
@pytest.mark.parametrize("T", [293.15, 393.15])
def test_molar_volume_inverts_pressure_bb(p_Pa, T):
    v = gas.molar_volume(p_Pa, T, "bb", P)
    assert bb_by_hand(v, T) == pytest.approx(p_Pa, rel=1e-10)
    # the root taken is the gas one, near the ideal gas
    assert 0.5 < v / (R * T / (p_Pa / 1e3)) < 2.0


@pytest.mark.parametrize("p_Pa", [1e5, 145e5, 5e7])
def test_molar_volume_reference_and_ideal(p_Pa):
    T = 343.15
    v = gas.molar_volume(p_Pa, T, "reference", P)
    assert coolprop(v, T)[0] == pytest.approx(p_Pa, rel=1e-8)
    for eos in ("ideal_isothermal", "ideal_adiabatic"):
        assert gas.molar_volume(p_Pa, T, eos, P) == pytest.approx(R * T / (p_Pa / 1e3), rel=1e-14)


# ---------------------------------------------------------------- pressure(V)

def test_pressure_of_bb_charge_by_hand():
    ch = gas.gas_charge("bb", "recharged", 70.0, P)
    v_s = bb_static_molar_volume(343.15)
    V = 1230e-6 * np.array([0.4, 0.8, 1.0, 1.3])
    np.testing.assert_allclose(gas.pressure(V, ch, P), bb_by_hand(V / (1230e-6 / v_s), 343.15),
                               rtol=1e-9)


def test_pressure_of_ideal_charges_by_hand():
    V = 1230e-6 * np.array([0.5, 1.0, 2.0])
    iso = gas.gas_charge("ideal_isothermal", "recharged", 20.0, P)
    adi = gas.gas_charge("ideal_adiabatic", "recharged", 20.0, P)
    np.testing.assert_allclose(gas.pressure(V, iso, P), 145e5 * 1230e-6 / V, rtol=1e-12)
    np.testing.assert_allclose(gas.pressure(V, adi, P), 145e5 * (1230e-6 / V) ** 1.4, rtol=1e-12)


@pytest.mark.parametrize("eos", EOS_CHOICES)
def test_pressure_is_nan_for_non_positive_volume(eos):
    ch = gas.gas_charge(eos, "recharged", 20.0, P)
    out = gas.pressure(np.array([0.0, -1e-6, -1.0, 1230e-6]), ch, P)
    assert np.all(np.isnan(out[:3]))
    assert out[3] == pytest.approx(145e5, rel=1e-9)
    assert np.isnan(gas.pressure(0.0, ch, P))
    assert np.isnan(gas.pressure(-1e-6, ch, P))


# ---------------------------------------------------------------- errors

def test_unknown_eos_raises_naming_it():
    with pytest.raises(ValueError, match="vdw"):
        gas.gas_charge("vdw", "recharged", 20.0, P)
    with pytest.raises(ValueError, match="vdw"):
        gas.molar_volume(145e5, 293.15, "vdw", P)


def test_unknown_charge_raises_naming_it():
    with pytest.raises(ValueError, match="hot"):
        gas.gas_charge("bb", "hot", 20.0, P)


def test_temperature_outside_the_models_range_raises():
    with pytest.raises(ValueError, match="outside the model.s range -50 to 300 degC"):
        gas.gas_charge("bb", "recharged", -300.0, P)


def test_bb_second_virial_limit():
    # At low density Z - 1 -> B2 / v with B2 = B0 - A0/(R T) - c/T^3, from the
    # constants of MODEL.md section 1 alone (negative below N2's Boyle temperature).
    v = 1e4
    for T in (293.15, 393.15):
        B2 = 5.046e-2 - 136.2 / (R * T) - 4.2e4 / T**3
        Z = bb_pkg(v, T) / 1e3 * v / (R * T)
        assert (Z - 1) * v == pytest.approx(B2, rel=1e-3)


# ---------------------------------------------------------------- the compiled ride kernel's gas law

def _by_hand(eos, V, charge):
    """Pressure [Pa] of each law at gas volume V [m^3], from this file's independent references."""
    if eos == "bb":
        return bb_by_hand(V / charge.n_kmol, charge.T)
    if eos == "ideal_isothermal":
        return charge.P0 * charge.V0 / V
    if eos == "ideal_adiabatic":
        return charge.P0 * (charge.V0 / V) ** P.gamma
    return coolprop(V / charge.n_kmol, charge.T)[0]


@pytest.mark.parametrize("T_C0", [20.0, 120.0])
def test_each_eos_name_reaches_its_law_in_the_ride_kernel(T_C0):
    """The kernel picks the law by the name's code (gas.EOS_CODE), whatever the order of EOS_CHOICES."""
    from pipeline.model import ride

    w = 0.25  # jounce [m], deep enough that the four laws differ by more than a percent
    design = (0.4, 0.23, 3e-3, 5e-3, 3)
    dY = Geometry(np.array([0.4]), np.array([0.23]), P).state(w)["dY"][0]
    kernel, hand = {}, {}
    for eos in EOS_CHOICES:
        cases = ride.build_cases(*design, T_C0, 2.0, 0.05, P, eos=eos)
        f = ride.isu_forces(0.0, -w, 0.0, cases.P[0], cases.tables)  # at t = 0 the road is at q = 0: w = -x_s
        assert f[7] == ride.OK and f[2] == pytest.approx(w, abs=1e-15)
        charge = gas.gas_charge(eos, P.charge, T_C0, P)
        kernel[eos] = f[3] / P.A_o  # F_k = P A_o (Eq. 29)
        hand[eos] = _by_hand(eos, charge.V_static - P.A_o * dY, charge)
    for eos in EOS_CHOICES:
        assert kernel[eos] == pytest.approx(hand[eos], rel=1e-9 if eos != "reference" else 1e-5), eos
        others = [e for e in EOS_CHOICES if e != eos]
        assert all(abs(hand[e] / kernel[eos] - 1) > 1e-3 for e in others), (eos, kernel, hand)
