"""Integer design variables: pymoo's repair for any integer mask, and the levels a local polish tries."""
from __future__ import annotations

import numpy as np


def integer_repair(columns, lower, upper):
    """A pymoo ``Repair`` that rounds the integer ``columns`` to their nearest level within the bounds.

    pymoo's ``RoundingRepair`` rounds every variable; this one leaves the
    continuous columns untouched.
    """
    from pymoo.core.repair import Repair

    cols = list(columns)
    lo = np.ceil(np.asarray(lower, float)[cols])
    hi = np.floor(np.asarray(upper, float)[cols])

    class IntegerRepair(Repair):
        """Rounds only the integer design variables; continuous columns pass untouched."""

        def _do(self, problem, X, **kwargs):
            X = np.array(X, dtype=float, copy=True)
            if cols:
                X[:, cols] = np.clip(np.round(X[:, cols]), lo, hi)
            return X

    return IntegerRepair()


def integer_levels(x, columns, lower, upper):
    """The integer levels a polish holds in turn: the point's own, then one step down and up in each integer
    variable (one variable at a time), within the bounds.

    Returns
    -------
    list of tuple of int
        One tuple per level (the values of ``columns``), the point's own first.
    """
    cols = list(columns)
    own = tuple(int(round(float(x[j]))) for j in cols)
    levels = [own]
    for i, j in enumerate(cols):
        for step in (-1, 1):
            v = own[i] + step
            if lower[j] <= v <= upper[j]:
                levels.append(own[:i] + (v,) + own[i + 1:])
    return levels
