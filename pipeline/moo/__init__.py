"""Multi-objective tools the stages share: non-dominated and verified fronts, the hypervolume and its
reference rule, the selection rules and the decision set.

They know objectives as columns and designs as rows, nothing of the ISU: the
stages pass the objective names (:data:`pipeline.model.study.OBJECTIVES`) and
the design columns they work on.
"""
from .fronts import non_dominated, spread_indices, verified_front
from .hypervolume import hypervolume, reference_from
from .selection import Scalarization, decision_set, selection_names

__all__ = ["non_dominated", "spread_indices", "verified_front", "hypervolume", "reference_from", "Scalarization",
           "decision_set", "selection_names"]
