"""Layout of the compiled kernel's arrays: the parameter row and the per-period statistics.

Each layout is declared once, as a tuple of (name, meaning) in column order;
the index constants ``C_<name>`` and ``S_<name>`` are unpacked from it and the
unpacking is checked at import, so a column added, removed or moved in one
place only cannot go unnoticed. They are plain ints: numba freezes module
globals as compile-time constants, so ``p[C_L1]`` is a constant-offset load.
"""
from __future__ import annotations

#: Columns of one simulation's parameter row (the rows of ``Cases.P``).
COLUMNS = (
    ("L1", "crank-arm length [m]"),
    ("L2", "crank length [m]"),
    ("L3", "connecting-rod length [m]"),
    ("H", "cylinder offset h [m] (Eq. 1)"),
    ("XST", "wheel height below the arm pivot at static, x_static [m]"),
    ("R1S", "piston position at static [m]"),
    ("AO", "oil piston area A_o [m^2]"),
    ("VST", "gas volume at static [m^3]"),
    ("NMOL", "amount of gas [kmol]"),
    ("T", "gas temperature [K]"),
    ("P0", "static pressure of the charge [Pa] (ideal laws)"),
    ("V0", "static volume of the charge [m^3] (ideal laws)"),
    ("EOS", "equation of state, a code of gas.EOS_CODE"),
    ("GAMMA", "adiabatic exponent [-]"),
    ("A0", "Beattie-Bridgeman A0 [kPa m^6/kmol^2]"),
    ("B0", "Beattie-Bridgeman B0 [m^3/kmol]"),
    ("A", "Beattie-Bridgeman a [m^3/kmol]"),
    ("B", "Beattie-Bridgeman b [m^3/kmol]"),
    ("C", "Beattie-Bridgeman c [m^3 K^3/kmol]"),
    ("R", "universal gas constant [kPa m^3/(kmol K)]"),
    ("TAB", "row of the reference-EOS table"),
    ("TLNV0", "ln of the table's first molar volume [ln(m^3/kmol)]"),
    ("TDLNV", "spacing of the table in ln v [-]"),
    ("TABN", "points of the reference-EOS table"),
    ("LAW", "row of the linkage table (-1: none, the exact law everywhere)"),
    ("LAWW0", "wheel travel at the linkage table's first knot [m]"),
    ("LAWIH", "1 / knot spacing of the linkage table [1/m]"),
    ("LAWN", "intervals of the linkage table"),
    ("CCOMP", "damping coefficient in compression [N s^2/m^2]"),
    ("CREB", "damping coefficient in rebound [N s^2/m^2]"),
    ("MU", "piston/cylinder friction coefficient [-]"),
    ("MS", "sprung mass [kg]"),
    ("G", "gravity [m/s^2]"),
    ("KSTOP", "travel-stop stiffness [N/m]"),
    ("CSTOP", "travel-stop damping at full ramp [N s/m]"),
    ("DSTOP", "travel-stop penetration of full damping [m]"),
    ("LJA", "wheel travel to full jounce [m]"),
    ("LRE", "wheel travel to full rebound [m]"),
    ("AMP", "road amplitude A [m]"),
    ("OMEGA", "road angular frequency 2 pi f [rad/s]"),
    ("SPHI", "sin(phi), phi = beta2 - theta_ST (Eqs. 4-5)"),
    ("CPHI", "cos(phi)"),
    # Reciprocals, so that the kernel multiplies where it would divide at every stage.
    ("IL1", "1 / L1 [1/m]"),
    ("INMOL", "1 / amount of gas [1/kmol]"),
    ("IMS", "1 / sprung mass [1/kg]"),
)
N_COLS = len(COLUMNS)
(C_L1, C_L2, C_L3, C_H, C_XST, C_R1S, C_AO, C_VST, C_NMOL, C_T, C_P0, C_V0, C_EOS, C_GAMMA,
 C_A0, C_B0, C_A, C_B, C_C, C_R, C_TAB, C_TLNV0, C_TDLNV, C_TABN, C_LAW, C_LAWW0, C_LAWIH, C_LAWN, C_CCOMP, C_CREB, C_MU, C_MS, C_G,
 C_KSTOP, C_CSTOP, C_DSTOP, C_LJA, C_LRE, C_AMP, C_OMEGA, C_SPHI, C_CPHI, C_IL1, C_INMOL, C_IMS) = range(N_COLS)

#: Per-period statistics the kernel writes (the last axis of ``stats``).
STATS = (
    ("MEANSQ", "mean of x_s''^2 over the period [m^2/s^4]"),
    ("PEAKACC", "peak |x_s''| [m/s^2]"),
    ("SIDE", "peak |F_cs| [N]"),
    ("WMIN", "smallest wheel travel w [m]"),
    ("WMAX", "largest wheel travel w [m]"),
    ("PEN", "largest travel past a stop [m]"),
    ("STOPF", "peak |F_stop| [N]"),
)
N_STATS = len(STATS)
(S_MEANSQ, S_PEAKACC, S_SIDE, S_WMIN, S_WMAX, S_PEN, S_STOPF) = range(N_STATS)


def _check_unpacking(prefix, layout):
    """Raise if the constants ``<prefix><name>`` are not the positions of ``layout``'s names."""
    g = globals()
    wrong = [name for i, (name, _) in enumerate(layout) if g.get(prefix + name) != i]
    if wrong:
        raise ImportError(f"{__name__}: {prefix}* constants out of step with the layout at {', '.join(wrong)}")


_check_unpacking("C_", COLUMNS)
_check_unpacking("S_", STATS)

__all__ = ["COLUMNS", "N_COLS", "STATS", "N_STATS",
           *(f"C_{name}" for name, _ in COLUMNS), *(f"S_{name}" for name, _ in STATS)]
