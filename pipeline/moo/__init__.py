"""Multi-objective tools the stages share: non-dominated and verified fronts, the hypervolume and its
reference rule, the selection rules and the decision set, and the designs a run verified.

They know objectives as columns and designs as rows, nothing of a model: the
stages pass the problem's objective names and the design columns they work
on. The pymoo adapter (:mod:`.nsga`), the predicted problem (:mod:`.predicted`),
the polish (:mod:`.polish`), the optimize computation (:mod:`.optimum`) and
the infill picks (:mod:`.infill`) are modules of their own.
"""
from .designs import FOUND_ROLES, pipeline_cost, pipeline_designs
from .fronts import front_rows, non_dominated, spread_indices, verified_front
from .hypervolume import compare_fronts, hypervolume, reference_from
from .selection import Scalarization, decision_set, make_scalarization, selection_names

__all__ = ["non_dominated", "spread_indices", "verified_front", "front_rows", "hypervolume", "reference_from",
           "compare_fronts", "Scalarization", "decision_set", "make_scalarization", "selection_names",
           "FOUND_ROLES", "pipeline_designs", "pipeline_cost"]
