"""Pieces of an infill plan on designs scaled to the unit cube: picks spread apart, picks that add the most
predicted hypervolume to a verified front, and the zones around refuted designs an optimizer must avoid."""
from __future__ import annotations

import numpy as np

from .hypervolume import hypervolume

#: Two designs closer than this (max over the variables, in bound-widths) are the same design.
SAME_DESIGN_TOL = 1e-9


def is_new(U, known_U, tol=SAME_DESIGN_TOL):
    """Per row of U (shape (k, d)): no row of known_U within ``tol`` (max-norm)."""
    U = np.atleast_2d(U)
    if not len(known_U):
        return np.ones(len(U), bool)
    d = np.abs(U[:, None, :] - np.asarray(known_U)[None, :, :]).max(axis=2)
    return d.min(axis=1) > tol


def farthest_picks(U, k, known_U, first=None):
    """Up to ``k`` rows of U picked one by one, each the farthest (max-norm) from the known and picked rows.

    Parameters
    ----------
    U : ndarray, shape (m, d)
        Candidates, scaled.
    k : int
    known_U : ndarray, shape (j, d)
        Designs already simulated or planned.
    first : int, optional
        Row picked first (default: the farthest one too).

    Returns
    -------
    list of int
        Rows of U; fewer than ``k`` when the rest repeat known designs.
    """
    picked = []
    while len(picked) < k and len(U):
        if first is not None and not picked:
            j = int(first)
        else:
            ref = np.vstack([known_U, U[picked]]) if len(known_U) else U[picked]
            if not len(ref):
                j = 0
            else:
                d = np.abs(U[:, None, :] - ref[None, :, :]).max(axis=2).min(axis=1)
                if d.max() <= SAME_DESIGN_TOL:
                    break
                j = int(np.argmax(d))
        picked.append(j)
    return picked


def hypervolume_picks(F_candidates, F_verified, ref, k, min_gain=0.0, U=None, min_distance=0.0):
    """Up to ``k`` candidates that add the most predicted hypervolume to the verified front, greedily.

    Each pick assumes the ones before it verify as predicted (a "believer"
    batch): the next is the candidate whose predicted objectives add the most
    hypervolume to the verified front together with the picks so far.

    Parameters
    ----------
    F_candidates : ndarray, shape (m, n_obj)
        Predicted objectives of the candidates.
    F_verified : ndarray, shape (j, n_obj)
        Full-model objectives of the verified front.
    ref : ndarray, shape (n_obj,)
    k : int
    min_gain : float
        A pick must add more than this (stops early otherwise).
    U, min_distance : ndarray (m, d), float, optional
        The candidates scaled to the unit cube: after each pick the candidates
        within ``min_distance`` (max-norm) of it are dropped, so a batch does
        not spend itself on near-copies of one design.

    Returns
    -------
    (list of int, list of float)
        The picked rows and their predicted gains (each > ``min_gain``).
    """
    F_candidates = np.atleast_2d(np.asarray(F_candidates, float))
    base = np.atleast_2d(np.asarray(F_verified, float)).reshape(-1, F_candidates.shape[1])
    hv0 = hypervolume(base, ref)
    picked, gains = [], []
    free = list(range(len(F_candidates)))
    while len(picked) < k and free:
        hv = np.array([hypervolume(np.vstack([base, F_candidates[[j]]]), ref) for j in free])
        best = int(np.argmax(hv))
        if hv[best] - hv0 <= max(min_gain, 0.0):
            break
        j = free.pop(best)
        picked.append(j)
        if U is not None and min_distance > 0:
            free = [i for i in free if np.abs(U[i] - U[j]).max() > min_distance]
        gains.append(float(hv[best] - hv0))
        base, hv0 = np.vstack([base, F_candidates[[j]]]), float(hv[best])
    return picked, gains


def exclusion(U, centres, radii):
    """Scaled violation of the zones around refuted designs: max over the zones of (radius - distance) / radius.

    Parameters
    ----------
    U : ndarray, shape (k, d)
        Designs, scaled to the unit cube.
    centres : ndarray, shape (j, d)
        Refuted designs, scaled; j = 0 gives no zone (all -1).
    radii : float or ndarray, shape (j,)
        Euclidean radius of each zone in the unit cube.

    Returns
    -------
    ndarray, shape (k,)
        <= 0 outside every zone (feasible), up to 1 at a refuted design.
    """
    U = np.atleast_2d(U)
    if not len(centres):
        return np.full(len(U), -1.0)
    radii = np.broadcast_to(np.asarray(radii, float), (len(centres),))
    d = np.sqrt(((U[:, None, :] - np.asarray(centres)[None, :, :]) ** 2).sum(axis=2))
    return ((radii[None, :] - d) / radii[None, :]).max(axis=1)


def zone_radius(u, centres, radius):
    """The radius of a new refuted zone at ``u``: ``radius`` doubled for every earlier refuted design within
    twice ``radius`` of it (misses that gather mark a region, not a point), at most 1."""
    if not len(centres):
        return float(radius)
    near = int((np.sqrt(((np.asarray(centres) - u) ** 2).sum(axis=1)) <= 2.0 * radius).sum())
    return float(min(radius * 2.0 ** near, 1.0))
