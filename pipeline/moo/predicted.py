"""The predicted problem: objectives and scaled constraints of designs from metamodels.

Constraints reach the optimizer as ``G <= 0``, each divided by a positive
scale (:attr:`pipeline.problem.Limit.scale`: the limit's magnitude for a
one-sided limit, the span for a two-sided one), so the feasible set is the
problem's and a violation of one constraint is comparable with one of another
when pymoo ranks infeasible designs. A limit on a derived quantity is computed
exactly (:meth:`pipeline.problem.Problem.derived`), never predicted.
"""
from __future__ import annotations

import numpy as np

from ..errors import StageError
from ..problem import exact_limits, modelled_limits, objective_names
from .infill import exclusion

#: Scaled constraint value given to a design whose prediction is not finite.
NONFINITE_VIOLATION = 1e3


def objective_matrix(p, names):
    """The objectives of :meth:`SurrogateStudy.evaluate`'s predictions as columns, shape (k, n_obj)."""
    return np.column_stack([p[name] for name in names])


class SurrogateStudy:
    """Predicted objectives and scaled constraints of designs.

    Parameters
    ----------
    models : dict
        Response name -> object with ``predict(X) -> ndarray (n,)``; needs one
        per objective, uses one per modelled limit when present (a limit
        without its metamodel is skipped and said so).
    problem : Problem
    exclude : (ndarray (j, d), ndarray (j,)), optional
        Designs the full model refuted (scaled to the unit cube) and the
        radii of the zones around them that the optimizer must avoid
        (:func:`pipeline.moo.infill.exclusion`, one constraint more); the
        refine stage passes them.
    max_stop_probability : float, optional
        A design must have a predicted stop-regime probability at most this
        (the first metamodel with ``predict_proba_regime``; one constraint
        more): a margin from the regime boundary, which the refine stage
        keeps for its proposals.
    optimism : float
        The objectives are the lower confidence bounds ``predict - optimism
        x predict_std`` (0: the predictions; a metamodel without
        ``predict_std`` counts as certain). The constraints stay on the
        predictions.
    """

    def __init__(self, models, problem, exclude=None, optimism=0.0, max_stop_probability=None):
        self.names = objective_names(problem)
        missing = [r for r in self.names if r not in models]
        if missing:
            raise StageError(f"optimize needs metamodels for {', '.join(self.names)}; missing "
                                 f"{', '.join(missing)}: add them to fit.responses and rerun `make fit`")
        self.models = models
        self.problem = problem
        self.space = problem.space
        limits = modelled_limits(problem)
        self.limits = tuple(lim for lim in limits if lim.name in models)  # predicted by a metamodel
        self.skipped = tuple(lim for lim in limits if lim.name not in models)
        self.exact = exact_limits(problem)
        self.exclude = exclude if exclude is not None and len(exclude[0]) else None
        self.optimism = float(optimism)
        self.classifier = None
        if max_stop_probability is not None:
            self.classifier = next((m for m in models.values() if callable(getattr(m, "predict_proba_regime", None))),
                                   None)
        self.max_stop_probability = max_stop_probability
        n_limits = sum((lim.lower is not None) + (lim.upper is not None) for lim in (*self.limits, *self.exact))
        self.n_constr = n_limits + (self.exclude is not None) + (self.classifier is not None)

    @staticmethod
    def _values(name, y, n):
        y = np.asarray(y, dtype=float).reshape(-1)
        if y.shape[0] != n:
            raise StageError(f"metamodel {name!r} returned {y.shape[0]} values for {n} designs")
        return y

    def _predict(self, name, X):
        return self._values(name, self.models[name].predict(X), len(X))

    def _predict_objective(self, name, X):
        """(prediction, stop probability or None, std or None) of objective ``name`` at ``X``: one pass of a
        metamodel that gives them together (``predict_with_regime``, ``predict_mean_std``), the std only
        with ``optimism``."""
        model, n = self.models[name], len(X)
        joint = getattr(model, "predict_with_regime", None)
        if callable(joint):
            y, p, std = joint(X, with_std=bool(self.optimism))
        elif self.optimism and callable(getattr(model, "predict_mean_std", None)):
            (y, std), p = model.predict_mean_std(X), None
        else:
            y, p = model.predict(X), None
            std = model.predict_std(X) if self.optimism and callable(getattr(model, "predict_std", None)) else None
        return (self._values(name, y, n), None if p is None else np.asarray(p, float).reshape(-1),
                None if std is None else np.asarray(std, float).reshape(-1))

    def evaluate(self, X):
        """Predictions at designs ``X``.

        Parameters
        ----------
        X : ndarray, shape (k, d)
            Designs in the space's order, natural units.

        Returns
        -------
        dict
            Each objective, each response of a limit (NaN without its
            metamodel), each derived quantity: arrays of shape (k,); ``G``:
            scaled constraints, shape (k, n_constr), feasible where every entry
            is <= 0 (the modelled limits, the exact ones, the refuted zones,
            the regime margin, in this order).
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        out, p_stop = {}, None
        for name in self.names:
            out[name], p, std = self._predict_objective(name, X)
            if self.models[name] is self.classifier:
                p_stop = p  # the regime margin's probability from the same pass
            if self.optimism and std is not None:
                out[name] = out[name] - self.optimism * std
        cols = []
        for lim in self.limits:
            out[lim.name] = self._predict(lim.name, X)
            cols.append(lim.scaled(out[lim.name]))
        for lim in self.skipped:
            out[lim.name] = np.full(len(X), np.nan)
        derived = self.problem.derived(X) if self.problem.derived_names else {}
        for lim in self.exact:
            cols.append(lim.scaled(derived[lim.name]))
        if self.exclude is not None:
            cols.append(exclusion(self.space.to_unit(X), *self.exclude)[:, None])
        if self.classifier is not None:
            p = p_stop if p_stop is not None else np.asarray(self.classifier.predict_proba_regime(X), float).reshape(-1)
            cols.append((p - self.max_stop_probability)[:, None])
        G = np.hstack(cols) if cols else np.zeros((len(X), 0))
        bad = ~np.all([np.isfinite(out[name]) for name in self.names], axis=0)
        G = np.where(np.isfinite(G), G, NONFINITE_VIOLATION)
        G[bad] = np.maximum(G[bad], NONFINITE_VIOLATION)
        return {**out, **derived, "G": G}


def violation(G):
    """Total scaled constraint violation, sum of max(G, 0) per row (pymoo's CV)."""
    G = np.atleast_2d(G)
    return np.maximum(G, 0.0).sum(axis=1) if G.shape[1] else np.zeros(len(G))
