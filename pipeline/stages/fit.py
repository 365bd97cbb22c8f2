"""The fit stage: metamodels of the responses, chosen by validation (paper Section 4.3;
:mod:`pipeline.surrogates.fitting` states the protocol)."""
from __future__ import annotations

from ..surrogates.fitting import Metamodels, fit_metamodels, fitted_responses

__all__ = ["fitted_responses", "run"]


def run(inputs, section, problem):
    """Stage adapter (:mod:`pipeline.graph`): ``responses.parquet`` -> ``validation.csv``, ``predictions.csv``,
    ``metamodels_initial`` (the refine stage writes the final ``metamodels``)."""
    out = fit_metamodels(inputs["responses.parquet"], section, problem)
    return {"validation.csv": out.validation, "predictions.csv": out.predictions,
            "metamodels_initial": Metamodels(out.models, out.selection)}
