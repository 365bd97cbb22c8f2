"""Selection rules on a front of N objectives, and the decision set around the chosen point.

On objectives normalised over the front (0 at the front's best value, 1 at
its worst):

- ``knee``: the front point farthest from the hyperplane through the extreme
  points, on the side of the ideal point. Normalised, the extremes lie on
  sum(fn) = 1 and the distance is (1 - sum(fn)) / sqrt(N): the knee
  minimises sum(fn). (Not the point closest to the ideal point: that one
  depends on the metric and drifts towards the flatter branch.)
- ``weighted``: minimises sum(w fn).
- ``<objective>_bound``: minimises the other objectives among the points with
  that objective <= ``bound`` (the point nearest to the bound when none
  meets it, flagged ``bound_met: false``).

A rule applied to a flat front can move between distant designs on a small
change of the front; :func:`decision_set` lists the front points within a
share of the front's range of the chosen one in every objective, so a user
sees how firm the choice is.
"""
from __future__ import annotations

import math

import numpy as np


def selection_names(objectives):
    """The selection rules for these objective names: knee, weighted and ``<name>_bound`` per objective."""
    return ("knee", "weighted", *(f"{name}_bound" for name in objectives))


class Scalarization:
    """The selection's scalar merit on objectives normalised over the front.

    Parameters
    ----------
    selection : str
        One of :func:`selection_names` of ``names``.
    F_front : ndarray, shape (k, n_obj)
        The front's objectives; its minimum and maximum per objective fix the
        normalisation (a zero range counts as 1).
    weights : sequence of float, length n_obj
        For ``weighted`` (default: equal weights).
    bound : float or None
        For the ``*_bound`` selections, in the bounded objective's units.
    names : sequence of str, optional
        The objectives' names (default f1, f2, ...).
    """

    def __init__(self, selection, F_front, weights=None, bound=None, names=None):
        F_front = np.atleast_2d(np.asarray(F_front, float))
        k = F_front.shape[1]
        self.names = tuple(names) if names is not None else tuple(f"f{j + 1}" for j in range(k))
        self.selection = selection
        self.ideal = F_front.min(axis=0)
        rng = F_front.max(axis=0) - self.ideal
        self.span = np.where(rng > 0, rng, 1.0)
        self.weights = np.full(k, 1.0 / k) if weights is None else np.asarray(weights, float)
        self.bound = bound
        self.bounded = {f"{name}_bound": j for j, name in enumerate(self.names)}.get(selection)
        if selection == "knee":
            self.w = np.ones(k)
        elif selection == "weighted":
            self.w = self.weights
        elif self.bounded is not None:  # minimise the other objectives
            self.w = np.ones(k)
            self.w[self.bounded] = 0.0
        else:
            raise ValueError(f"selection={selection!r}: allowed {', '.join(selection_names(self.names))}")

    def normalised(self, F):
        return (np.atleast_2d(F) - self.ideal) / self.span

    def value(self, F):
        """Scalarization to minimise, shape (k,)."""
        return self.normalised(F) @ self.w

    def constraint(self, F):
        """The bound as a scaled constraint (<= 0 holds), shape (k, 0 or 1)."""
        F = np.atleast_2d(F)
        if self.bounded is None:
            return np.zeros((len(F), 0))
        j = self.bounded
        return ((F[:, j] - self.bound) / self.span[j])[:, None]

    def choose(self, F):
        """Index of the chosen front point and details for the optimum record."""
        F = np.atleast_2d(np.asarray(F, float))
        details = {"method": self.selection}
        if self.bounded is not None:
            ok = np.flatnonzero(self.constraint(F)[:, 0] <= 0.0)
            details["bound"] = float(self.bound)
            details["bound_met"] = bool(ok.size)
            i = int(ok[np.argmin(self.value(F[ok]))]) if ok.size else int(np.argmin(F[:, self.bounded]))
        else:
            i = int(np.argmin(self.value(F)))
        if self.selection == "knee":
            details["definition"] = ("farthest from the chord between the extreme points of the normalised "
                                     f"front, i.e. min {' + '.join(f'{n}n' for n in self.names)}")
            details["distance_to_chord"] = float((1.0 - self.value(F[i:i + 1])[0]) / math.sqrt(len(self.w)))
        if self.selection == "weighted":
            details["weights"] = [float(w) for w in self.weights]
        details["ideal"] = [float(v) for v in self.ideal]
        details["nadir"] = [float(v) for v in self.ideal + self.span]
        return i, details


def make_scalarization(section, F_front, names):
    """The selection rule of a config section (``selection``, ``weights``, ``bound``: the ``optimize``
    section, validated where it entered) as a :class:`Scalarization` on the front ``F_front``."""
    return Scalarization(section.selection, F_front, weights=section.weights, bound=section.bound, names=names)


def decision_set(F, chosen, share):
    """Front points within ``share`` of the front's range of the chosen point in every objective.

    Parameters
    ----------
    F : ndarray, shape (k, n_obj)
        The front's objectives.
    chosen : int
        Row of the chosen point.
    share : float
        Distance allowed per objective, as a share of that objective's range
        over the front (a zero range counts as 1).

    Returns
    -------
    ndarray of int
        Rows (the chosen one included), ascending.
    """
    F = np.atleast_2d(np.asarray(F, float))
    rng = np.ptp(F, axis=0)
    span = np.where(rng > 0, rng, 1.0)
    close = np.all(np.abs(F - F[chosen]) <= share * span, axis=1)
    return np.flatnonzero(close)
