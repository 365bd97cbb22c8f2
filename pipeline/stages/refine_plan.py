"""The designs of a refine round (:mod:`pipeline.stages.refine`): the proposal, designs around a refuted
proposal, designs on the predicted regime boundary and front designs by hypervolume gain, each with the
reason it is planned and the metamodels' prediction at it."""
from __future__ import annotations

import numpy as np

from ..moo import hypervolume, spread_indices, verified_front
from ..moo.infill import farthest_picks, hypervolume_picks, is_new
from ..moo.nsga import optimistic_front
from ..moo.predicted import SurrogateStudy
from ..problem import exact_ok, objective_names
#: Perturbations searched per design for boundary and miss designs, and their step [bound-widths].
BOUNDARY_PERTURBATIONS = 32
BOUNDARY_STEP = 0.05
#: Perturbations of each verified-front design among the front candidates, and their step [bound-widths]:
#: the metamodels are most accurate next to designs they were trained on, so these gains can be trusted.
LOCAL_PERTURBATIONS = 16
LOCAL_STEP = 0.02
#: Front designs of a round lie at least this far (max-norm, bound-widths) from every design simulated or
#: planned, and each adds more than this share of the verified front's hypervolume (its bound's gain).
FRONT_MIN_DISTANCE = 0.01
FRONT_MIN_GAIN = 1e-4

def _unit(X, problem):
    return problem.space.to_unit(np.atleast_2d(np.asarray(X, float)))


def _designs(table, problem):
    """The design columns of a table as an array (n, d)."""
    return problem.space.array(table)


def _perturbations(X_centres, problem, section, rng, n=BOUNDARY_PERTURBATIONS, step=BOUNDARY_STEP):
    """``n`` normal steps of ``step`` bound-widths around each centre in the continuous variables (the integer
    ones kept), clipped to the bounds, meeting the exact limits (the ISU's L2)."""
    cont = ~problem.space.integer
    U0 = np.repeat(_unit(X_centres, problem), n, axis=0)
    U = np.clip(U0 + cont * rng.normal(0.0, step, U0.shape), 0.0, 1.0)
    X = problem.space.from_unit(U)
    ok = exact_ok(problem, X)
    return U[ok], X[ok]


def regime_classifier(models, names=()):
    """The first metamodel (the objectives ``names`` first) that predicts the probability of the stop regime,
    or None."""
    for name in (*names, *models):
        if name in models and callable(getattr(models[name], "predict_proba_regime", None)):
            return models[name]
    return None


def boundary_candidates(model, X_front, k, known_U, section, problem, round_no):
    """Up to ``k`` designs near the front whose stop-regime probability is in ``section.uncertain_band``.

    Perturbations of the front designs (:func:`_perturbations`); the first is
    the most uncertain (p nearest 0.5), each next one the farthest from those
    already picked and from ``known_U`` (scaled designs already simulated or
    planned).
    """
    if k <= 0 or not len(X_front):
        return np.empty((0, len(problem.space)))
    U, X = _perturbations(X_front, problem, section, np.random.default_rng([section.seed, round_no]))
    p = np.asarray(model.predict_proba_regime(X), float).reshape(-1)
    lo, hi = section.uncertain_band
    with np.errstate(invalid="ignore"):
        ok = (p >= lo) & (p <= hi) & is_new(U, known_U)
    U, p = U[ok], p[ok]
    picked = farthest_picks(U, k, known_U, first=int(np.argmin(np.abs(p - 0.5))) if len(p) else None)
    return problem.space.from_unit(U[picked])


def miss_candidates(X_miss, k, known_U, section, problem, round_no):
    """Up to ``k`` designs around the refuted design ``X_miss``, farthest apart from each other and the known."""
    if k <= 0:
        return np.empty((0, len(problem.space)))
    U, _ = _perturbations(np.atleast_2d(X_miss), problem, section, np.random.default_rng([section.seed, round_no, 1]))
    U = U[is_new(U, known_U)]
    return problem.space.from_unit(U[farthest_picks(U, k, known_U)])


