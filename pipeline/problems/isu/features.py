"""The ISU's metamodel inputs (:class:`pipeline.problem.Features`): the orifices as one total area.

The damper sees the orifices only as n Cz A_z, A_z = pi Dz^2 / 4 (MODEL.md
Eq. 31), in both studies (the sinusoid and the terrain), so designs of equal
n Dz^2 are one design (``tests/unit/test_ride.py``). A metamodel of the five
variables has to learn that from a sample that sees each physical design on
one level of n only; on these features it is 4-D. Measured on the paper
study (fitted on one seed's 380 samples, scored on five other seeds' 1,900):
the median error near the front falls 2.8- to 8-fold (README, *The study*).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...problem import Features


@dataclass(frozen=True)
class OrificeFeatures:
    """L1, L3, Dz sqrt(n / n_lower), Dd of designs (picklable, for stored metamodels).

    The third feature is the diameter of ``n_lower`` orifices (the design
    space's fewest) of the design's total orifice area. ``columns``: where
    L1, L3, Dz, Dd and n are among the design space's variables.
    """

    n_lower: float
    columns: tuple = (0, 1, 2, 3, 4)

    def __call__(self, X):
        X = np.atleast_2d(np.asarray(X, dtype=float))
        l1, l3, dz, dd, n = self.columns
        return np.column_stack([X[:, l1], X[:, l3], X[:, dz] * np.sqrt(X[:, n] / self.n_lower), X[:, dd]])


def orifice_features(space) -> Features:
    """The metamodels' inputs of the ISU's design space (:class:`OrificeFeatures`)."""
    lo, hi = dict(zip(space.names, space.lower)), dict(zip(space.names, space.upper))
    n_lo = float(lo["n"])
    return Features(names=("L1", "L3", "Dz_eq", "Dd"),
                    lower=tuple(float(lo[k]) for k in ("L1", "L3", "Dz", "Dd")),
                    upper=(float(hi["L1"]), float(hi["L3"]), float(hi["Dz"] * np.sqrt(hi["n"] / n_lo)), float(hi["Dd"])),
                    function=OrificeFeatures(n_lo, tuple(space.names.index(k) for k in ("L1", "L3", "Dz", "Dd", "n"))),
                    description=f"Dz_eq = Dz sqrt(n / {n_lo:g}): the diameter of {n_lo:g} orifices of the design's "
                                "total orifice area (the model sees n and Dz only as n Dz^2, MODEL.md Eq. 31)")
