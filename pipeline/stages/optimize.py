"""The optimize stage: NSGA-II on the initial metamodels, a compromise point and its polish
(:func:`pipeline.moo.optimum.optimize`, whose docstring states the problem and the rules)."""
from __future__ import annotations

from ..moo.optimum import optimize


def run(inputs, section, problem):
    """Stage adapter (:mod:`pipeline.graph`): ``metamodels_initial`` -> ``pareto_initial.csv``,
    ``optimum_initial.json`` (the refine stage writes the final ``pareto.csv``, ``optimum.json``)."""
    pareto, optimum = optimize(inputs["metamodels_initial"], section, problem)
    return {"pareto_initial.csv": pareto, "optimum_initial.json": optimum}
