"""Forces on the linkage: side force, rod force, wheel forces (Eqs. 19-21, 30, 33),
and the travel stops (MODEL.md section 6).

The axial piston force is ``F_P = F_k + F_c`` (gas spring plus damper). With
friction coefficient mu on the cylinder wall (Eqs. 19-21)::

    F_cs = (F_P - mu F_cs) tan(theta3)   ->  F_cs = F_P tan(theta3) / (1 + mu tan(theta3))
    F_con = (F_P - mu F_cs) / cos(theta3)

and the wheel force by the moment balance of the crank (Eqs. 30, 33) is
``F_con L2 sin(theta2 - theta3) / (L1 cos theta_w) = (F_P - mu F_cs) G``, which
is ``F_P G`` for the paper's mu = 0.
"""
from __future__ import annotations

import numpy as np
from numba.extending import register_jitable


@register_jitable
def side_force(F_P, theta3, mu):
    """Signed side force of the piston on the cylinder wall F_cs [N] (Eqs. 19-20)."""
    return side_force_tan3(F_P, np.tan(theta3), mu)


@register_jitable
def side_force_tan3(F_P, tan3, mu):
    """:func:`side_force` for a rod angle given by tan(theta3) [-] (Eqs. 19-20)."""
    return F_P * tan3 / (1.0 + mu * tan3)


@register_jitable
def rod_force(F_P, theta3, mu):
    """Connecting-rod force F_con [N] (Eq. 21)."""
    t = np.tan(theta3)
    return (F_P - mu * F_P * t / (1.0 + mu * t)) / np.cos(theta3)


@register_jitable
def wheel_force(F, G, theta3, mu):
    """Vertical wheel force [N] of an axial piston force F [N] (Eqs. 30, 33)."""
    return wheel_force_tan3(F, G, np.tan(theta3), mu)


@register_jitable
def wheel_force_tan3(F, G, tan3, mu):
    """:func:`wheel_force` for a rod angle given by tan(theta3) [-] (Eqs. 30, 33)."""
    return F * G / (1.0 + mu * tan3)


@register_jitable
def stop_ramp(u):
    """Cubic step ``S(u) = u^2 (3 - 2u)`` on 0 <= u <= 1, 0 below and 1 above (MODEL.md section 6)."""
    u = np.minimum(np.maximum(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


@register_jitable
def stop_force(w, wd, L_JA, L_RE, k_stop, c_stop, d_stop):
    """Force of the travel stops on the wheel [N] (MODEL.md section 6), scalars or arrays.

    Elastic with a damping ramp (the IMPACT contact function): with the
    penetration ``d = w - L_JA`` beyond full jounce, ``max(k_stop d + c_stop
    S(d / d_stop) w', 0)`` (pushes down the travel, never pulls); with ``d =
    L_RE - w`` beyond full rebound, ``min(-k_stop d + c_stop S(d / d_stop) w', 0)``
    (holds the wheel to the arm); zero between. The damping grows from zero at
    contact to ``c_stop`` at ``d_stop``, so the force has no jump at contact;
    ``c_stop = 0`` is the lossless elastic stop.

    Parameters
    ----------
    w, wd : float or ndarray
        Wheel travel from static [m] (jounce positive) and its rate [m/s].
    L_JA, L_RE : float
        Travel to full jounce (> 0) and full rebound (< 0) [m].
    k_stop, c_stop, d_stop : float
        Stop stiffness [N/m], full damping [N s/m] and the penetration at
        which the damping is full [m].
    """
    dj = np.maximum(w - L_JA, 0.0)
    dr = np.maximum(L_RE - w, 0.0)
    inv_d = 1.0 / d_stop
    jounce = np.maximum(k_stop * dj + c_stop * stop_ramp(dj * inv_d) * wd, 0.0)
    rebound = np.minimum(-k_stop * dr + c_stop * stop_ramp(dr * inv_d) * wd, 0.0)
    return jounce + rebound


#: Pieces of the stop law (:func:`stop_regime`): between the stops, on a damping ramp, past it, clamped to zero.
STOP_FREE, STOP_RAMP, STOP_FULL, STOP_CLAMPED = 0, 1, 2, 3


@register_jitable
def stop_regime(w, F_stop, L_JA, L_RE, d_stop):
    """Which piece of the stop law (:data:`STOP_FREE` ...) the travel w [m] with stop force F_stop [N] is on.

    The law is smooth within a piece; its derivative jumps at contact and at
    the clamp, its second derivative at the end of the ramp.
    """
    d = max(w - L_JA, L_RE - w)
    if d <= 0.0:
        return STOP_FREE
    if F_stop == 0.0:
        return STOP_CLAMPED
    return STOP_RAMP if d < d_stop else STOP_FULL


@register_jitable
def stop_penetration(w, L_JA, L_RE):
    """How far the wheel is past either stop [m] (zero inside the travel)."""
    return np.maximum(np.maximum(w - L_JA, L_RE - w), 0.0)
