"""Orifice / check-valve damper (paper Eqs. 31-34).

Thin-wall orifice law (Eq. 31, MODEL.md section 4)::

    F_c = rho A_o^3 dY_dot^2 sign(dY_dot) / (2 [n Cz A_z + Cd A_d (0.5 + 0.5 sign(dY_dot))]^2)

With the default ``check_valve="compression"`` the valve opens in compression
(dY_dot > 0), so rebound, through the orifices alone, is the stiffer stroke.
``check_valve="rebound"`` flips the convention (the reading of the paper's
prose about Fig. 10).
"""
from __future__ import annotations

import numpy as np
from numba.extending import register_jitable


def orifice_area(D):
    """Area pi D^2 / 4 of an orifice of diameter D [m] -> [m^2]."""
    return np.pi * np.asarray(D, dtype=float) ** 2 / 4.0


def damper_coefficients(Dz, Dd, n, params):
    """Quadratic damping coefficients [N s^2/m^2] in compression and rebound.

    Returns ``(c_comp, c_reb)`` such that ``F_c = c dY_dot |dY_dot|`` with
    ``c = c_comp`` for dY_dot > 0 and ``c_reb`` for dY_dot < 0 (Eq. 31).
    """
    A_z, A_d = orifice_area(Dz), orifice_area(Dd)  # Eqs. 32-33
    orifices = np.asarray(n, dtype=float) * params.Cz * A_z
    open_path = orifices + params.Cd * A_d
    k = params.rho * params.A_o ** 3 / 2.0
    if params.check_valve == "compression":
        return k / open_path ** 2, k / orifices ** 2
    return k / orifices ** 2, k / open_path ** 2


@register_jitable
def damper_force(dY_dot, c_comp, c_reb):
    """Damping force at the piston [N] for piston velocity dY_dot [m/s] (Eq. 31).

    Positive in compression; the force has the sign of the velocity.
    """
    return orifice_force(dY_dot, np.where(dY_dot > 0.0, c_comp, c_reb))


@register_jitable
def damper_force_scalar(dY_dot, c_comp, c_reb):
    """:func:`damper_force` of one scalar velocity, for compiled code.

    The compiled ride kernel calls this form: in numba, ``np.where`` on
    scalars makes the whole kernel about 2x slower (benchmarks/simulate.py).
    """
    return orifice_force(dY_dot, c_comp if dY_dot > 0.0 else c_reb)


@register_jitable
def orifice_force(dY_dot, c):
    """F_c = c dY_dot |dY_dot| [N] with the stroke's coefficient c [N s^2/m^2] (Eq. 31)."""
    return c * dY_dot * np.abs(dY_dot)
