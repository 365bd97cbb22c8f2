"""Crank-rod-piston kinematics of the in-arm unit (paper Eqs. 1-18).

Functions are pure and take and return floats or numpy arrays (and are
``register_jitable``, so compiled code may call them). The compiled ride kernel
(:func:`pipeline.model.ride.forces.isu_forces`) calls :func:`crank_slider`, the
same equations in an algebraically equivalent form without inverse
trigonometry, for speed; the tests hold it to these functions directly and
through the ``solve_ivp`` reference model (:mod:`pipeline.model.ride_scipy`),
which is built from them.

Conventions (MODEL.md section 2): ``w`` is the wheel travel from static [m],
jounce positive; ``x = w + x_static`` the wheel height relative to the arm
pivot [m]. Angles in radians.
"""
from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

# Relative margin of |x| / L1 below 1: the arm at the vertical (G infinite) is out of reach.
REACH_MARGIN = 1e-9


@register_jitable
def static_arm_angle(L1, x_static):
    """theta_ST: arm angle below the horizontal at static [rad]."""
    return np.arcsin(-x_static / L1)


@register_jitable
def jounce_rotation(L1, x_static, L_JA):
    """theta_FJ: arm rotation from static to full jounce [rad]."""
    return np.arcsin(-x_static / L1) + np.arcsin((L_JA + x_static) / L1)


@register_jitable
def crank_length(L1, x_static, L_JA, N, P_ni, A_o):
    """L2 from the moment equilibrium at static (Eq. after 21) [m].

    ``L2 = N L1 cos(theta_ST) / (P_ni A_o cos(theta_FJ / 2))``; L2 is derived,
    not a design variable.
    """
    th_st = np.arcsin(-x_static / L1)
    th_fj = th_st + np.arcsin((L_JA + x_static) / L1)
    return N * L1 * np.cos(th_st) / (P_ni * A_o * np.cos(0.5 * th_fj))


@register_jitable
def arm_angle(w, L1, x_static):
    """theta_w = arcsin(x / L1): arm angle to the horizontal [rad]."""
    return np.arcsin((w + x_static) / L1)


@register_jitable
def crank_angle(w, L1, x_static, beta2, theta_ST):
    """theta2 = beta2 - theta_ST - arcsin(x / L1) (Eqs. 4-5) [rad]."""
    return beta2 - theta_ST - np.arcsin((w + x_static) / L1)


@register_jitable
def rod_offset(theta2, L2, h):
    """h - L2 sin(theta2) = L3 sin(theta3), the j-component of Eq. 13 [m]."""
    return h - L2 * np.sin(theta2)


@register_jitable
def piston_position(theta2, L2, L3, h):
    """r1 = L2 cos(theta2) + sqrt(L3^2 - (h - L2 sin theta2)^2) (Eq. 14) [m]."""
    e = h - L2 * np.sin(theta2)
    return L2 * np.cos(theta2) + np.sqrt(L3 * L3 - e * e)


@register_jitable
def rod_angle(theta2, L2, L3, h):
    """theta3 = atan2(h - L2 sin theta2, r1 - L2 cos theta2) (Eq. 17) [rad]."""
    e = h - L2 * np.sin(theta2)
    return np.arctan2(e, np.sqrt(L3 * L3 - e * e))


@register_jitable
def motion_ratio(theta2, theta3, theta_w, L1, L2):
    """G = d(dY)/dw = L2 sin(theta2 - theta3) / (cos(theta3) L1 cos(theta_w)) [-].

    By virtual work this is the factor of the paper's wheel-force formulas
    (Eqs. 30, 33): F_wheel = F_P G, and the piston velocity dY_dot = G w_dot.
    """
    return L2 * np.sin(theta2 - theta3) / (np.cos(theta3) * L1 * np.cos(theta_w))


@register_jitable
def crank_slider(s, sin_phi, cos_phi, L1, L2, L3, h):
    """Piston position, rod angle and motion ratio without inverse trigonometry (scalars).

    With sin(theta_w) = s = x / L1 and cos(theta_w) = sqrt(1 - s^2), theta2 =
    phi - theta_w (Eqs. 4-5, phi = beta2 - theta_ST) and the rod's
    L3 sin(theta3) = e (Eq. 13, j-component), L3 cos(theta3) = sqrt(L3^2 - e^2).

    Parameters
    ----------
    s : float
        x / L1 = sin(theta_w) [-], |s| < 1.
    sin_phi, cos_phi : float
        sin and cos of phi = beta2 - theta_ST [-].
    L1, L2, L3, h : float
        Arm, crank and rod lengths and cylinder offset [m].

    Returns
    -------
    closes : bool
        False where the rod cannot close the loop (|e| >= L3); the other
        values are then 0.
    r1 : float
        Piston position [m] (Eq. 14).
    tan3 : float
        tan(theta3) [-] (Eq. 17).
    G : float
        Motion ratio [-] (:func:`motion_ratio`).
    """
    cw = np.sqrt(1.0 - s * s)  # cos(theta_w)
    sin2 = sin_phi * cw - cos_phi * s  # sin(theta2)
    cos2 = cos_phi * cw + sin_phi * s  # cos(theta2)
    e = h - L2 * sin2  # L3 sin(theta3), Eq. 13 j-component (rod_offset)
    rad = L3 * L3 - e * e
    if rad <= 0.0:
        return False, 0.0, 0.0, 0.0
    root = np.sqrt(rad)  # L3 cos(theta3)
    r1 = L2 * cos2 + root  # Eq. 14
    tan3 = e / root  # Eq. 17
    G = L2 * (sin2 * root - cos2 * e) / (root * L1 * cw)  # L2 sin(theta2 - theta3) / (cos theta3 L1 cos theta_w)
    return True, r1, tan3, G


