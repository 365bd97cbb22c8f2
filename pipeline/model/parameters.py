"""Parameter set of the ISU model.

The baseline is Table A1 of Sun, Chang, Kim, Appl. Sci. 2025, 15, 6789 (the
paper's Appendix A), as restored in ``MODEL.md`` section 1. Every field is in SI
units (m, N, Pa, kg, s, K) unless its name says otherwise (``_C`` for degC);
the Beattie-Bridgeman constants keep the textbook units the paper uses
(P [kPa], molar volume [m^3/kmol], T [K]).

The design variables (L1, L3, Dz, Dd, n) are not part of this set: they are
passed as arrays so that one call evaluates a batch of designs.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

#: Names of the five design variables, in the order of a design array.
DESIGN_VARIABLES = ("L1", "L3", "Dz", "Dd", "n")

#: The design variables that take integer values (sampled in equal strata, rounded by the optimiser).
INTEGER_VARIABLES = ("n",)

#: The paper's baseline design (Table A1): L1 [m], L3 [m], Dz [m], Dd [m], n [-].
BASELINE_DESIGN = {"L1": 0.40, "L3": 0.23, "Dz": 3e-3, "Dd": 5e-3, "n": 3}

#: The paper's optimum (Table 1, "by HMA").
PAPER_OPTIMUM_DESIGN = {"L1": 0.5282, "L3": 0.3498, "Dz": 0.005794, "Dd": 0.01196, "n": 2}

#: Equations of state of the gas spring (MODEL.md section 3).
EOS_CHOICES = ("bb", "ideal_isothermal", "ideal_adiabatic", "reference")

#: Rules for how much gas the unit holds at the operating temperature.
CHARGE_CHOICES = ("recharged", "relevelled", "sealed")

#: Which stroke opens the check valve (MODEL.md section 4).
CHECK_VALVE_CHOICES = ("compression", "rebound")

KELVIN_OFFSET = 273.15  # 0 degC in K.

#: Gas temperatures the model accepts [degC]. Below about -170 degC the Beattie-Bridgeman law has no
#: root at the charge pressure (145 bar) near the ideal gas, and from -50 degC down its pressure at a
#: third of the static volume reads a third or more below nitrogen's reference equation of state
#: (-34 % at -50, -80 % at -100 degC; -10 % at 20 degC); the static states agree within 1 % from -80 to
#: 1000 degC. Above 300 degC the oil (its density and discharge coefficients are fixed) is past any
#: hydraulic oil's range. One range for every equation of state, so a study can switch them freely.
TEMPERATURE_RANGE_C = (-50.0, 300.0)


def temperature_problem(T_C) -> str | None:
    """Why ``T_C`` [degC] is outside :data:`TEMPERATURE_RANGE_C` (None when it is inside)."""
    lo, hi = TEMPERATURE_RANGE_C
    if isinstance(T_C, (int, float)) and math.isfinite(T_C) and lo <= T_C <= hi:
        return None
    return (f"outside the model's range {lo:g} to {hi:g} degC (where its Beattie-Bridgeman nitrogen and its "
            "oil's fixed properties hold)")


@dataclass(frozen=True)
class ISUParameters:
    """Fixed parameters of the ISU and its 1-DOF ride model (Table A1).

    Attributes
    ----------
    V_ni : float
        Gas volume at the static position [m^3].
    P_ni : float
        Gas pressure at the static position, at the charge temperature [Pa].
    T_charge_C : float
        Charge temperature of the ``relevelled`` and ``sealed`` rules [degC].
    L_JA : float
        Wheel travel from static to full jounce [m] (positive).
    L_RE : float
        Wheel travel from static to full rebound [m] (negative).
    A_o, A_g : float
        Oil (main) and gas (floating) piston areas [m^2].
    x_static : float
        Wheel height below the arm pivot at static [m] (negative).
    g : float
        Gravity [m/s^2].
    N : float
        Static vertical wheel load [N]; the sprung mass is ``N / g``.
    mu : float
        Piston/cylinder friction coefficient [-].
    A0, B0, a, b, c : float
        Beattie-Bridgeman constants of N2 (kPa, m^3/kmol, K units).
    R : float
        Universal gas constant [kPa m^3/(kmol K)] = [J/(mol K)].
    M : float
        Molar mass of N2 [kg/kmol].
    gamma : float
        Heat-capacity ratio of the ideal adiabatic comparison law [-].
    rho : float
        Oil density [kg/m^3].
    Cz, Cd : float
        Discharge coefficients of the damping orifices / check valve [-].
    k_stop : float
        Stiffness of the travel stops, acting at the wheel [N/m] (MODEL.md section 6).
    c_stop : float
        Damping of the travel stops once the damping ramp is full [N s/m];
        0 is the lossless stop of MODEL.md revision 3.
    d_stop : float
        Penetration over which the stops' damping ramps up from zero [m].
    charge : str
        Charge rule, one of :data:`CHARGE_CHOICES`.
    check_valve : str
        Stroke in which the check valve opens, one of :data:`CHECK_VALVE_CHOICES`.
    """

    V_ni: float = 1230e-6
    P_ni: float = 145e5
    T_charge_C: float = 20.0
    L_JA: float = 0.3630
    L_RE: float = -0.1200
    A_o: float = 6.4e-3
    A_g: float = 6.4e-3
    x_static: float = -0.163
    g: float = 9.8
    N: float = 2.94e4
    mu: float = 0.0
    A0: float = 136.2
    B0: float = 5.046e-2
    a: float = 2.617e-2
    b: float = -6.91e-3
    c: float = 4.2e4
    R: float = 8.3145
    M: float = 28.013
    gamma: float = 1.4
    rho: float = 850.0
    Cz: float = 0.7
    Cd: float = 0.6
    k_stop: float = 1e7
    c_stop: float = 7.5e4  # damping ratio ~0.22 of the sprung mass on the stop (MODEL.md section 6)
    d_stop: float = 1e-3
    charge: str = "recharged"
    check_valve: str = "compression"

    def __post_init__(self):
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.type == "float" and not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"parameter {f.name}={value!r}: must be a finite number")
        positive = ("V_ni", "P_ni", "L_JA", "A_o", "A_g", "g", "N", "R", "M",
                    "gamma", "rho", "Cz", "Cd", "k_stop", "d_stop")
        for name in positive:
            value = getattr(self, name)
            if not value > 0:
                raise ValueError(f"parameter {name}={value!r}: must be > 0")
        if not self.L_RE < 0:
            raise ValueError(f"parameter L_RE={self.L_RE!r}: must be < 0 (rebound is negative travel)")
        if not self.x_static < 0:
            raise ValueError(f"parameter x_static={self.x_static!r}: must be < 0 (wheel below the pivot)")
        for name in ("mu", "c_stop"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"parameter {name}={getattr(self, name)!r}: must be >= 0")
        why = temperature_problem(self.T_charge_C)
        if why:
            raise ValueError(f"parameter T_charge_C={self.T_charge_C!r}: {why}")
        if self.charge not in CHARGE_CHOICES:
            raise ValueError(f"parameter charge={self.charge!r}: allowed {', '.join(CHARGE_CHOICES)}")
        if self.check_valve not in CHECK_VALVE_CHOICES:
            raise ValueError(f"parameter check_valve={self.check_valve!r}: allowed {', '.join(CHECK_VALVE_CHOICES)}")

    @property
    def sprung_mass(self) -> float:
        """Sprung mass m_s = N / g [kg]."""
        return self.N / self.g

    def replace(self, **changes) -> "ISUParameters":
        """Copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))


def sun2025() -> ISUParameters:
    """The baseline parameter set of Table A1 (Sun, Chang, Kim 2025)."""
    return ISUParameters()
