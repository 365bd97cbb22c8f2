"""How a composed metamodel (:mod:`pipeline.surrogates.regime`) makes a response of per-condition values.

The problem's own formula (:meth:`pipeline.problem.Problem.composition`; the
ISU's: f1 = mean + lambda sigma of the conditions' RMS, max_rms = their max,
f2 = the max of the peak side forces), applied to the per-condition
predictions, and its finite-difference Jacobian (the composed ``predict_std``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

JACOBIAN_STEP = 1e-6  # relative step of the finite-difference Jacobian of a composition (predict_std)


@dataclass(frozen=True)
class Composition:
    """How a response is made of per-condition values: the problem's own formula.

    Attributes
    ----------
    response : str
        The response's name.
    quantity : str
        Which per-condition values it is made of (the column prefix without
        its underscore: ``rms``, ``side`` for the ISU).
    function : callable
        Per-condition values (n, k) -> the response (n,) (picklable: stored metamodels hold it).
    """

    response: str
    quantity: str
    function: object

    def __call__(self, values):
        """The response of per-condition values (n, k) -> (n,)."""
        return np.asarray(self.function(np.asarray(values, dtype=float)), dtype=float)

    def jacobian(self, values):
        """d response / d value of each condition (n, k), central differences."""
        J = np.empty_like(values)
        for j in range(values.shape[1]):
            h = JACOBIAN_STEP * np.maximum(np.abs(values[:, j]), 1.0)
            up, down = values.copy(), values.copy()
            up[:, j] += h
            down[:, j] -= h
            J[:, j] = (self(up) - self(down)) / (2 * h)
        return J
