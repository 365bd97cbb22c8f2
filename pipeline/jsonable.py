"""One JSON-cleaning helper: numpy and non-finite values to what JSON can hold."""
from __future__ import annotations

import math

import numpy as np


def jsonable(x):
    """``x`` with numpy values as Python ones and NaN / inf as None, recursively.

    Dicts stay dicts (numpy scalar keys become Python scalars), lists, tuples
    and arrays become lists, numpy booleans and integers Python ``bool`` and
    ``int``, floats (Python or numpy) a finite ``float`` or None. Anything
    else is returned unchanged.

    Examples
    --------
    >>> jsonable({"a": np.float64("nan"), "b": np.arange(2), "c": (np.bool_(True), 1.5)})
    {'a': None, 'b': [0, 1], 'c': [True, 1.5]}
    """
    if isinstance(x, dict):
        return {(k.item() if isinstance(k, np.generic) else k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return [jsonable(v) for v in x.tolist()]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, (float, np.floating)):
        v = float(x)
        return v if math.isfinite(v) else None
    return x
