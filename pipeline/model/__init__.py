"""The full ISU model (MODEL.md): pure functions over numpy arrays, no files, no config."""
from .parameters import (BASELINE_DESIGN, CHARGE_CHOICES, CHECK_VALVE_CHOICES, DESIGN_VARIABLES, EOS_CHOICES,
                         PAPER_OPTIMUM_DESIGN, ISUParameters, sun2025)
from .ride import RideResult, RideSettings, build_cases, simulate_cases
from .study import Condition, StudyResult, StudySettings, evaluate_designs

__all__ = [
    "BASELINE_DESIGN", "CHARGE_CHOICES", "CHECK_VALVE_CHOICES", "DESIGN_VARIABLES", "EOS_CHOICES",
    "PAPER_OPTIMUM_DESIGN", "ISUParameters", "sun2025", "RideResult", "RideSettings", "build_cases",
    "simulate_cases", "Condition", "StudyResult", "StudySettings", "evaluate_designs",
]
