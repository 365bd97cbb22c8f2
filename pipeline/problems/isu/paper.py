"""The numbers the paper reports, in one cited module (``MODEL.md`` section 8).

Sun, D.; Chang, M.; Kim, J. Robust Bi-Objective Optimization and Dynamic
Modeling of Hydropneumatic Suspension Unit Considering Real Gas Effects.
Appl. Sci. 2025, 15, 6789. https://doi.org/10.3390/app15126789

Each value is a :class:`Reported`: the number in SI units (or percent), its
unit, and the table, figure or section it comes from. They are for
comparison, never for tuning; the report formats its prose and the comparison
table from here and types none of them again. The paper's baseline and its
optimum design (Tables A1 and 1) are model parameters and stay in
:mod:`pipeline.model.parameters`; they are re-exported here.

Two entries are readings of the paper, not numbers it prints, and say so in
their source: the baseline crank length of the equilibrium formula and the
amplitude its Fig. 12 RMS needs (``MODEL.md`` sections 7-8).
"""
from __future__ import annotations

from dataclasses import dataclass

from ...model.parameters import PAPER_OPTIMUM_DESIGN  # Table 1

CITATION = ("Sun, D.; Chang, M.; Kim, J. Robust Bi-Objective Optimization and Dynamic Modeling of Hydropneumatic "
            "Suspension Unit Considering Real Gas Effects. Appl. Sci. 2025, 15, 6789.")
DOI_URL = "https://doi.org/10.3390/app15126789"


@dataclass(frozen=True)
class Reported:
    """One number of the paper.

    Attributes
    ----------
    value : float
        In SI units ([m], [N], [m/s^2]) or in percent for a share or a change.
    unit : str
        ``"m/s^2"``, ``"N"``, ``"m"``, ``"-"``, ``"%"``, ``"degC"``, ``"Hz"``.
    source : str
        Where the paper gives it (``"Fig. 12"``, ``"Table 2"``, ``"Section 4.3"``).
    wording : str
        The paper's words when the value is read off a figure or is a bound
        (``"approximately 76"``); empty when it prints the number.
    """

    value: float
    unit: str
    source: str
    wording: str = ""


# -- Section 3: the baseline's figures (Figs. 7-12) ---------------------------
FIGURE_TEMPERATURES_C = (20.0, 120.0)  # [degC], the two temperatures of Figs. 7, 8, 11 and 12
SINUSOID_AMPLITUDE = Reported(0.2, "m", "Figs. 10-11 (Section 3, 'an amplitude of 0.2 m')")
SINUSOID_FREQUENCY = Reported(3.0, "Hz", "Figs. 10-12 (Section 3, 'a frequency of 3 Hz')")
FIG12_AMPLITUDE_STATED = Reported(0.05, "m", "Fig. 12 (Section 3, 'an amplitude of 0.05 m')")
RMS_ACCELERATION = {  # baseline, 3 Hz
    20.0: Reported(36.981, "m/s^2", "Fig. 12"),
    120.0: Reported(38.856, "m/s^2", "Fig. 12"),
}
PEAK_ACCELERATION = Reported(76.0, "m/s^2", "Fig. 12", "approximately 76")
PEAK_SIDE_FORCE = Reported(40e3, "N", "Fig. 11", "approached 40 kN")

# -- Section 4: the study ------------------------------------------------------
DOE_SIZE = Reported(380, "-", "Section 4.2 (Latin hypercube)")
R2 = {  # metamodel accuracy on the test points, Fig. 14
    "f1": Reported(0.9429, "-", "Fig. 14 (regularized RBF)"),
    "f2": Reported(0.9998, "-", "Fig. 14 (interpolating RBF)"),
}
TEST_RMSE = {
    "f1": Reported(0.1454, "m/s^2", "Section 4.3 (regularized RBF)"),
    "f2": Reported(128.3, "N", "Section 4.3 (interpolating RBF)"),
}
METAMODEL_NAME = "RBF"  # the paper's chosen metamodel for both objectives (Section 4.3)
SOBOL_SHARES = {  # share of sensitivity [%], Fig. 13
    "f1": {"L1": 31.8, "Dz": 25.8, "n": 21.2, "Dd": 10.7, "L3": 10.4},
    "f2": {"L1": 43.1, "Dz": 13.9, "n": 11.7, "Dd": 1.3, "L3": 30.0},
}
SOBOL_SOURCE = "Fig. 13"
OPTIMUM_DESIGN = PAPER_OPTIMUM_DESIGN  # Table 1 ("by HMA"); lives with the model's parameters
OPTIMUM_SOURCE = "Table 1"
TABLE2 = {  # the objectives at the paper's optimum
    "f1_pred": Reported(25.46, "m/s^2", "Table 2 (metamodel predicted)"),
    "f1": Reported(25.50, "m/s^2", "Table 2 (verification)"),
    "f2_pred": Reported(6936.84, "N", "Table 2 (metamodel predicted)"),
    "f2": Reported(7096.00, "N", "Table 2 (verification)"),
}
TABLE2_MAX_ERROR = Reported(2.24, "%", "Table 2 / Section 4.3", "below 2.24 %")
IMPROVEMENT = {  # change (optimum - baseline) / baseline, a reduction negative
    "f1": Reported(-53.3, "%", "Fig. 15"),
    "f2": Reported(-81.4, "%", "Fig. 15"),
}

# -- Readings of the paper (not printed in it) ---------------------------------
BASELINE_L2 = Reported(0.12991, "m", "MODEL.md section 8: the equilibrium formula on Table A1's baseline")
FIG12_AMPLITUDE_REPRODUCING = Reported(0.2, "m", "MODEL.md section 7: the amplitude that reproduces Fig. 12's RMS")



def rms_rise_percent() -> float:
    """The rise of the paper's baseline RMS from 20 to 120 degC [%] (Fig. 12; about +5.1 %)."""
    return (RMS_ACCELERATION[120.0].value / RMS_ACCELERATION[20.0].value - 1.0) * 100.0


def table2_error_percent(objective: str) -> float:
    """The paper's relative error of the metamodel at its optimum, (pred - verified) / verified [%] (Table 2)."""
    pred, ver = TABLE2[f"{objective}_pred"].value, TABLE2[objective].value
    return (pred - ver) / ver * 100.0


def implied_baseline(objective: str) -> float:
    """The baseline objective that Table 2's verified value and Fig. 15's change imply."""
    return TABLE2[objective].value / (1.0 + IMPROVEMENT[objective].value / 100.0)


def shares_text() -> str:
    """Fig. 13's shares as one line: ``L1 31.8/43.1, Dz 25.8/13.9, ... %`` (f1 / f2)."""
    return ", ".join(f"{k} {SOBOL_SHARES['f1'][k]:.1f}/{SOBOL_SHARES['f2'][k]:.1f}" for k in SOBOL_SHARES["f1"]) + " %"