class _Batch:
    """Designs planned for a round with their reasons and predictions, distinct from each other and from those
    simulated."""

    def __init__(self, known_U, problem):
        self.known, self.problem, self.X, self.reasons, self.preds = known_U, problem, [], [], []

    def taken(self):
        """Scaled designs simulated or planned."""
        return np.vstack([self.known, _unit(self.X, self.problem)]) if self.X else self.known

    def add(self, x, reason, pred=None, tol=None):
        """Plan design ``x`` unless a design simulated or planned lies within ``tol`` (max-norm, bound-widths;
        default: the same design); ``pred``: the metamodels' objectives at it. True when added."""
        if is_new(_unit(x, self.problem), self.taken(), *(() if tol is None else (tol,)))[0]:
            self.X.append(np.asarray(x, float))
            self.reasons.append(reason)
            self.preds.append(pred)
            return True
        return False

    def designs(self):
        return np.array(self.X).reshape(-1, len(self.problem.space))


def _front_picks(batch, candidates, verified_F, ref, want, label="front", spread=True):
    """The round's ``front`` designs: the largest hypervolume gains of the candidates' bounds, then a spread.

    ``candidates``: (X, bounds, predictions, n_predicted) of the predicted
    front (its first ``n_predicted`` rows) and of the optimistic one
    (:func:`pipeline.moo.nsga.optimistic_front`), with their lower
    confidence bounds and predictions. Candidates within
    :data:`FRONT_MIN_DISTANCE` of a design simulated or planned are left out.
    """
    X, F, P, n_pred = candidates
    U = _unit(X, batch.problem) if len(X) else np.empty((0, len(batch.problem.space)))
    new = np.flatnonzero(is_new(U, batch.taken(), FRONT_MIN_DISTANCE)) if len(X) else np.array([], int)
    min_gain = FRONT_MIN_GAIN * hypervolume(verified_F, ref)
    rows, gains = hypervolume_picks(F[new], verified_F, ref, want, min_gain, U[new], FRONT_MIN_DISTANCE)
    for r, g in zip(rows, gains):
        batch.add(X[new[r]], f"{label}: hypervolume gain {g:.4g} by the metamodels' bound", P[new[r]])
    rest = want - len(rows) if spread else 0
    Fp = P[:n_pred]
    for j in range(max(rest, 1), n_pred + 1 if rest > 0 else 0):  # widen the spread until enough points are new
        trial = _Batch(batch.taken(), batch.problem)
        spread = [i for i in spread_indices(Fp, j) if trial.add(X[i], "", tol=FRONT_MIN_DISTANCE)]
        if len(spread) >= rest or j == n_pred:
            for i in [spread[r] for r in spread_indices(Fp[spread], rest)] if spread else []:
                batch.add(X[i], f"{label}: spread along the predicted front", P[i])
            break


def plan_round(models, pareto, optimum, data, misses, m, section, problem, round_no, ref, exclude=None):
    """The round's designs (the proposal first) and their reasons.

    Parameters
    ----------
    misses : list of dict
        The previous round's refuted proposals (``design`` in natural units, ``sample_id``).

    Returns
    -------
    X : ndarray, shape (<= m, d)
    reasons : list of str
        One per row of X; each starts with one of :data:`REASONS`.
    proposal_is_new : bool
        False when the proposal was simulated before (it is then not in X,
        and the round has no fresh prediction to judge).
    """
    batch = _Batch(_unit(_designs(data, problem), problem), problem)
    proposal_is_new = batch.add([float(optimum["design"][v]) for v in problem.space.names], "proposal",
                                np.array([optimum.get(f"{o}_pred") for o in objective_names(problem)], float))
    for miss in misses:
        for x in miss_candidates(miss["design"], min(section.miss_designs, m - len(batch.X)), batch.taken(),
                                 section, problem, round_no):
            batch.add(x, f"miss: near the refuted proposal (sample {miss['sample_id']})")
    clf = regime_classifier(models, objective_names(problem))
    X_front = _designs(pareto, problem)
    if clf is not None:
        B = boundary_candidates(clf, X_front, min(section.boundary_designs, m - len(batch.X)), batch.taken(),
                                section, problem, round_no)
        for x, p in zip(B, np.asarray(clf.predict_proba_regime(B), float).reshape(-1) if len(B) else []):
            batch.add(x, f"boundary: predicted stop probability {p:.2f}")
    rows = verified_front(data, objective_names(problem), problem.space.names)
    if m - len(batch.X) > 0:
        cand = _candidates(models, pareto, _designs(data, problem)[rows], section, problem, exclude,
                           (round_no, 2))
        _front_picks(batch, cand, data[list(objective_names(problem))].to_numpy(float)[rows], ref, m - len(batch.X))
    return batch.designs(), batch.reasons, batch.preds, proposal_is_new


