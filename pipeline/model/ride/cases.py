"""Packing designs and conditions into the kernel's parameter rows (:mod:`.columns`)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import damper as _damper
from .. import gas as _gas
from ..kinematics import Geometry
from ..parameters import EOS_CHOICES, ISUParameters
from .law_table import add_linkage_tables
from .columns import (C_A, C_A0, C_AMP, C_AO, C_B, C_B0, C_C, C_CCOMP, C_CPHI, C_CREB, C_CSTOP, C_DSTOP, C_EOS, C_G,
                      C_GAMMA, C_H, C_IL1, C_IMS, C_INMOL, C_KSTOP, C_L1, C_L2, C_L3, C_LJA, C_LRE, C_MS, C_MU, C_NMOL, C_OMEGA, C_P0, C_R,
                      C_R1S, C_SPHI, C_T, C_TAB, C_TABN, C_TDLNV, C_TLNV0, C_V0, C_VST, C_XST, N_COLS)


@dataclass
class Cases:
    """Parameter rows of a batch of simulations, with their pre-check status.

    Attributes
    ----------
    P : ndarray, shape (m, N_COLS)
        Parameter rows (:data:`~.columns.COLUMNS`).
    tables : ndarray, shape (n_tables, n_points)
        The force law's tables, rows padded to the longest: ln P of the
        reference-EOS tables (column ``TAB`` of a row names its table), then
        the linkage tables (:mod:`.law_table`, column ``LAW``); one dummy row
        when there are none.
    status, message : ndarray of str, shape (m,)
        ``"ok"``, or ``"failed"`` with the reason, for designs rejected before
        integration (the driver gives them ``INVALID_DESIGN``).
    frequency, amplitude : ndarray, shape (m,)
        Road frequency [Hz] and amplitude [m].
    """

    P: np.ndarray
    tables: np.ndarray
    status: np.ndarray
    message: np.ndarray
    frequency: np.ndarray
    amplitude: np.ndarray

    def take(self, idx):
        """The rows ``idx`` (int array, repeats allowed) as new Cases, with the same tables."""
        return Cases(P=self.P[idx], tables=self.tables, status=self.status[idx], message=self.message[idx],
                     frequency=self.frequency[idx], amplitude=self.amplitude[idx])


def build_cases(L1, L3, Dz, Dd, n, temperature_C, frequency, amplitude, params: ISUParameters, eos="bb",
                law_table=True):
    """Parameter rows for simulations given elementwise (all arrays broadcast).

    Designs the linkage cannot represent at all (the arm too short to reach
    static or full jounce, a non-positive dimension) get status ``failed`` here.

    Parameters
    ----------
    L1, L3, Dz, Dd : array_like
        Arm and rod lengths, orifice and check-valve diameters [m].
    n : array_like
        Number of orifices [-].
    temperature_C, frequency, amplitude : array_like
        Ambient temperature [degC], road frequency [Hz] and amplitude [m].
    params : ISUParameters
    eos : str
        Equation of state, one of :data:`~pipeline.model.parameters.EOS_CHOICES`.
    law_table : bool
        Tabulate the linkage's part of the force law per arm, rod and
        temperature (:mod:`.law_table`; periodic orbits agree with the exact
        law's to 1e-7); False evaluates it exactly at every stage.
    """
    if eos not in EOS_CHOICES:
        raise ValueError(f"eos={eos!r}: allowed {', '.join(EOS_CHOICES)}")
    L1, L3, Dz, Dd, n, T_C, f, A = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in
                                                          (L1, L3, Dz, Dd, n, temperature_C, frequency, amplitude)))
    L1, L3, Dz, Dd, n, T_C, f, A = (a.ravel() for a in (L1, L3, Dz, Dd, n, T_C, f, A))
    m = L1.size
    geom, bad_dims, status, message = _precheck(L1, L3, Dz, Dd, n, f, A, params)

    P = np.zeros((m, N_COLS))
    P[:, C_L1] = np.where(geom.valid, L1, 1.0)
    P[:, C_L2] = np.nan_to_num(geom.L2, nan=0.1)  # failed rows are never integrated
    P[:, C_L3] = L3
    P[:, C_H] = np.nan_to_num(geom.h)
    phi = np.nan_to_num(geom.beta2) - np.nan_to_num(geom.theta_ST)  # phi = beta2 - theta_ST, Eqs. 4-5
    P[:, C_SPHI] = np.sin(phi)
    P[:, C_CPHI] = np.cos(phi)
    P[:, C_XST] = params.x_static
    P[:, C_R1S] = np.nan_to_num(geom.r1_static)
    P[:, C_AO] = params.A_o
    P[:, C_EOS] = _gas.EOS_CODE[eos]
    P[:, C_GAMMA] = params.gamma
    P[:, C_A0], P[:, C_B0], P[:, C_A], P[:, C_B], P[:, C_C], P[:, C_R] = (
        params.A0, params.B0, params.a, params.b, params.c, params.R)
    c_comp, c_reb = _damper.damper_coefficients(np.where(bad_dims, 1.0, Dz), np.where(bad_dims, 1.0, Dd),
                                                np.where(bad_dims, 1.0, n), params)
    P[:, C_CCOMP] = c_comp
    P[:, C_CREB] = c_reb
    P[:, C_MU] = params.mu
    P[:, C_MS] = params.sprung_mass
    P[:, C_G] = params.g
    P[:, C_KSTOP] = params.k_stop
    P[:, C_CSTOP] = params.c_stop
    P[:, C_DSTOP] = params.d_stop
    P[:, C_LJA] = params.L_JA
    P[:, C_LRE] = params.L_RE
    P[:, C_AMP] = np.where(A > 0, A, 1.0)
    P[:, C_OMEGA] = 2.0 * np.pi * np.where(f > 0, f, 1.0)
    tables = _fill_gas(P, T_C, eos, params)
    P[:, C_IL1] = 1.0 / P[:, C_L1]
    P[:, C_INMOL] = 1.0 / P[:, C_NMOL]
    P[:, C_IMS] = 1.0 / P[:, C_MS]
    # The linkage's part of the law depends on the design through L1 and L3 only (kinematics, gas charge).
    tables = add_linkage_tables(P, tables, (status == "ok") & law_table, np.column_stack([L1, L3, T_C]))
    return Cases(P=P, tables=tables, status=status, message=message, frequency=f, amplitude=A)


def _precheck(L1, L3, Dz, Dd, n, f, A, params):
    """The rows the linkage or the piston cannot represent (flat arrays): (geometry, bad_dims, status, message).

    A row fails with a non-finite or non-positive dimension, orifice count,
    frequency or amplitude (``bad_dims``), an arm too short to reach static
    and full jounce (MODEL.md section 2; ``geometry.valid`` False), or
    orifices and check valve whose bores do not fit in the piston's area.
    """
    m = L1.size
    status = np.full(m, "ok", dtype=object)
    message = np.full(m, "", dtype=object)
    finite = np.isfinite(np.column_stack([L1, L3, Dz, Dd, n, f, A])).all(axis=1)
    bad_dims = ~(finite & (Dz > 0) & (Dd > 0) & (n >= 1) & (L3 > 0) & (f > 0) & (A > 0))
    geom = Geometry(np.where(finite, L1, 1.0), np.where(finite, L3, 1.0), params)  # a non-finite row fails anyway
    too_short = ~geom.valid
    # The n orifices and the check valve pass through the main piston: their bores must fit in its area.
    bores = np.where(bad_dims, 0.0, 0.25 * np.pi * (n * Dz ** 2 + Dd ** 2))
    too_wide = ~bad_dims & ~too_short & ~(bores < params.A_o)
    status[too_short | bad_dims | too_wide] = "failed"
    message[too_short] = (f"the arm cannot reach static and full jounce: L1 must exceed "
                          f"max(-x_static, L_JA + x_static) = {max(-params.x_static, params.L_JA + params.x_static):.4g} m")
    message[bad_dims & ~too_short] = "non-finite or non-positive dimension, orifice count, frequency or amplitude"
    for k in np.flatnonzero(too_wide):
        message[k] = (f"the orifices do not fit the piston: n pi Dz^2/4 + pi Dd^2/4 = {bores[k]:.4g} m^2 must be "
                      f"below the piston area A_o = {params.A_o:.4g} m^2")
    return geom, bad_dims, status, message


def _fill_gas(P, T_C, eos, params):
    """Fill the gas columns of P per temperature; returns the reference-EOS tables' ln P rows."""
    tables = []
    for T_val in np.unique(T_C):
        rows = T_C == T_val
        charge = _gas.gas_charge(eos, params.charge, float(T_val), params)
        P[rows, C_VST] = charge.V_static
        P[rows, C_NMOL] = charge.n_kmol
        P[rows, C_T] = charge.T
        P[rows, C_P0] = charge.P0
        P[rows, C_V0] = charge.V0
        if eos == "reference":
            tab = _gas.reference_table(charge.T, charge.V_static / charge.n_kmol)
            tables.append(tab.ln_p)
            P[rows, C_TAB] = len(tables) - 1
            P[rows, C_TLNV0] = tab.ln_v[0]
            P[rows, C_TDLNV] = tab.ln_v[1] - tab.ln_v[0]
            P[rows, C_TABN] = tab.ln_p.size
    return np.array(tables) if tables else np.zeros((1, 2))
