"""The hypervolume indicator and its reference rule: one definition for refine, the audit and the report."""
from __future__ import annotations

import math

import numpy as np


def hypervolume(F, ref):
    """Hypervolume (minimisation) dominated by the points F up to the reference point (pymoo's ``HV``).

    Parameters
    ----------
    F : array_like, shape (k, n_obj)
        Objective values; rows that do not dominate ``ref`` strictly in every
        objective add nothing.
    ref : array_like, shape (n_obj,)

    Returns
    -------
    float
        In the product of the objectives' units; 0 without a point inside the box.
    """
    from pymoo.indicators.hv import HV

    ref = np.asarray(ref, float).reshape(-1)
    F = np.asarray(F, float).reshape(-1, len(ref))
    F = F[np.all(np.isfinite(F), axis=1) & np.all(F < ref, axis=1)]
    return float(HV(ref_point=ref)(F)) if len(F) else 0.0


def reference_from(section, reference_objectives):
    """The reference point of every hypervolume, by the ``audit`` section's rule, and the rule in words.

    Parameters
    ----------
    section : AuditSection
        ``reference_point`` (explicit, one value per objective) or
        ``reference_factor`` (times ``reference_objectives``).
    reference_objectives : callable
        Returns the reference design's (the baseline's) full-model
        objectives, shape (n_obj,); called only when the factor rule applies.

    Returns
    -------
    (ndarray (n_obj,), str, ndarray or None)
        The point, its rule, and the reference design's objectives (None when explicit).
    """
    if section.reference_point is not None:
        return np.asarray(section.reference_point, float), "audit.reference_point (explicit)", None
    F = np.asarray(reference_objectives(), float)
    return section.reference_factor * F, f"{section.reference_factor:g} x the baseline's full-model objectives " \
                                         "(audit.reference_factor)", F


def compare_fronts(F_surrogate, F_direct, ref):
    """Hypervolumes of two verified fronts on the same reference point and their ratio.

    Parameters
    ----------
    F_surrogate, F_direct : array_like, shape (k, n_obj)
        Full-model objectives of the surrogate pipeline's and of the audit's front.
    ref : array_like, shape (n_obj,)

    Returns
    -------
    dict
        ``hypervolume_surrogate``, ``hypervolume_direct``, ``ratio``
        (surrogate / direct; NaN when the direct front has none), ``reference_point``.
    """
    hs, hd = hypervolume(F_surrogate, ref), hypervolume(F_direct, ref)
    return {"hypervolume_surrogate": hs, "hypervolume_direct": hd, "ratio": hs / hd if hd > 0 else math.nan,
            "reference_point": [float(r) for r in ref]}
