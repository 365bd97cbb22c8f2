"""Nitrogen gas spring: equations of state and charge rules (Eqs. 22-29).

Equations of state (MODEL.md section 3):

- ``bb``: Beattie-Bridgeman (Eqs. 22, 24-26), the paper's real-gas law;
- ``ideal_isothermal``: P = P0 V0 / V;
- ``ideal_adiabatic``: P = P0 (V0 / V)^gamma;
- ``reference``: the reference equation of state of nitrogen (Span et al.
  2000) as CoolProp implements it; the ride model reads it from a table in
  log molar volume built once per temperature (:class:`ReferenceTable`).

The gas is isothermal at the ambient temperature T0. How much gas the unit
holds at T0 is the charge rule: ``recharged``, ``relevelled`` or ``sealed``.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numba.extending import register_jitable
from scipy.optimize import brentq

from .parameters import CHARGE_CHOICES, EOS_CHOICES, KELVIN_OFFSET, temperature_problem

KPA = 1e3  # Pa per kPa: the Beattie-Bridgeman constants are in kPa units.
MOL_PER_KMOL = 1e3  # CoolProp works in mol, the paper in kmol.

# Integer codes of the equations of state inside the compiled ride model
# (the kernel branches on these names, so the order of EOS_CHOICES is free).
EOS_BB = 0
EOS_IDEAL_ISOTHERMAL = 1
EOS_IDEAL_ADIABATIC = 2
EOS_REFERENCE = 3

#: Code of each equation of state, by name (the kernel's ``C_EOS`` column).
EOS_CODE = {"bb": EOS_BB, "ideal_isothermal": EOS_IDEAL_ISOTHERMAL, "ideal_adiabatic": EOS_IDEAL_ADIABATIC,
            "reference": EOS_REFERENCE}
if set(EOS_CODE) != set(EOS_CHOICES) or len(set(EOS_CODE.values())) != len(EOS_CODE):
    raise ImportError(f"gas.EOS_CODE {sorted(EOS_CODE)} must give each of EOS_CHOICES {sorted(EOS_CHOICES)} "
                      "its own code")

# The reference table spans these multiples of the static molar volume;
# a state outside it is reported as a failed design, never extrapolated.
REFERENCE_TABLE_SPAN = (0.15, 6.0)
REFERENCE_TABLE_POINTS = 4000
COOLPROP_FLUID = "Nitrogen"


@register_jitable
def pressure_bb(v, T, A0, B0, a, b, c, R):
    """Beattie-Bridgeman pressure [Pa] (Eqs. 22, 24-26).

    Parameters
    ----------
    v : float or ndarray
        Molar volume [m^3/kmol].
    T : float or ndarray
        Temperature [K].
    A0, B0, a, b, c, R : float
        Constants in kPa, m^3/kmol, K units.
    """
    iv = 1.0 / v  # one division: the compiled ride kernel calls this at every RK4 stage
    eps = c * iv / (T * T * T)  # Eq. 24
    A = A0 * (1.0 - a * iv)  # Eq. 25
    B = B0 * (1.0 - b * iv)  # Eq. 26
    return KPA * (R * T * (1.0 - eps) * (v + B) - A) * iv * iv  # Eq. 22


@register_jitable
def pressure_ideal(V, P0, V0, exponent):
    """Ideal-gas polytropic pressure P0 (V0/V)^exponent [Pa] (paper Fig. 7)."""
    return P0 * (V0 / V) ** exponent


@register_jitable
def table_pressure(v, ln_v0, d_ln_v, ln_p, npts):
    """Pressure [Pa] at molar volume v [m^3/kmol] from a tabulated ln P (scalar, compiled code).

    ``ln P`` is linear in ``ln v`` between the npts points ``ln_v0 + j d_ln_v``
    of a :class:`ReferenceTable` (the first npts entries of ``ln_p``); NaN
    outside the table.
    """
    u = (np.log(v) - ln_v0) / d_ln_v  # position in table steps
    n = int(npts)
    if u < 0.0 or u > n - 1.0:
        return np.nan
    j = min(int(u), n - 2)
    fr = u - j
    return np.exp(ln_p[j] * (1.0 - fr) + ln_p[j + 1] * fr)


def pressure_reference(v, T):
    """Reference-EOS pressure of nitrogen [Pa] at molar volume v [m^3/kmol], T [K].

    Raises ``ValueError`` where CoolProp returns a non-finite value (its
    vectorized call does so silently outside the equation's range).
    """
    from CoolProp.CoolProp import PropsSI

    v = np.asarray(v, dtype=float)
    T = np.broadcast_to(np.asarray(T, dtype=float), v.shape)
    p = np.asarray(PropsSI("P", "T", T.ravel(), "Dmolar", (MOL_PER_KMOL / v).ravel(), COOLPROP_FLUID))
    p = p.reshape(v.shape)
    if not np.all(np.isfinite(p)):
        raise ValueError("reference equation of state: state outside CoolProp's range "
                         f"(v in [{v.min():.4g}, {v.max():.4g}] m^3/kmol, T={T.min():.2f}..{T.max():.2f} K)")
    return p


def molar_volume(P, T, eos, params):
    """Molar volume [m^3/kmol] at pressure P [Pa] and temperature T [K].

    For ``bb`` the root of P_bb(v, T) = P nearest the ideal gas; for the
    ideal laws R T / P; for ``reference`` CoolProp's density.
    """
    v_ideal = params.R * T / (P / KPA)
    if eos in ("ideal_isothermal", "ideal_adiabatic"):
        return v_ideal
    if eos == "bb":
        f = lambda v: pressure_bb(v, T, params.A0, params.B0, params.a, params.b, params.c, params.R) - P
        return brentq(f, 0.3 * v_ideal, 3.0 * v_ideal, xtol=1e-14, rtol=1e-14)
    if eos == "reference":
        from CoolProp.CoolProp import PropsSI

        return MOL_PER_KMOL / PropsSI("Dmolar", "T", T, "P", P, COOLPROP_FLUID)
    raise ValueError(f"eos={eos!r}: allowed {', '.join(EOS_CHOICES)}")


@dataclass(frozen=True)
class GasCharge:
    """The gas of one unit at one operating temperature.

    Attributes
    ----------
    eos : str
        Equation of state.
    T : float
        Gas temperature [K] (isothermal at the ambient T0).
    V_static : float
        Gas volume at the static position w = 0 [m^3].
    n_kmol : float
        Amount of gas [kmol] (m_gas / M).
    P0, V0 : float
        Static pressure [Pa] and volume [m^3] of the charge (the reference
        state of the ideal laws).
    """

    eos: str
    T: float
    V_static: float
    n_kmol: float
    P0: float
    V0: float

    def molar_volume(self, V):
        """Eq. 23: v = M V / m_gas = V / n [m^3/kmol]."""
        return np.asarray(V, dtype=float) / self.n_kmol


def gas_charge(eos, charge, T0_C, params):
    """Static state of the gas at ambient temperature ``T0_C`` [degC].

    ``recharged``: P_ni in V_ni at T0. ``relevelled``: the gas charged to P_ni in
    V_ni at T_charge; at T0 the static volume becomes the one at which that
    mass has P_ni. ``sealed``: that mass in V_ni, whatever its pressure.
    """
    if eos not in EOS_CHOICES:
        raise ValueError(f"eos={eos!r}: allowed {', '.join(EOS_CHOICES)}")
    if charge not in CHARGE_CHOICES:
        raise ValueError(f"charge={charge!r}: allowed {', '.join(CHARGE_CHOICES)}")
    why = temperature_problem(T0_C)
    if why:
        raise ValueError(f"temperature {T0_C} degC: {why}")
    T = T0_C + KELVIN_OFFSET
    T_c = params.T_charge_C + KELVIN_OFFSET
    T_fill = T if charge == "recharged" else T_c
    n_kmol = params.V_ni / molar_volume(params.P_ni, T_fill, eos, params)
    if charge == "relevelled":
        V_static = n_kmol * molar_volume(params.P_ni, T, eos, params)
    else:
        V_static = params.V_ni
    P0 = pressure_of_charge(V_static, T, n_kmol, eos, params)
    return GasCharge(eos=eos, T=T, V_static=V_static, n_kmol=n_kmol, P0=float(P0), V0=V_static)


def pressure_of_charge(V, T, n_kmol, eos, params):
    """Pressure [Pa] of n_kmol of gas in volume V [m^3] at T [K] (for charging)."""
    v = np.asarray(V, dtype=float) / n_kmol
    if eos == "bb":
        return pressure_bb(v, T, params.A0, params.B0, params.a, params.b, params.c, params.R)
    if eos == "reference":
        return pressure_reference(v, T)
    return KPA * params.R * T / v


def pressure(V, charge, params):
    """Gas pressure [Pa] at gas volume V [m^3] for a :class:`GasCharge`.

    Volumes at or below zero give NaN: the caller reports that design as failed.
    """
    V = np.asarray(V, dtype=float)
    out = np.full(V.shape, np.nan)
    ok = V > 0
    Vk = np.where(ok, V, 1.0)
    if charge.eos == "ideal_isothermal":
        p = pressure_ideal(Vk, charge.P0, charge.V0, 1.0)
    elif charge.eos == "ideal_adiabatic":
        p = pressure_ideal(Vk, charge.P0, charge.V0, params.gamma)
    else:
        p = pressure_of_charge(Vk, charge.T, charge.n_kmol, charge.eos, params)
    out[ok] = np.asarray(p)[ok] if np.ndim(p) else p
    return out


@dataclass(frozen=True)
class ReferenceTable:
    """Reference-EOS pressure tabulated in log molar volume at one temperature.

    ``ln P`` is linear-interpolated in ``ln v`` on :data:`REFERENCE_TABLE_POINTS`
    points spanning :data:`REFERENCE_TABLE_SPAN` times the static molar volume;
    ``tests/unit/test_gas.py`` checks it against direct CoolProp calls.
    """

    T: float
    ln_v: np.ndarray
    ln_p: np.ndarray

    def pressure(self, v):
        """Pressure [Pa] at molar volume v [m^3/kmol] (NaN outside the table)."""
        lv = np.log(np.asarray(v, dtype=float))
        p = np.exp(np.interp(lv, self.ln_v, self.ln_p))
        return np.where((lv >= self.ln_v[0]) & (lv <= self.ln_v[-1]), p, np.nan)


@lru_cache(maxsize=64)
def reference_table(T, v_static):
    """Build (and cache) the :class:`ReferenceTable` for temperature T [K]."""
    lo, hi = REFERENCE_TABLE_SPAN
    ln_v = np.linspace(np.log(lo * v_static), np.log(hi * v_static), REFERENCE_TABLE_POINTS)
    ln_p = np.log(pressure_reference(np.exp(ln_v), T))
    return ReferenceTable(T=T, ln_v=ln_v, ln_p=ln_p)