def _candidates(models, pareto, verified_X, section, problem, exclude, seed):
    """The front designs' candidates: (X, lower confidence bounds, predictions, rows of the predicted front).

    The predicted front, the front of NSGA-II on the bounds (``refine.optimism``
    > 0; from the predicted one, ``refine.n_gen`` generations) and
    :data:`LOCAL_PERTURBATIONS` perturbations of each verified-front design
    (``verified_X``) that the metamodels predict feasible.
    """
    X = _designs(pareto, problem)
    parts = [X]
    if section.optimism and len(X):
        parts.append(optimistic_front(models, problem.config.optimize, problem, X, section.n_gen, exclude,
                                      section.optimism)[0])
    if len(verified_X):
        _, local = _perturbations(verified_X, problem, section, np.random.default_rng([section.seed, *seed]),
                                  LOCAL_PERTURBATIONS, LOCAL_STEP)
        ok = np.all(SurrogateStudy(models, problem, exclude=exclude).evaluate(local)["G"] <= 0.0, axis=1) \
            if len(local) else np.zeros(0, bool)
        parts.append(local[ok])
    Xa = np.vstack(parts)
    mean = SurrogateStudy(models, problem).evaluate(Xa)
    bound = SurrogateStudy(models, problem, optimism=section.optimism).evaluate(Xa) if section.optimism else mean
    names = objective_names(problem)
    return Xa, np.column_stack([bound[o] for o in names]), np.column_stack([mean[o] for o in names]), len(X)


def plan_final(models, pareto, data, round_no, section, problem, ref, budget, front_rows):
    """The designs simulated after the rounds: ``verify.front_points`` points spread along the final front
    (``front_rows``, the verify stage's rule; reason ``front_check``) and up to ``refine.final_designs``
    (within ``budget``, less the ``refine.anchor_designs`` and ``refine.gap_designs`` kept for the walk and the
    gaps that follow them) front designs
    by the hypervolume gain of the final metamodels' bound, then, where they see no gain left, designs on the
    predicted regime boundary next to the verified front (``final``).

    Returns
    -------
    (ndarray (k, d), list of str)
    """
    vsec = problem.config.verify
    batch = _Batch(_unit(_designs(data, problem), problem), problem)
    if vsec.verify_front and len(pareto):
        for x in _designs(pareto, problem)[front_rows(pareto, vsec.front_points)]:
            batch.add(x, "front_check")
    k = min(section.final_designs, max(budget - section.anchor_designs - section.gap_designs, 0))
    if k > 0 and len(pareto):
        rows = verified_front(data, objective_names(problem), problem.space.names)
        cand = _candidates(models, pareto, _designs(data, problem)[rows], section, problem, None,
                           (round_no, 3))
        n0 = len(batch.X)
        _front_picks(batch, cand, data[list(objective_names(problem))].to_numpy(float)[rows], ref, k, label="final", spread=False)
        clf = regime_classifier(models, objective_names(problem))
        left = k - (len(batch.X) - n0)
        if clf is not None and left > 0:  # where the metamodels see no gain left: the regime boundary of the front
            B = boundary_candidates(clf, _designs(data, problem)[rows], left, batch.taken(),
                                    section, problem, round_no)
            for x, p in zip(B, np.asarray(clf.predict_proba_regime(B), float).reshape(-1) if len(B) else []):
                batch.add(x, f"final: boundary of the verified front, predicted stop probability {p:.2f}")
    return batch.designs(), batch.reasons
