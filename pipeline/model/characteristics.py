"""Static characteristics of one design against wheel travel (paper Figs. 7, 8, 11)
and its damper law (Fig. 10), as plain arrays.
"""
from __future__ import annotations

import numpy as np

from .damper import damper_coefficients, damper_force
from .gas import gas_charge, pressure
from .kinematics import Geometry
from .linkage import side_force, wheel_force
from .parameters import EOS_CHOICES, ISUParameters


def static_curves(design, temperature_C, params: ISUParameters, w=None, n_points=200, eos="bb"):
    """Static (zero-velocity) characteristics at wheel travels ``w``.

    Parameters
    ----------
    design : dict
        L1, L3, Dz, Dd [m], n [-].
    temperature_C : float
        Gas temperature [degC].
    w : array_like, optional
        Wheel travels from static [m]; default ``n_points`` over [L_RE, L_JA].
    eos : str
        Equation of state of the wheel and side forces.

    Returns
    -------
    dict
        ``w``, ``piston_travel`` [m], ``rod_angle`` [rad], ``motion_ratio`` [-],
        ``gas_pressure`` (a dict over all four equations of state) [Pa],
        ``wheel_force`` and ``side_force`` [N] (static, ``eos``), ``reach``
        (bool per point). Values are NaN where the linkage is out of reach or
        the gas volume is not positive.
    """
    if w is None:
        w = np.linspace(params.L_RE, params.L_JA, n_points)
    w = np.asarray(w, dtype=float)
    geom = Geometry(np.array([design["L1"]]), np.array([design["L3"]]), params)
    k = geom.state(w)
    gp = {}
    for name in EOS_CHOICES:
        charge = gas_charge(name, params.charge, temperature_C, params)
        V = charge.V_static - params.A_o * k["dY"]  # Eq. 23, dZ = (A_o / A_g) dY
        with np.errstate(invalid="ignore"):
            gp[name] = pressure(V, charge, params)
    F_k = gp[eos] * params.A_o  # Eq. 29
    return {
        "w": w,
        "piston_travel": k["dY"],
        "rod_angle": k["theta3"],
        "motion_ratio": k["G"],
        "gas_pressure": gp,
        "wheel_force": wheel_force(F_k, k["G"], k["theta3"], params.mu),
        "side_force": side_force(F_k, k["theta3"], params.mu),
        "reach": k["reach"] & np.isfinite(F_k),
    }


def damper_curve(design, velocity, params: ISUParameters):
    """Damping force at the piston [N] for piston velocities [m/s] (Eq. 31)."""
    c_comp, c_reb = damper_coefficients(design["Dz"], design["Dd"], design["n"], params)
    return damper_force(np.asarray(velocity, dtype=float), c_comp, c_reb)
