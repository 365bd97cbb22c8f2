"""How a composed metamodel (:mod:`pipeline.surrogates.regime`) makes a response of per-condition values.

The study's own formula (f1 = mean + lambda sigma of the conditions' RMS,
max_rms = their max, f2 = the max of the peak side forces), applied to the
per-condition predictions, and its finite-difference Jacobian (the composed
``predict_std``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

JACOBIAN_STEP = 1e-6  # relative step of the finite-difference Jacobian of a composition (predict_std)


@dataclass(frozen=True)
class Composition:
    """How a response is made of per-condition values: the study's own formula.

    Attributes
    ----------
    response : str
        A name of :data:`pipeline.model.study.RESPONSES` (f1, f2, max_rms).
    quantity : {"rms", "side"}
        Which per-condition values it is made of: the RMS body acceleration
        (f1, max_rms) or the peak side force (f2).
    settings : StudySettings
        lambda and the deviation of f1.
    """

    response: str
    quantity: str
    settings: object

    def __call__(self, values):
        """The response of per-condition values (n, k) -> (n,)."""
        from ..model.study import RESPONSES

        compute = {r.name: r.compute for r in RESPONSES}[self.response]
        values = np.asarray(values, dtype=float)
        rms, side = (values, None) if self.quantity == "rms" else (None, values)
        return np.asarray(compute(rms, side, self.settings), dtype=float)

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
