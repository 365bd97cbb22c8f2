"""A small analytic problem with a known Pareto front: CONSTR of Deb et al. with an integer variable.

The base problem is CONSTR (K. Deb, A. Pratap, S. Agarwal, T. Meyarivan, "A
fast and elitist multiobjective genetic algorithm: NSGA-II", IEEE Trans.
Evol. Comput. 6(2):182-197, 2002, Section VI-B; also K. Deb,
*Multi-Objective Optimization using Evolutionary Algorithms*, Wiley 2001):

    minimise  f1 = x1,   f2 = (1 + x2) / x1
    subject to  x2 + 9 x1 >= 6,   -x2 + 9 x1 >= 1,   0.1 <= x1 <= 1,  0 <= x2 <= 5.

The variant here (constructed for this pipeline; it is not itself a published
benchmark) makes two changes:

- ``x2`` is an **integer** in {0, ..., 5};
- a continuous *distance* variable ``x3`` in [0, 1] multiplies f2 by
  ``g(x3) = 1 + (x3 - 1/2)^2``, the way the ZDT problems build f2 (E. Zitzler,
  K. Deb, L. Thiele, "Comparison of multiobjective evolutionary algorithms:
  empirical results", Evol. Comput. 8(2):173-195, 2000), so that the integer
  variable sits between two continuous ones and the front needs ``x3 = 1/2``.

So ``f2 = g(x3) (1 + x2) / x1``. The constraints are data: ``c1 = x2 + 9 x1 >= 6``
is an exact derived quantity (a closed form of the design, computed in the
optimizer), ``c2 = (1 + x2) / (9 x1) <= 1`` (CONSTR's second constraint, as a
positive ratio) is a response that a metamodel predicts.

The Pareto front in closed form
-------------------------------
At the optimum ``g = 1`` (x3 = 1/2). For a given ``x1`` the smallest feasible
integer is ``k(x1) = max(0, ceil(6 - 9 x1))`` (c1), allowed when
``k <= 9 x1 - 1`` (c2). For ``x1 < 4/9``, ``k >= 3 > 9 x1 - 1``: no feasible
design. For ``x1 >= 4/9`` the lowest f2 is ``(1 + k(x1)) / x1``, strictly
decreasing in x1, so every such point is Pareto-optimal:

    k = 2:  f2 = 3 / f1  on  4/9 <= f1 < 5/9
    k = 1:  f2 = 2 / f1  on  5/9 <= f1 < 2/3
    k = 0:  f2 = 1 / f1  on  2/3 <= f1 <= 1

three disconnected pieces (the integer makes the gaps; each piece starts on
the c1 boundary; c2 cuts away the pieces k = 3, 4, 5 that lie left of
f1 = 4/9 without it). The hypervolume up to a reference point (r1, r2) with
r1 >= 1 is the integral of ``max(0, r2 - f2(f1))`` over the pieces plus the
strip right of f1 = 1 (:func:`known_hypervolume`).

The baseline design (x1, x2, x3) = (1, 5, 0) is feasible with objectives
(1, 7.5), so the default reference point 1.1 x the baseline's objectives,
(1.1, 8.25), bounds the whole front.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..problem import DesignSpace, Evaluation, Limit, Response, Variable

#: The front's pieces: (integer x2, first f1, end f1, closed at the end).
PIECES = ((2, 4 / 9, 5 / 9, False), (1, 5 / 9, 2 / 3, False), (0, 2 / 3, 1.0, True))
NAMES = ("x1", "x2", "x3")


def distance(x3):
    """The distance factor ``g(x3) = 1 + (x3 - 1/2)^2`` (1 on the front)."""
    return 1.0 + (np.asarray(x3, dtype=float) - 0.5) ** 2


def front_f2(f1):
    """The closed form's lowest feasible f2 at ``f1 = x1`` (the front where it is non-dominated): ``(1 + k) / f1``,
    ``k = max(0, ceil(6 - 9 f1))`` the smallest integer x2 that c1 allows; inf where c2 then fails (f1 < 4/9)."""
    t = np.asarray(f1, dtype=float)
    k = np.maximum(0.0, np.ceil(6.0 - 9.0 * t))
    return np.where((1.0 + k) / (9.0 * t) <= 1.0, (1.0 + k) / t, np.inf)


def known_front(n: int = 300):
    """Points along the closed-form Pareto front and their designs.

    Parameters
    ----------
    n : int
        Points in all, shared among the three pieces by their length in f1.

    Returns
    -------
    (F, X) : ndarray (m, 2), ndarray (m, 3)
        Objectives (f1, f2) sorted by f1, and the designs (x1, x2, x3). The
        first point of each piece lies on the c1 boundary (x1 nudged up by
        1e-12 so that it is feasible in floating point); the open ends of the
        first two pieces are approached to 1e-9.
    """
    F, X = [], []
    for k, a, b, closed in PIECES:
        m = max(2, int(round(n * (b - a) / (1.0 - 4 / 9))))
        x1 = np.linspace(a + 1e-12, b if closed else b - 1e-9, m)
        X.append(np.column_stack([x1, np.full(m, float(k)), np.full(m, 0.5)]))
        F.append(np.column_stack([x1, (1.0 + k) / x1]))
    return np.vstack(F), np.vstack(X)


def known_hypervolume(ref) -> float:
    """The exact hypervolume of the closed-form front up to ``ref = (r1, r2)`` (minimisation).

    The area of ``{(f1, f2): f1 <= r1, f2 <= r2}`` dominated by the front:
    the integral of ``max(0, r2 - f2*(t))`` for t from 4/9 to r1, f2* the
    front's lowest f2 at f1 <= t (``(1 + k) / t`` on a piece, 1 right of t = 1).
    Needs ``r1 >= 1`` (a reference point left of the front's end cuts it).
    """
    r1, r2 = (float(v) for v in ref)
    if r1 < 1.0:
        raise ValueError(f"reference point f1={r1}: need f1 >= 1, the front's largest f1")
    hv = 0.0
    for k, a, b, _ in PIECES:
        c = 1.0 + k
        lo = max(a, c / r2)  # f2 = c / t < r2 right of c / r2
        if lo < b:
            hv += r2 * (b - lo) - c * math.log(b / lo)
    return hv + (r1 - 1.0) * max(0.0, r2 - 1.0)


class MixedConstr:
    """Mixed-integer CONSTR (:mod:`pipeline.problems.analytic`; a :class:`pipeline.problem.Problem`)."""

    name = "constr-mi"
    SECTIONS = {}
    LINEAGE = {"@space": (), "@model": (), "@figures": ()}
    CODE = ("problems/analytic.py",)
    RESPONSE_NAMES = ("f1", "f2", "c2")
    OBJECTIVE_NAMES = ("f1", "f2")

    def __init__(self, cfg=None):
        self.config = cfg
        self.space = DesignSpace([
            Variable("x1", 0.1, 1.0, label="x1 [-]"),
            Variable("x2", 0, 5, integer=True, label="x2 [-]"),
            Variable("x3", 0.0, 1.0, label="x3 [-]"),
        ])
        self.objectives = (Response("f1", "-", "f1 [-]", r"$f_1$", "x1"),
                           Response("f2", "-", "f2 [-]", r"$f_2$", "g(x3) (1 + x2) / x1"))
        self.responses = (*self.objectives,
                          Response("c2", "-", "c2 [-]", r"$c_2$", "(1 + x2) / (9 x1), CONSTR's second constraint"))
        self.limits = (Limit("c2", upper=1.0, description="(1 + x2) / (9 x1) <= 1 (cuts the pieces x2 >= 3)"),
                       Limit("c1", lower=6.0, exact=True, method="x2 + 9 x1",
                             description="x2 + 9 x1 >= 6 (each front piece starts on it)"))
        self.derived_names = ("c1",)
        self.references = {"baseline": {"x1": 1.0, "x2": 5, "x3": 0.0}}
        self.reference_labels = {"baseline": "the baseline (1, 5, 0)"}

    def known_front(self, n=300):
        """The closed-form Pareto front (:func:`known_front`); the generic report draws it."""
        return known_front(n)

    def known_hypervolume(self, ref):
        """The closed-form front's exact hypervolume (:func:`known_hypervolume`); the generic report rates by it."""
        return known_hypervolume(ref)

    def derived(self, X):
        X = np.atleast_2d(np.asarray(X, dtype=float))
        return {"c1": X[:, 1] + 9.0 * X[:, 0]}

    def condition_labels(self):
        return ["nominal"]

    def composition(self, response):
        return None

    def evaluate(self, X, sample_ids, verify=False):
        """f1, f2 and c2 of designs X (the same with ``verify``); a design out of the box fails with its reason."""
        X = np.atleast_2d(np.asarray(X, dtype=float))
        x1, x2, x3 = X[:, 0], np.round(X[:, 1]), X[:, 2]
        resp = self.space.frame(X)
        resp.insert(0, "sample_id", np.asarray(sample_ids, dtype=np.int64))
        resp["c1"] = x2 + 9.0 * x1
        inside = np.all((X >= self.space.lower) & (X <= self.space.upper), axis=1)
        resp["status"] = np.where(inside, "ok", "failed")
        resp["reason"] = np.where(inside, "", "out_of_bounds")
        resp["message"] = np.where(inside, "", "a variable lies outside its bounds (x1 in [0.1, 1], x2 in 0..5, "
                                               "x3 in [0, 1])")
        with np.errstate(divide="ignore", invalid="ignore"):
            f1 = np.where(inside, x1, np.nan)
            f2 = np.where(inside, distance(x3) * (1.0 + x2) / x1, np.nan)
            c2 = np.where(inside, (1.0 + x2) / (9.0 * x1), np.nan)
        resp["f1"], resp["f2"], resp["c2"] = f1, f2, c2
        ok = inside.copy()
        for lim in self.limits:
            ok &= lim.holds(resp[lim.name])
        resp["feasible"] = ok
        # One row per design in its one condition (pipeline.evaluation sorts details by these three ids).
        details = pd.DataFrame({"sample_id": resp["sample_id"], "condition_id": np.int64(0), "orbit_id": np.int64(0),
                                "g": distance(x3), "c1": resp["c1"], "c2": c2})
        return Evaluation(resp, details)