class Geometry:
    """Derived linkage geometry of a batch of designs (MODEL.md section 2).

    Parameters
    ----------
    L1, L3 : array_like, shape (n,)
        Crank-arm and connecting-rod lengths [m].
    params : ISUParameters
        Fixed parameters (x_static, L_JA, N, P_ni, A_o).

    Attributes
    ----------
    L2 : ndarray
        Crank length from the static moment equilibrium [m].
    h : ndarray
        Cylinder offset, Eq. 1 [m].
    theta_ST, theta_FJ, beta1, beta2 : ndarray
        Static arm angle, jounce rotation, crank angle at F.J. (Eq. 2) and at
        static (Eq. 3) [rad].
    r1_static : ndarray
        Piston position at static [m] (theta3 = 0 there, so r1 = L2 cos beta2 + L3).
    valid : ndarray of bool
        False where the arm cannot reach static or full jounce (L1 too short).
    """

    def __init__(self, L1, L3, params):
        self.L1 = np.asarray(L1, dtype=float)
        self.L3 = np.asarray(L3, dtype=float)
        self.x_static = params.x_static
        # The arm must reach static and full jounce short of the vertical.
        margin = REACH_MARGIN * np.maximum(self.L1, 0.0)
        reach = ((params.L_JA + params.x_static) < self.L1 - margin) & (-params.x_static < self.L1 - margin)
        self.valid = reach & (self.L3 > 0)
        L1s = np.where(self.valid, self.L1, 1.0)  # placeholder keeps arcsin finite, masked below
        nan_if_invalid = lambda a: np.where(self.valid, a, np.nan)
        self.theta_ST = static_arm_angle(L1s, params.x_static)
        self.theta_FJ = jounce_rotation(L1s, params.x_static, params.L_JA)
        L2 = crank_length(L1s, params.x_static, params.L_JA, params.N, params.P_ni, params.A_o)
        self.h = L2 * np.cos(0.5 * self.theta_FJ)  # Eq. 1
        self.beta1 = np.arcsin(self.h / L2)  # Eq. 2
        self.beta2 = self.beta1 + self.theta_FJ  # Eq. 3
        self.r1_static = L2 * np.cos(self.beta2) + self.L3
        self.L2 = L2
        for name in ("theta_ST", "theta_FJ", "L2", "h", "beta1", "beta2", "r1_static"):
            setattr(self, name, nan_if_invalid(getattr(self, name)))

    def state(self, w):
        """Kinematic state at wheel travel ``w`` (broadcast against the batch).

        Returns
        -------
        dict of ndarray
            ``theta_w``, ``theta2``, ``theta3`` [rad], ``r1`` [m], piston travel
            ``dY`` [m] (Eq. 18), motion ratio ``G`` [-], and ``reach`` (bool):
            False where the arm reaches the vertical or the rod cannot close
            the loop, where the other entries are NaN.
        """
        w = np.asarray(w, dtype=float)
        s = (w + self.x_static) / self.L1
        with np.errstate(invalid="ignore"):
            theta2 = crank_angle(w, self.L1, self.x_static, self.beta2, self.theta_ST)
            e = rod_offset(theta2, self.L2, self.h)
            reach = (np.abs(s) < 1.0 - REACH_MARGIN) & (e * e < self.L3 * self.L3) & self.valid
            theta_w = arm_angle(w, self.L1, self.x_static)
            r1 = piston_position(theta2, self.L2, self.L3, self.h)
            theta3 = rod_angle(theta2, self.L2, self.L3, self.h)
            G = motion_ratio(theta2, theta3, theta_w, self.L1, self.L2)
        nan = np.nan
        out = {
            "theta_w": np.where(reach, theta_w, nan),
            "theta2": np.where(reach, theta2, nan),
            "theta3": np.where(reach, theta3, nan),
            "r1": np.where(reach, r1, nan),
            "dY": np.where(reach, r1 - self.r1_static, nan),
            "G": np.where(reach, G, nan),
            "reach": reach,
        }
        return out
